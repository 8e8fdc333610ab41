"""Running a push plan on an arm, through callables (paper §III-B).

The executor knows nothing of the bus or of a simulator: it gets ``move(CartesianMove) ->
MoveOutcome`` (and optionally ``home() -> MoveOutcome`` and ``read_wrench() -> Wrench | None``);
the service passes bus clients, tests pass fakes. Before any motion every waypoint of the plan
is checked against the workspace; a plan that leaves it is refused and nothing moves.

Outcomes: ``pushed``; ``contact`` (a guarded stage stopped on contact — the stage and wrench
are reported, the hand is lifted straight up and sent out of view, the push itself is never
started after a contact on the way down); ``unreachable`` (refused before any motion);
``failed`` (a move failed or raised — the reason is reported); ``stopped`` (a move ended
``STOPPED`` by ``arm/stop``, or was refused because the arm is held stopped: the push ends at
once, in whatever stage, and nothing more is sent — no retry, no lift, no home). An
approach that fails (the arm's path from where it stands is blocked, e.g. by a joint limit)
is tried once more from the home pose; a retreat that fails after the push falls back to the
home pose (out of view too). A callable that raises :class:`MovesUnavailable` (nothing can be
sent any more: its node is shutting down) ends the push at once, and the error propagates.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from bus.errors import IntersegError
from bus.messages import CartesianMove, MoveOutcome, MoveStatus, Wrench
from manipulation.planner import PlannedMove, PushPlan, Stage, Workspace

logger = logging.getLogger(__name__)

MoveFn = Callable[[CartesianMove], MoveOutcome]
HomeFn = Callable[[], MoveOutcome]
WrenchFn = Callable[[], "Wrench | None"]


class ExecStatus(str, Enum):
    """How a push ended (same values as ``bus.manipulation_msgs.PushStatus``)."""

    PUSHED = "pushed"
    CONTACT = "contact"
    UNREACHABLE = "unreachable"
    FAILED = "failed"
    STOPPED = "stopped"


@dataclass(frozen=True)
class ExecReport:
    """The outcome of executing a plan.

    Attributes:
        status: pushed, contact, unreachable, failed or stopped.
        reason: what happened, for people.
        stage: the stage that ended the push (``None`` when refused before motion).
        wrench: the wrench at the contact or the last known one.
        outcomes: the :class:`MoveOutcome` of every move sent, in order, with its stage.
        recovered: after a contact or failure, whether the hand got back up and away.
        unanswered: a move's request got no answer from the arm (no reply within its
            time-out, a lost driver): the push failed on its way, not by the arm's account.
    """

    status: ExecStatus
    reason: str
    stage: Stage | None
    wrench: Wrench | None = None
    outcomes: tuple[tuple[Stage, MoveOutcome], ...] = field(default_factory=tuple)
    recovered: bool = False
    unanswered: bool = False


def validate_plan(plan: PushPlan, workspace: Workspace) -> str | None:
    """The first reason the plan may not run in ``workspace``, or ``None``."""
    for pm in plan.moves:
        if pm.move is None:
            continue
        if pm.move.arm_id != plan.arm_id:
            return f"{pm.stage.value} names arm {pm.move.arm_id}, the plan {plan.arm_id}"
        bad = workspace.check_move(pm.move)
        if bad is not None:
            return f"{pm.stage.value}: {bad}"
    return None


class MovesUnavailable(IntersegError):
    """Raised by a ``move`` or ``home`` callable when nothing can be sent to the arm any more
    (the node running the push is shutting down): the push ends at once, nothing is tried
    again, and :func:`execute_plan` raises it (there is no outcome to report)."""


def _call(fn: Callable[[], MoveOutcome], what: str) -> tuple[MoveOutcome, bool]:
    """``fn()``'s outcome, and whether the arm answered it (``False``: the request failed on
    its way — no reply, a lost driver — and its outcome is ``FAILED``)."""
    try:
        return fn(), True
    except MovesUnavailable:
        raise
    except IntersegError as exc:
        return MoveOutcome(MoveStatus.FAILED, reason=f"{what}: {exc}"), False


@dataclass
class _Run:
    """One execution of a plan: the moves sent so far and how they ended."""

    plan: PushPlan
    workspace: Workspace
    move: MoveFn
    home: HomeFn | None
    read_wrench: WrenchFn | None
    done: list[tuple[Stage, MoveOutcome]] = field(default_factory=list)
    #: a move's request failed on its way (no reply within its time-out, a lost driver)
    unanswered: bool = False

    def send(self, stage: Stage, fn: Callable[[], MoveOutcome], what: str) -> MoveOutcome:
        outcome, answered = _call(fn, what)
        self.done.append((stage, outcome))
        self.unanswered = self.unanswered or not answered
        return outcome

    def stage(self, pm: PlannedMove) -> MoveOutcome:
        """Send one planned move (a retreat without a move is the arm's home move)."""
        if pm.move is not None:
            request = pm.move
            return self.send(pm.stage, lambda: self.move(request), pm.stage.value)
        if self.home is None:
            outcome = MoveOutcome(MoveStatus.FAILED, reason="retreat needs the arm's home move")
            self.done.append((pm.stage, outcome))
            return outcome
        return self.send(pm.stage, self.home, "home")

    def report(self, status: ExecStatus, reason: str, stage: Stage | None, **kw: Any) -> ExecReport:
        return ExecReport(status, reason, stage, outcomes=tuple(self.done), **kw)

    def stopped(self, stage: Stage, outcome: MoveOutcome, after: str = "") -> ExecReport:
        """The push ends at once: the arm was stopped (nothing more is sent)."""
        reason = f"stopped during {stage.value}" + (
            f" ({outcome.reason})" if outcome.reason and outcome.reason != "stopped" else ""
        )
        if after:
            reason = f"{reason}, after {after}"
        logger.warning("push %s", reason)
        return self.report(ExecStatus.STOPPED, reason, stage, wrench=outcome.wrench)

    def wrench_of(self, outcome: MoveOutcome) -> Wrench | None:
        if outcome.wrench is not None or self.read_wrench is None:
            return outcome.wrench
        try:
            return self.read_wrench()
        except IntersegError:
            return None


def execute_plan(
    plan: PushPlan,
    workspace: Workspace,
    move: MoveFn,
    home: HomeFn | None = None,
    read_wrench: WrenchFn | None = None,
) -> ExecReport:
    """Execute ``plan`` stage by stage.

    Args:
        plan: from :func:`manipulation.planner.plan_push`.
        workspace: checked for every waypoint before the first move.
        move: sends one Cartesian move and waits for its outcome.
        home: sends the arm to its out-of-view home pose (used for a home retreat and after
            a contact); ``None`` = only lift after a contact.
        read_wrench: the latest force-torque reading, to report with a contact when the move
            outcome carries none.

    Returns:
        The :class:`ExecReport`.

    Raises:
        MovesUnavailable: from ``move`` or ``home``: nothing more can be sent to the arm.
    """
    bad = validate_plan(plan, workspace)
    if bad is not None:
        logger.warning("push refused before motion: %s", bad)
        return ExecReport(ExecStatus.UNREACHABLE, f"refused before any motion: {bad}", None)
    run = _Run(plan, workspace, move, home, read_wrench)
    for pm in plan.moves:
        outcome = run.stage(pm)
        if outcome.status is MoveStatus.STOPPED:
            return run.stopped(pm.stage, outcome)
        if pm.stage is Stage.APPROACH and outcome.status is MoveStatus.FAILED:
            outcome, ended = _approach_from_home(run, pm, outcome)
            if ended is not None:
                return ended
        if pm.stage is Stage.RETREAT and outcome.status is MoveStatus.FAILED:
            outcome, ended = _retreat_home(run, pm, outcome)
            if ended is not None:
                return ended
        if outcome.status is not MoveStatus.REACHED:
            return _ended_early(run, pm, outcome)
    last = run.done[-1][1].wrench if run.done else None
    return run.report(ExecStatus.PUSHED, "pushed", Stage.RETREAT, wrench=last, recovered=True)


def _approach_from_home(
    run: _Run, pm: PlannedMove, failed: MoveOutcome
) -> tuple[MoveOutcome, ExecReport | None]:
    """A first approach the arm refused or could not finish is tried once more from home:
    nothing has moved near the objects yet, and the arm's path from where the last retreat
    left it may be blocked by a joint limit; from home it usually is not. Not after a request
    that got no answer (the arm did not say its path is blocked). → (the approach's outcome,
    the report when the push ends here)."""
    if run.home is None or len(run.done) != 1 or run.unanswered:
        return failed, None
    logger.info("approach failed (%s); going home and trying again", failed.reason)
    back = run.send(Stage.RETREAT, run.home, "home")
    if back.status is MoveStatus.STOPPED:
        return failed, run.stopped(pm.stage, back, f"the approach failed: {failed.reason}")
    if back.status is not MoveStatus.REACHED:
        return failed, None
    again = run.stage(pm)
    if again.status is MoveStatus.STOPPED:
        return again, run.stopped(pm.stage, again)
    return again, None


def _retreat_home(
    run: _Run, pm: PlannedMove, failed: MoveOutcome
) -> tuple[MoveOutcome, ExecReport | None]:
    """A retreat that failed after the push falls back to the home pose (out of view too).
    → (the retreat's outcome, the report when the push ends here)."""
    if pm.move is None or run.home is None:
        return failed, None
    logger.info("retreat failed (%s); going home instead", failed.reason)
    outcome = run.send(pm.stage, run.home, "home")
    if outcome.status is MoveStatus.STOPPED:
        return outcome, run.stopped(pm.stage, outcome, f"the retreat failed: {failed.reason}")
    return outcome, None


def _ended_early(run: _Run, pm: PlannedMove, outcome: MoveOutcome) -> ExecReport:
    """The report of a stage that ended on a contact or a failure, after the recovery."""
    wrench = run.wrench_of(outcome)
    if outcome.status is MoveStatus.CONTACT:
        force = outcome.peak_force_N or (wrench.force_magnitude_N if wrench else 0.0)
        reason = f"contact during {pm.stage.value} at {force:.1f} N" + (
            f" ({outcome.reason})" if outcome.reason else ""
        )
        status = ExecStatus.CONTACT
    else:
        reason = f"{pm.stage.value} failed: {outcome.reason or 'no reason given'}"
        status = ExecStatus.FAILED
    logger.warning("push stopped: %s", reason)
    recovered = _recover(run, outcome)
    return run.report(
        status, reason, pm.stage, wrench=wrench, recovered=recovered, unanswered=run.unanswered
    )


def _recover(run: _Run, outcome: MoveOutcome) -> bool:
    """After a contact or a failure: lift straight up to the safe height (inside the
    workspace), then home. Whether the hand got back up and away."""
    here = np.asarray(outcome.T_world_ee[:3, 3], dtype=np.float64)
    up = np.array([here[0], here[1], run.plan.safe_z_m])
    ok = False
    if run.workspace.violation(up) is None and not np.allclose(outcome.T_world_ee, np.eye(4)):
        lift = CartesianMove(up[None, :], speed_mps=0.05, guarded=False, arm_id=run.plan.arm_id)
        res = run.send(Stage.LIFT, lambda: run.move(lift), "recovery lift")
        if res.status is MoveStatus.STOPPED:  # a stop ends the recovery too
            return False
        ok = res.status is MoveStatus.REACHED
    if run.home is not None:
        res = run.send(Stage.RETREAT, run.home, "home")
        ok = res.status is MoveStatus.REACHED
    return ok
