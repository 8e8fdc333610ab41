"""Every blackboard key of the application, declared once, in pipeline order.

Keys are absolute (``/…``). Each leaf registers the keys it reads and writes with
:func:`register`, so py_trees enforces the access it declared; the recorder and the viewer show
them in this order.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # py_trees is imported when a key is used: listing keys needs none
    import py_trees

# --- the run --------------------------------------------------------------------------
CONFIG = "/config"  # behaviours.config.AppConfig
STARTED_S = "/run/started_s"  # float, time.monotonic() when the run began
ROUND = "/run/round"  # int, rounds of ask-or-push begun

# --- look -----------------------------------------------------------------------------
FRAME = "/look/frame"  # bus.messages.RgbdFrame, the latest frame
FRAME_BEFORE_PUSH = "/look/frame_before_push"  # RgbdFrame seen before the last push

# --- segment, rank --------------------------------------------------------------------
SEGMENTATION = "/segment/segmentation"  # behaviours.steps.SceneState
SHARED = "/segment/shared"  # dict[int, list[str]]: segment → the verified objects it holds
JOINED = "/segment/joined"  # dict[int, list[str]]: segment → objects that took it by 1 push
EXTENDED = "/segment/extended"  # dict[int, list[str]]: segment → objects that took more of them
STEP = "/segment/step"  # int, how many segmentations were made (report image index)
RANKING = "/rank/ranking"  # list[tuple[int, float]]: (segment id, p_wrong), doubtful first
CONFIDENT = "/rank/confident"  # dict[int, str]: segment id → why it is trusted
RANKER_TRUSTED = "/rank/trusted"  # bool: the ranker's word alone makes a segment confident
TARGET = "/rank/target"  # int | None, the segment the round works on
GIVEN_UP = "/rank/given_up"  # list[int]: segments neither asking nor pushing could resolve

# --- ask ------------------------------------------------------------------------------
QUESTION = "/ask/question"  # bus.acts.DialogAct the robot asks
ANSWER = "/ask/answer"  # bus.acts.DialogAct the person answered
TRANSCRIPT = "/ask/transcript"  # list[dict]: {"speaker", "text", "act"} of every turn
QUESTIONS = "/budget/questions"  # int, questions answered (or timed out)

# --- push -----------------------------------------------------------------------------
PUSH_OUTCOME = "/push/outcome"  # bus.manipulation_msgs.PushOutcome of the last push
PUSH_SESSION = "/push/session"  # str | None: the tracking session of the object pushed now
PUSH_TRACKED = "/push/tracked"  # dict[str, steps.PushedObject]: open tracking sessions by id
PUSH_ANALYSIS = "/push/analysis"  # bus.perception_msgs.PushTrackReply of the last push
VERIFIED = "/push/verified"  # dict[str, steps.PushedObject]: objects verified by pushing
SPLIT = "/push/split"  # int | None: a segment that held more than the object that moved
PUSH_EVENTS = "/push/events"  # list[dict]: one per push (target, status, motion, moved)
PUSH_ATTEMPTS = "/push/attempts"  # dict[int, int]: segment id → pushes aimed at it so far
PUSHES = "/budget/pushes"  # int, pushes made
MOST_SEGMENTS = "/budget/most_segments"  # int, the most segments of any segmentation so far

# --- again or done --------------------------------------------------------------------
VERDICT = "/loop/verdict"  # str: "" while going on, else why the run stops
METRICS = "/report/metrics"  # dict: final metrics against ground truth (twin only)

#: Every key, in pipeline order.
ALL_KEYS: tuple[str, ...] = (
    CONFIG,
    STARTED_S,
    ROUND,
    FRAME,
    FRAME_BEFORE_PUSH,
    SEGMENTATION,
    SHARED,
    JOINED,
    EXTENDED,
    STEP,
    RANKING,
    CONFIDENT,
    RANKER_TRUSTED,
    TARGET,
    GIVEN_UP,
    QUESTION,
    ANSWER,
    TRANSCRIPT,
    QUESTIONS,
    PUSH_OUTCOME,
    PUSH_SESSION,
    PUSH_TRACKED,
    PUSH_ANALYSIS,
    VERIFIED,
    SPLIT,
    PUSH_EVENTS,
    PUSH_ATTEMPTS,
    PUSHES,
    MOST_SEGMENTS,
    VERDICT,
    METRICS,
)


def register(
    client: py_trees.blackboard.Client,
    reads: Iterable[str] = (),
    writes: Iterable[str] = (),
) -> None:
    """Register ``reads`` (read access) and ``writes`` (write access) on ``client``.

    Raises:
        KeyError: a key is not declared in this module.
    """
    import py_trees

    for k in (*reads, *writes):
        if k not in ALL_KEYS:
            raise KeyError(f"blackboard key {k!r} is not declared in behaviours.blackboard")
    for k in reads:
        client.register_key(key=k, access=py_trees.common.Access.READ)
    for k in writes:
        client.register_key(key=k, access=py_trees.common.Access.WRITE)


def get(key: str, default: object = None) -> object:
    """The value of ``key`` on the global blackboard, or ``default`` when unset."""
    import py_trees

    try:
        return py_trees.blackboard.Blackboard.get(key)
    except KeyError:
        return default


def clear() -> None:
    """Forget every value (a new run starts from an empty blackboard)."""
    import py_trees

    py_trees.blackboard.Blackboard.clear()
