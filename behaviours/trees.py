"""The behaviour tree of interseg: look → segment → rank → ask or push → re-segment → verify →
again, until every segment is confident or the budget is spent; then report.

:func:`create_root` builds it from stock py_trees parts around the leaves of
:mod:`behaviours.leaves` (whose work is in :mod:`behaviours.steps`). The ask-or-push policy is
the ``Ask or push`` selector: its branches start with guard conditions whose thresholds come
from :class:`behaviours.config.PolicyConfig`. The whole exploration runs under a guard that
stops every arm on an unexpected wrench or any failure.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from behaviours import blackboard as bbk
from behaviours.tree_parts import drawing, parts
from bus.wording import prefixed

if TYPE_CHECKING:
    from behaviours.config import AppConfig
    from behaviours.leaves import Board, Call, WrenchMonitor

#: A node: a py_trees behaviour, or a plain drawn node (:func:`draw_root`).
Behaviour = Any


class StepRef:
    """``behaviours.steps.<name>``, imported when first called: the steps load the services'
    message classes (numpy), which building and drawing the tree do not need."""

    def __init__(self, name: str) -> None:
        self.name = name

    @property
    def target(self) -> Callable[..., Any]:
        """The step itself (imports :mod:`behaviours.steps`)."""
        fn: Callable[..., Any] = getattr(importlib.import_module("behaviours.steps"), self.name)
        return fn

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.target(*args, **kwargs)

    def __repr__(self) -> str:
        return f"behaviours.steps.{self.name}"


class _Steps:
    def __getattr__(self, name: str) -> StepRef:
        return StepRef(name)


if TYPE_CHECKING:
    from behaviours import steps
else:
    #: the steps, each referred to by name until the tree runs it
    steps = _Steps()


#: The name of the leaf that pushes (the report times the pushes by it).
PUSH_NAME = "Push"


def _call(
    name: str, make: Callable[..., Call], cfg: AppConfig, *args: str, retry: bool = False
) -> Behaviour:
    """The leaf that calls the service ``make(cfg, *args)`` describes (made when the leaf is
    set up), retried when ``retry`` and the configuration allows retries."""
    leaf = parts().ServiceCall(
        name, lambda: make(cfg, *args), service_wait_s=cfg.timeouts.service_wait_s
    )
    if not retry or cfg.timeouts.retries <= 0:
        return leaf
    return parts().decorator(
        "Retry", f"{name} (retry)", leaf, num_failures=cfg.timeouts.retries + 1
    )


def _seq(name: str, *children: Behaviour) -> Behaviour:
    return parts().Sequence(name=name, memory=True, children=list(children))


def create_ask(cfg: AppConfig) -> Behaviour:
    """Ask the person about the target and re-segment with the answer."""
    question = parts().Selector(
        name="Question ready",
        memory=True,
        children=[
            parts().Check("A question pending?", steps.has_question, reads=(bbk.QUESTION,)),
            _call("Start the dialog about the scene", steps.start_dialog_call, cfg),
        ],
    )
    return _seq(
        "Ask the person",
        parts().Check(
            "Person here and segment doubtful enough?",
            steps.can_ask,
            reads=(bbk.CONFIG, bbk.TARGET, bbk.RANKING),
        ),
        parts().Check("Questions left?", steps.questions_left, reads=(bbk.CONFIG, bbk.QUESTIONS)),
        question,
        _call("Ask", steps.ask_call, cfg),
        parts().Check(
            "Use the answer?",
            steps.answered,
            reads=(bbk.ANSWER, bbk.CONFIG, bbk.PUSHES, bbk.TARGET, bbk.RANKING),
        ),
        _call("Re-segment with the answer", steps.answer_call, cfg, retry=True),
    )


def create_push(cfg: AppConfig) -> Behaviour:
    """Track the target (a session of the perception service per pushed object), push it,
    look again, track what moved, re-segment, verify."""
    track = parts().Selector(
        name="Track the target",
        memory=True,
        children=[
            parts().Compute(
                "Tracking it already?",
                steps.track_target,
                reads=(bbk.SEGMENTATION, bbk.TARGET, bbk.PUSH_TRACKED),
                writes=(bbk.PUSH_SESSION,),
            ),
            _call("Start tracking it", steps.begin_track_call, cfg, retry=True),
        ],
    )
    return _seq(
        "Push it",
        parts().Check(
            "Pushes left and segment in doubt?",
            steps.can_push,
            reads=(
                bbk.CONFIG,
                bbk.PUSHES,
                bbk.TARGET,
                bbk.RANKING,
                bbk.MOST_SEGMENTS,
                bbk.RANKER_TRUSTED,
            ),
        ),
        track,
        _call(PUSH_NAME, steps.push_call, cfg),
        parts().Selector(
            name="Arm out of view",
            memory=True,
            children=[
                _call("Send the arm home", steps.home_call, cfg),
                parts().Check("Look anyway", lambda bb: (True, "the arm did not go home")),
            ],
        ),
        _call("Look again", steps.capture_call, cfg, retry=True),
        # not retried: each request is one more push of the session's object
        _call("Track what moved", steps.track_call, cfg),
        _call("Re-segment the new view", steps.segment_call, cfg, "push", retry=True),
        parts().Compute(
            "Verify the moved object",
            steps.verify_push,
            reads=(
                bbk.PUSH_ANALYSIS,
                bbk.CONFIDENT,
                bbk.SEGMENTATION,
                bbk.VERIFIED,
                bbk.SHARED,
                bbk.JOINED,
                bbk.EXTENDED,
                bbk.PUSH_EVENTS,
            ),
            writes=(bbk.CONFIDENT, bbk.SPLIT, bbk.VERIFIED),
        ),
        parts().Selector(
            name="Split what did not move with it",
            memory=True,
            children=[
                parts().Check("Nothing to split?", steps.nothing_to_split, reads=(bbk.SPLIT,)),
                _call("Split the segment", steps.split_call, cfg),
            ],
        ),
    )


def create_round(cfg: AppConfig) -> Behaviour:
    """One round: pick the most doubtful segment, ask (only with a person in the loop) or push,
    rank again, take stock."""
    ask_or_push = parts().Selector(
        name="Ask or push" if cfg.person else "Push or give up",
        memory=True,
        children=[
            *([create_ask(cfg)] if cfg.person else []),
            create_push(cfg),
            parts().Compute(
                "Give up on the segment",
                steps.give_up,
                reads=(
                    bbk.TARGET,
                    bbk.GIVEN_UP,
                    bbk.SEGMENTATION,
                    bbk.PUSH_EVENTS,
                    bbk.PUSH_SESSION,
                    bbk.PUSH_TRACKED,
                    bbk.ROUND,
                    bbk.CONFIG,
                ),
                writes=(bbk.GIVEN_UP,),
            ),
        ],
    )
    return _seq(
        "Round",
        parts().Compute(
            "Pick the most doubtful segment",
            steps.pick_target,
            reads=(
                bbk.ROUND,
                bbk.RANKING,
                bbk.CONFIDENT,
                bbk.GIVEN_UP,
                bbk.PUSH_ATTEMPTS,
                bbk.CONFIG,
                bbk.SEGMENTATION,
            ),
            writes=(bbk.ROUND, bbk.TARGET),
        ),
        ask_or_push,
        parts().Selector(
            name="Ranked again",
            memory=True,
            children=[
                _call("Rank again", steps.rank_call, cfg, retry=True),
                # a perception node that came back has lost the scene: segment the view again
                _seq(
                    "Segment the view again",
                    _call("Segment again", steps.segment_call, cfg, "again", retry=True),
                    _call("Rank the new segments", steps.rank_call, cfg, retry=True),
                ),
            ],
        ),
        _take_stock("Take stock of the round"),
    )


def _take_stock(name: str = "Take stock") -> Behaviour:
    return parts().Compute(
        name,
        steps.take_stock,
        reads=(
            bbk.CONFIG,
            bbk.SEGMENTATION,
            bbk.STARTED_S,
            bbk.PUSHES,
            bbk.MOST_SEGMENTS,
            bbk.QUESTIONS,
            bbk.RANKING,
            bbk.TRANSCRIPT,  # a scene the person confirmed: the verdict says so
            bbk.CONFIDENT,
            bbk.GIVEN_UP,
            bbk.PUSH_ATTEMPTS,
            bbk.ROUND,
            bbk.PUSH_EVENTS,  # the verdict says the push attempts that moved nothing
        ),
        writes=(bbk.VERDICT,),
    )


def create_explore(cfg: AppConfig) -> Behaviour:
    """Look, segment, rank; then rounds until done."""
    until = parts().Selector(
        name="Until every segment is confident or the budget is spent",
        memory=False,
        children=[
            parts().Compute(
                "Done?",
                steps.check_done,
                reads=(bbk.VERDICT, bbk.CONFIG, bbk.STARTED_S),
                writes=(bbk.VERDICT,),
            ),
            parts().decorator("SuccessIsRunning", "Again", create_round(cfg)),
        ],
    )
    return _seq(
        "Explore",
        parts().Compute(
            "Start the clock",
            steps.start_run,
            reads=(bbk.CONFIG,),
            writes=(
                bbk.STARTED_S,
                bbk.ROUND,
                bbk.QUESTIONS,
                bbk.PUSHES,
                bbk.MOST_SEGMENTS,
                bbk.RANKER_TRUSTED,
                bbk.VERDICT,
                bbk.CONFIDENT,
                bbk.GIVEN_UP,
                bbk.PUSH_ATTEMPTS,
                bbk.SHARED,
                bbk.JOINED,
                bbk.EXTENDED,
                bbk.PUSH_EVENTS,
                bbk.TRANSCRIPT,
                bbk.TARGET,
                bbk.QUESTION,
                bbk.STEP,
            ),
        ),
        _call("Look", steps.capture_call, cfg, retry=True),
        _call("Segment", steps.segment_call, cfg, retry=True),
        _call("Rank", steps.rank_call, cfg, retry=True),
        _take_stock(),
        until,
    )


def create_root(
    cfg: AppConfig | None = None,
    monitor: WrenchMonitor | None = None,
    report: Callable[[Board], str] | None = None,
) -> Behaviour:
    """The whole tree.

    Args:
        cfg: the configuration (thresholds, budgets, timeouts).
        monitor: the wrench monitor the safety guard reads (a fresh one when omitted).
        report: the final step (writes the report); a no-op that says so when omitted.

    Returns:
        The root behaviour; nothing is connected until ``setup(bus=...)``.
    """
    if cfg is None:
        from behaviours.config import AppConfig

        cfg = AppConfig()
    monitor = monitor or parts().WrenchMonitor(cfg.safety.max_force_N, cfg.safety.wrench_max_age_s)
    explore = create_explore(cfg)
    why = parts().first_failure(explore)

    def note_stop(bb: Board) -> str:
        try:
            said = str(bb.get(bbk.VERDICT) or "")
        except (KeyError, AttributeError):  # nothing said yet
            said = ""
        if monitor.tripped:
            reason = f"unexpected wrench: {monitor.tripped}"
        elif said.startswith("stopped"):  # a leaf said why already (a push someone stopped)
            reason = said
        else:
            reason = why() or "the exploration failed"
        bb.set(bbk.VERDICT, prefixed("stopped", reason), overwrite=True)
        return str(bb.get(bbk.VERDICT))

    safely = parts().Selector(
        name="Explore safely",
        memory=True,
        children=[
            parts().SafetyGuard("While no unexpected wrench", explore, monitor),
            _seq(
                "Stop the arm",
                parts().Compute("Note why", note_stop, writes=(bbk.VERDICT,)),
                parts().decorator(
                    "FailureIsSuccess",
                    "Even if it does not answer",
                    _call("Stop every arm", steps.stop_call, cfg),
                ),
            ),
        ],
    )
    return _seq(
        "interseg",
        safely,
        parts().Compute(
            "Write the report",
            report or (lambda bb: "no report asked for"),
            reads=bbk.ALL_KEYS,
            writes=(bbk.METRICS,),
        ),
    )


def draw_root(cfg: AppConfig | None = None) -> Any:
    """The tree :func:`create_root` builds, as plain :class:`behaviours.tree_parts.Drawn`
    nodes (same names, kinds and shape; nothing to run), without importing py_trees."""
    with drawing():
        return create_root(cfg)
