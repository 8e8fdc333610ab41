"""The steps that end a round or the run: give up on a target, take stock, send the arm home."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
from behaviours.leaves import Board, Call, StepFailed
from behaviours.steps.decide import push_budget, uncertain
from behaviours.steps.push import pushes_moved
from behaviours.steps.state import SceneState, board_cfg, board_get, board_scene, pushed_object
from bus.keys import Node
from bus.manipulation_msgs import PushOutcome, PushStatus
from bus.messages import ArmRequest, MoveOutcome, MoveStatus
from bus.wording import counted, prefixed


def give_up(bb: Board) -> str:
    """Neither asking nor pushing resolved the target: leave it and try the next one — unless
    it was pushed this round and its tracking session has pushes left
    (``budget.pushes_per_segment``): then a later round pushes it again, from what this push
    taught (the session's push memory)."""
    sid = board_get(bb, bbk.TARGET)
    events = list(board_get(bb, bbk.PUSH_EVENTS, []) or [])
    obj = pushed_object(bb)
    this_round = int(board_get(bb, bbk.ROUND, 0) or 0)
    if (
        sid is not None
        and events
        and events[-1].get("round") == this_round
        and events[-1].get("status") == PushStatus.PUSHED.value
        and obj is not None
        and obj.pushes < board_cfg(bb).budget.pushes_per_segment
    ):
        st = board_scene(bb)
        return f"{st.describe(int(sid))}: push {obj.pushes} did not settle it; it is pushed again"
    given = list(board_get(bb, bbk.GIVEN_UP, []) or [])
    if sid is not None and sid not in given:
        given.append(int(sid))
    bb.set(bbk.GIVEN_UP, given, overwrite=True)
    st = board_get(bb, bbk.SEGMENTATION)
    name = st.describe(int(sid)) if isinstance(st, SceneState) and sid else "the segment"
    return f"left {name} as it is"


#: The verdict of a run whose every segment became confident, and the act by which the
#: person says the scene is right: a run they ended so is said to end by their word.
ALL_CONFIDENT = "every segment is confident"
CONFIRMED_ACT = "ConfirmScene"


def worded_verdict(verdict: str, transcript: Sequence[Mapping[str, Any]]) -> str:
    """``verdict`` in the words the terminal, viewer, metrics and report all use: a run whose
    last answer confirmed the scene ended because the person said so, not because the ranker
    trusted every segment."""
    said = [t for t in transcript if isinstance(t, Mapping) and t.get("speaker") == "user"]
    if verdict == ALL_CONFIDENT and said and said[-1].get("act") == CONFIRMED_ACT:
        return f"the person confirmed the scene ({verdict})"
    return verdict


def take_stock(bb: Board) -> str:
    """Decide whether the run is done → ``/loop/verdict`` ("" = go on); a ``stopped`` verdict
    (a push someone stopped) stands: nothing after it may turn the run back on."""
    stopped = str(bbk.get(bbk.VERDICT, "") or "")
    if stopped.startswith("stopped"):
        return stopped
    cfg = board_cfg(bb)
    st = board_get(bb, bbk.SEGMENTATION)
    verdict = ""
    elapsed = time.monotonic() - float(board_get(bb, bbk.STARTED_S, time.monotonic()))
    pushes = int(board_get(bb, bbk.PUSHES, 0) or 0)
    questions = int(board_get(bb, bbk.QUESTIONS, 0) or 0)
    left = uncertain(bb)
    can_still_ask = cfg.person and questions < cfg.budget.max_questions
    if isinstance(st, SceneState) and not st.segments:
        verdict = "nothing on the table"
    elif not [
        i
        for i, _ in (board_get(bb, bbk.RANKING, []) or [])
        if i not in (board_get(bb, bbk.CONFIDENT, {}) or {})
    ]:
        verdict = worded_verdict(ALL_CONFIDENT, board_get(bb, bbk.TRANSCRIPT, []) or [])
    elif not left:
        verdict = "nothing left to try"
    elif pushes >= push_budget(bb) and not can_still_ask:
        verdict = f"budget spent: {_spent_words(bb, pushes)}, {counted(questions, 'question')}"
    elif elapsed >= cfg.budget.max_seconds:
        verdict = f"out of time ({elapsed:.0f} s)"
    elif int(board_get(bb, bbk.ROUND, 0) or 0) >= cfg.budget.max_rounds:
        verdict = f"{counted(cfg.budget.max_rounds, 'round')} done"
    bb.set(bbk.VERDICT, verdict, overwrite=True)
    n = len(left)
    return verdict or f"{n} uncertain segment{'' if n == 1 else 's'} left"


def _spent_words(bb: Board, attempts: int) -> str:
    """``6 pushes`` when every push attempt moved something, else ``6 push attempts, 4
    of them moved something``."""
    moved = pushes_moved(list(board_get(bb, bbk.PUSH_EVENTS, []) or []))
    if moved == attempts:
        return counted(attempts, "push")
    return f"{counted(attempts, 'push attempt')}, {moved} of them moved something"


def done(bb: Board) -> tuple[bool, str]:
    """The verdict says stop, or the time budget is spent (checked every tick)."""
    v = str(board_get(bb, bbk.VERDICT, "") or "")
    if v:
        return True, v
    cfg = board_cfg(bb)
    elapsed = time.monotonic() - float(board_get(bb, bbk.STARTED_S, time.monotonic()))
    if elapsed >= cfg.budget.max_seconds:
        return True, f"out of time ({elapsed:.0f} s)"
    return False, "going on"


def check_done(bb: Board) -> str:
    """:func:`done` as a step: fails (go on) when not done; records why it stopped."""
    ok, why = done(bb)
    if not ok:
        raise StepFailed(why)
    if not board_get(bb, bbk.VERDICT):
        bb.set(bbk.VERDICT, why, overwrite=True)
    return why


def home_call(cfg: AppConfig) -> Call:
    """``arm/home`` of the arm that pushed: out of the camera's view."""

    def request(bb: Board) -> ArmRequest:
        out = board_get(bb, bbk.PUSH_OUTCOME)
        arm = out.arm_id if isinstance(out, PushOutcome) and out.arm_id else "arm0"
        return ArmRequest(arm)

    def on_reply(bb: Board, out: MoveOutcome) -> str:
        if out.status is not MoveStatus.REACHED:
            raise StepFailed(f"arm/home: {prefixed(out.status.value, out.reason)}")
        return "the arm is home, out of view"

    return Call(
        Node.ARM,
        "home",
        MoveOutcome,
        request,
        on_reply,
        cfg.timeouts.push_s,
        reads=(bbk.PUSH_OUTCOME,),
    )
