"""The push retry policy: how one push of an object is planned, executed and tried again.

The manipulation service's ``manipulation/push`` and ``interseg eval push`` push through
:func:`push_with_retries`, so the tree and the evaluation push alike:

* a push heads for a central point in front of the robot (paper §III-B); the k-th push of an
  object starts at the k-th of :attr:`RetryConfig.central_points_xy`, and each further try
  takes the next (after the caller's own central point, when it gives one);
* a plan refused (no arm reaches a push that keeps the object in view and on the table) is
  tried towards the next central point;
* a push stopped by a contact is planned again with the spot the hand met marked as taken
  and its direction ranked last (:func:`~manipulation.planner.after_contact`), so it comes
  from another side; so is one the arm could not begin (a failure it reported in the
  approach or the lowering: its path, its IK), once the hand is back up; a stop, a move
  that got no answer, or a failure after the push stage (the object moved) ends the push;
* before the last push of an object, the object is kept where it can be pushed again
  (:attr:`PushAsk.keep_pushable`);
* a repeat — the last push moved nothing the tracker saw, and the same points are pushed
  again — ranks the directions tried then last and lowers the finger tips on the object
  (:class:`PushMemory` tells the caller when a push is one).

The object is pushed as the box of its points reaching down to the table
(:func:`standing_target`): a hypothesis is what the camera sees of an object standing there.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bus.errors import InputError, IntersegError
from bus.messages import MoveStatus
from bus.wording import prefixed, said_once
from manipulation.clearance import ObstacleMap
from manipulation.executor import ExecReport, ExecStatus
from manipulation.kinematics import ArmModel
from manipulation.planner import (
    CameraModel,
    PushConfig,
    PushPlan,
    PushRefusedError,
    PushTarget,
    Stage,
    Workspace,
    after_contact,
    obstacle_map,
    plan_push,
)
from manipulation.push_ask import Direction, PushAsk, PushMemory, RetryConfig

__all__ = [
    "Direction",
    "PushAsk",
    "PushMemory",
    "PushResult",
    "RetryConfig",
    "push_with_retries",
    "standing_target",
]

logger = logging.getLogger(__name__)

#: The stages before the push itself: a failure there has not moved the object.
BEFORE_PUSH = frozenset({Stage.APPROACH, Stage.LOWER})


@dataclass
class PushResult:
    """How a push ended after its tries.

    Attributes:
        status: pushed, contact, unreachable (every try refused before motion), failed or
            stopped.
        reason: what happened: ``pushed``, ``pushed (try 2)``, or each try's outcome.
        plan: the last plan executed (None: none).
        report: its execution report (None: none).
        planned_directions: (x, y) directions of the plans executed, in order.
        tried_directions: the directions to avoid it was asked to, then those.
        beyond_reach: every try was refused as beyond every arm's reach.
        tries: tries made.
        planning_s: time spent planning, seconds.
    """

    status: ExecStatus
    reason: str
    plan: PushPlan | None = None
    report: ExecReport | None = None
    planned_directions: tuple[Direction, ...] = ()
    tried_directions: tuple[Direction, ...] = ()
    beyond_reach: bool = False
    tries: int = 0
    planning_s: float = 0.0


def standing_target(points_world: np.ndarray, table_z_m: float) -> PushTarget:
    """The box of an object's points (N, 3) reaching down to the table at ``table_z_m``."""
    pts = np.asarray(points_world, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError(f"target points must be (N, 3), got {pts.shape}")
    low = pts.copy()
    low[:, 2] = table_z_m
    return PushTarget.from_points(np.vstack([pts, low]))


def _central_points(ask: PushAsk, retry: RetryConfig, table_z_m: float) -> list[np.ndarray]:
    """The central point (3,) of each try: the caller's own first, then the configured ones
    from the one for this push index on, on the table."""
    centres = [] if ask.central_point_world is None else [np.asarray(ask.central_point_world)]
    n = len(retry.central_points_xy)
    for i in range(retry.tries):
        x, y = retry.central_points_xy[(ask.push_index + i) % n]
        centres.append(np.array([x, y, table_z_m]))
    return centres


def _try_config(
    base: PushConfig,
    ask: PushAsk,
    retry: RetryConfig,
    centre: np.ndarray,
    avoid: tuple[Direction, ...],
) -> PushConfig:
    """The planner's settings of one try: heading for ``centre``, avoiding ``avoid``, and on a
    repeat the finger tips lower on the object, never raised over neighbours."""
    cfg = dataclasses.replace(
        base,
        central_point_world=centre,
        keep_pushable=ask.keep_pushable,
        avoid_directions_world=avoid,
        turn_from_world=ask.turn_from_world,
    )
    if ask.repeat and base.tip_height_fraction is not None:
        cfg = dataclasses.replace(
            cfg,
            tip_height_fraction=retry.repeat_tip_height_fraction,
            tip_engagement_m=retry.repeat_tip_engagement_m,
            raised_push_heights_m=(),
        )
    return cfg


def push_with_retries(
    target: PushTarget,
    workspace: Workspace,
    camera: CameraModel | None,
    obstacles: ObstacleMap | None,
    base: PushConfig,
    ask: PushAsk,
    retry: RetryConfig,
    arms: Callable[[], list[ArmModel]],
    execute: Callable[[PushPlan], ExecReport],
) -> PushResult:
    """Plan and execute one push of ``target``, trying again as the module docstring says.

    Args:
        target: the object's box.
        workspace: where the hand may go; its floor is the table.
        camera: the camera that must keep the object in view (None: no view constraint).
        obstacles: the other objects the hand keeps clear of (None: none known).
        base: planner settings (push distance, forces, …); each try replaces its central
            point, ``keep_pushable``, the directions to avoid and, on a repeat, the tips'
            height.
        ask: what the caller knows about this push.
        retry: the policy's settings.
        arms: the arms that may push, as they stand now (called before each try; an empty
            list ends the push).
        execute: executes a plan (:func:`~manipulation.executor.execute_plan` with the arm's
            moves) and returns its report.
    """
    tries = _Tries(target, workspace, obstacles, ask)
    centres = _central_points(ask, retry, workspace.table_z_m)
    for i in range(retry.tries):
        cfg = _try_config(base, ask, retry, centres[i], tries.avoid)
        models = arms()
        if not models:
            tries.notes.append("no arm to push with")
            tries.far = False
            break
        plan = tries.plan(models, camera, cfg)
        if plan is None:
            continue
        report = tries.run(plan, execute)
        if report.status is ExecStatus.PUSHED:
            reason = "pushed" if i == 0 else f"pushed (try {i + 1})"
            return tries.result(ExecStatus.PUSHED, reason, i + 1)
        tries.notes.append(prefixed(report.status.value, report.reason))
        if not tries.again(report, cfg):
            break
    status = ExecStatus.UNREACHABLE if tries.report is None else tries.report.status
    return tries.result(status, "; ".join(said_once(tries.notes, 0)), len(tries.notes))


@dataclass
class _Tries:
    """The tries of one push: what was planned and executed, and what to avoid next."""

    target: PushTarget
    workspace: Workspace
    obstacles: ObstacleMap | None
    ask: PushAsk
    avoid: tuple[Direction, ...] = ()
    tried: list[Direction] = dataclasses.field(default_factory=list)
    planned: list[Direction] = dataclasses.field(default_factory=list)
    notes: list[str] = dataclasses.field(default_factory=list)
    far: bool = True  # every try refused as beyond the arms' reach
    planning_s: float = 0.0
    last_plan: PushPlan | None = None
    report: ExecReport | None = None

    def __post_init__(self) -> None:
        self.avoid = tuple(self.ask.avoid_directions_world) if self.ask.repeat else ()
        self.tried = list(self.avoid)

    def plan(
        self, models: list[ArmModel], camera: CameraModel | None, cfg: PushConfig
    ) -> PushPlan | None:
        """The plan of this try, or ``None`` (refused: the reason noted)."""
        t0 = time.perf_counter()
        try:
            new = plan_push(self.target, models, self.workspace, camera, cfg, self.obstacles)
        except IntersegError as exc:
            self.far = self.far and isinstance(exc, PushRefusedError) and exc.beyond_reach
            self.notes.append(prefixed("refused", str(exc)))
            return None
        finally:
            self.planning_s += time.perf_counter() - t0
        self.far = False
        return new

    def run(self, plan: PushPlan, execute: Callable[[PushPlan], ExecReport]) -> ExecReport:
        self.last_plan = plan
        d = plan.push_vector_world
        self.planned.append((float(d[0]), float(d[1])))
        self.tried.append((float(d[0]), float(d[1])))
        self.report = execute(plan)
        return self.report

    def again(self, report: ExecReport, cfg: PushConfig) -> bool:
        """Whether the push is tried again after ``report`` (and from where): after a contact
        the hand got away from, with the spot it met marked as taken; after a failure the
        arm reported before the push began (its path, its IK), once the hand is back, from
        another side. Not after a stop, a failure on the way (no answer), or one after the
        push stage (the object moved)."""
        assert self.last_plan is not None
        d = self.last_plan.push_vector_world
        if report.status is ExecStatus.CONTACT:
            hit = next((o for _, o in report.outcomes if o.status is MoveStatus.CONTACT), None)
            if hit is None or not report.recovered:
                return False
            logger.info("contact (%s); planning the push again from another side", report.reason)
            if self.obstacles is None:
                self.obstacles = obstacle_map(np.zeros((0, 3)), self.workspace, self.target)
            self.obstacles, cfg = after_contact(self.obstacles, hit.T_world_ee, d, cfg)
            self.avoid = cfg.avoid_directions_world
            return True
        if (
            report.status is ExecStatus.FAILED
            and report.stage in BEFORE_PUSH
            and report.recovered
            and not report.unanswered
        ):
            logger.info("%s; planning the push again from another side", report.reason)
            self.avoid = (*self.avoid, (float(d[0]), float(d[1])))
            return True
        return False

    def result(self, status: ExecStatus, reason: str, n_tries: int) -> PushResult:
        pushed = status is ExecStatus.PUSHED
        return PushResult(
            status,
            reason,
            self.last_plan,
            self.report,
            tuple(self.planned),
            tuple(self.tried),
            False if pushed else self.far,
            n_tries,
            self.planning_s,
        )
