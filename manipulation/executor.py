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
    """

    status: ExecStatus
    reason: str
    stage: Stage | None
    wrench: Wrench | None = None
    outcomes: tuple[tuple[Stage, MoveOutcome], ...] = field(default_factory=tuple)
    recovered: bool = False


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


def _call(fn: Callable[[], MoveOutcome], what: str) -> MoveOutcome:
    try:
        return fn()
    except MovesUnavailable:
        raise
    except IntersegError as exc:
        return MoveOutcome(MoveStatus.FAILED, reason=f"{what}: {exc}")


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
    done: list[tuple[Stage, MoveOutcome]] = []

    def stopped(stage: Stage, outcome: MoveOutcome, after: str = "") -> ExecReport:
        reason = f"stopped during {stage.value}" + (
            f" ({outcome.reason})" if outcome.reason and outcome.reason != "stopped" else ""
        )
        if after:
            reason = f"{reason}, after {after}"
        logger.warning("push %s", reason)
        return ExecReport(ExecStatus.STOPPED, reason, stage, outcome.wrench, tuple(done))

    for pm in plan.moves:
        outcome = _run_stage(pm, move, home)
        done.append((pm.stage, outcome))
        if outcome.status is MoveStatus.STOPPED:
            return stopped(pm.stage, outcome)
        if (
            pm.stage is Stage.APPROACH
            and outcome.status is MoveStatus.FAILED
            and home is not None
            and len(done) == 1
        ):
            # Nothing has moved near the objects yet. The arm's path from where the last
            # retreat left it may be blocked by a joint limit; from home it usually is not.
            logger.info("approach failed (%s); going home and trying again", outcome.reason)
            back = _call(home, "home")
            done.append((Stage.RETREAT, back))
            if back.status is MoveStatus.STOPPED:
                return stopped(pm.stage, back, f"the approach failed: {outcome.reason}")
            if back.status is MoveStatus.REACHED:
                outcome = _run_stage(pm, move, home)
                done.append((pm.stage, outcome))
                if outcome.status is MoveStatus.STOPPED:
                    return stopped(pm.stage, outcome)
        if outcome.status is MoveStatus.REACHED:
            continue
        if (
            pm.stage is Stage.RETREAT
            and pm.move is not None
            and outcome.status is MoveStatus.FAILED
            and home is not None
        ):
            # The push is done; the arm's home pose is out of view too.
            logger.info("retreat failed (%s); going home instead", outcome.reason)
            failed = outcome.reason
            outcome = _call(home, "home")
            done.append((pm.stage, outcome))
            if outcome.status is MoveStatus.STOPPED:
                return stopped(pm.stage, outcome, f"the retreat failed: {failed}")
            if outcome.status is MoveStatus.REACHED:
                continue
        wrench = outcome.wrench
        if wrench is None and read_wrench is not None:
            try:
                wrench = read_wrench()
            except IntersegError:
                wrench = None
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
        recovered = _recover(plan, outcome, workspace, move, home, done)
        return ExecReport(status, reason, pm.stage, wrench, tuple(done), recovered)
    last = done[-1][1].wrench if done else None
    return ExecReport(ExecStatus.PUSHED, "pushed", Stage.RETREAT, last, tuple(done), True)


def _run_stage(pm: PlannedMove, move: MoveFn, home: HomeFn | None) -> MoveOutcome:
    if pm.move is not None:
        request = pm.move
        return _call(lambda: move(request), pm.stage.value)
    if home is None:
        return MoveOutcome(MoveStatus.FAILED, reason="retreat needs the arm's home move")
    return _call(home, "home")


def _recover(
    plan: PushPlan,
    outcome: MoveOutcome,
    workspace: Workspace,
    move: MoveFn,
    home: HomeFn | None,
    done: list[tuple[Stage, MoveOutcome]],
) -> bool:
    """After a stop: lift straight up to the safe height (inside the workspace), then home."""
    here = np.asarray(outcome.T_world_ee[:3, 3], dtype=np.float64)
    up = np.array([here[0], here[1], plan.safe_z_m])
    ok = False
    if workspace.violation(up) is None and not np.allclose(outcome.T_world_ee, np.eye(4)):
        lift = CartesianMove(up[None, :], speed_mps=0.05, guarded=False, arm_id=plan.arm_id)
        res = _call(lambda: move(lift), "recovery lift")
        done.append((Stage.LIFT, res))
        if res.status is MoveStatus.STOPPED:  # a stop ends the recovery too
            return False
        ok = res.status is MoveStatus.REACHED
    if home is not None:
        res = _call(home, "home")
        done.append((Stage.RETREAT, res))
        ok = res.status is MoveStatus.REACHED
    return ok
