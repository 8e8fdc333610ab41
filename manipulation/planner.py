"""Planning a guarded push (paper §III-B).

The object is pushed a fixed distance (10–20 cm) towards a central point in front of the robot,
so that it stays on the table and in the camera's view. The hand approaches well above the
object, is lowered beside it under a low force limit (an unexpected contact stops it), pushes
under a higher limit, lifts and leaves the camera's view; with an obstacle map, the lowering and
the lift are slow only near what the hand could meet (:mod:`manipulation.guarded`). Of several
arms the best-placed one is chosen: the one that can push closest to the preferred direction
with the largest joint-limit margin.

The TCP pushes at 40 % of the object's height, 5–8 cm above the table, and a low object about
its middle (the finger tips no higher than half its height, or 2 cm below its top when that is
higher; see :func:`push_height_m`): the hand neither passes over a banana nor meets a tall box
with its body. The hand's long axis lies across the push (optionally turned along it, its
narrow side leading, when every upright push would lower it onto a neighbour). An object that
reaches up to the hand body is pushed with the tool tilted forward (45°) so that the finger tips
lead and touch it low; pushed by the upright hand body or wrist, a tall object topples. When
the central point cannot be reached, directions turned away from it (in 22.5° steps, all the
way round) are tried.

Given an :class:`~manipulation.clearance.ObstacleMap` of the other objects (the scene cloud
without the target), the directions are ranked by what they would run into
(:mod:`manipulation.ranking`): the object's path should be free and the push should slide it
rather than tip it, the object must stay where the arm can push it again, the hand is lowered
onto free table and its sweep should be free (a push a little higher lets the hand body pass
over low neighbours; a 10 cm push may keep the object within reach; when no push keeps it
within reach, the one that leaves it least far out); then the preferred tilt and the smallest
turn from the central point win. A contact reported by a guarded move can be marked in the map
(:func:`mark_contact`) before planning again.

Pure: numpy in, :class:`bus.messages.CartesianMove` out. Every waypoint is checked against the
table workspace and the arm's IK before a plan is returned; a target that cannot be pushed is
refused with :class:`PushRefusedError` and its reasons.

The planning is split by stage: :mod:`manipulation.push_types` (what to push, where the hand
may go, the settings and the plan), :mod:`manipulation.rotations` (the hand's orientation,
quaternions), :mod:`manipulation.hand` (the hand's shape, the push height),
:mod:`manipulation.visibility` (occlusion prediction), :mod:`manipulation.candidates` (every
push that keeps the object on the table and in view, checked against the obstacles),
:mod:`manipulation.ranking` (the order they are tried in), :mod:`manipulation.guarded` (where
the lowering and the lift must be slow) and this module (the arms' IK, the
stages and waypoints of the plan). The names importers use are re-exported here.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np

from bus.errors import InputError
from bus.messages import CartesianMove
from bus.wording import said_once
from manipulation.candidates import Candidate, candidates, obstacle_map, push_frame
from manipulation.clearance import ObstacleMap
from manipulation.guarded import split_heights
from manipulation.hand import after_contact, hand_points_world, mark_contact, push_height_m
from manipulation.kinematics import ArmModel
from manipulation.push_types import (
    BEYOND_REACH,
    CameraModel,
    PlannedMove,
    PushConfig,
    PushPlan,
    PushRefusedError,
    PushTarget,
    Stage,
    Workspace,
)
from manipulation.ranking import ranked
from manipulation.rotations import (
    hand_flips,
    hand_orientation_xyzw,
    matrix_from_quat_xyzw,
    push_rotation,
    quat_xyzw_from_matrix,
    rotate,
    rotation_between,
    tool_axis_world,
)
from manipulation.visibility import hidden_share

__all__ = [
    "BEYOND_REACH",
    "CameraModel",
    "PlannedMove",
    "PushConfig",
    "PushPlan",
    "PushRefusedError",
    "PushTarget",
    "Stage",
    "Workspace",
    "after_contact",
    "free_lowering",
    "hand_orientation_xyzw",
    "hand_points_world",
    "hidden_share",
    "mark_contact",
    "matrix_from_quat_xyzw",
    "obstacle_map",
    "plan_push",
    "push_height_m",
    "push_rotation",
    "quat_xyzw_from_matrix",
    "reachability_check",
    "tool_axis_world",
]

logger = logging.getLogger(__name__)


def plan_push(
    target: PushTarget,
    arms: Sequence[ArmModel],
    workspace: Workspace,
    camera: CameraModel | None,
    config: PushConfig | None = None,
    obstacles: ObstacleMap | None = None,
) -> PushPlan:
    """Plan a guarded push of ``target`` with the best-placed of ``arms``.

    With an obstacle map, the directions are ranked by what they would run into
    (:mod:`manipulation.ranking`: a free path for the object and a push that slides it
    rather than tips it first); within each, the preferred tilt and the smallest turn from
    the central point come first. The approach
    passes above the obstacles around the target (or, where the arm cannot reach so high, at
    the target's own clearance).

    Args:
        target: the object's box, world frame.
        arms: one or more arms with their base poses.
        workspace: where the hand may go; its x–y extent is the table.
        camera: the camera whose view must keep the object; ``None`` skips the view tests.
        config: planner settings.
        obstacles: the other objects on the table (see :func:`obstacle_map`); ``None``
            plans as if the table were otherwise empty.

    Returns:
        A :class:`PushPlan` whose every waypoint is inside ``workspace`` and reachable.

    Raises:
        PushRefusedError: no arm and direction satisfies every constraint (reasons attached).
        InputError: no arms, or a target outside the table.
    """
    cfg = config or PushConfig()
    if not arms:
        raise InputError("plan_push needs at least one arm")
    try:
        return _plan_push(target, arms, workspace, camera, cfg, obstacles, True)
    except PushRefusedError as exc:
        if obstacles is None:
            raise
        # Above a tall neighbour the arm may not reach; pass at the target's own height
        # (the approach is guarded too).
        logger.info("no push above the neighbours (%s); approaching lower", exc)
        return _plan_push(target, arms, workspace, camera, cfg, obstacles, False)


def _plan_push(
    target: PushTarget,
    arms: Sequence[ArmModel],
    workspace: Workspace,
    camera: CameraModel | None,
    cfg: PushConfig,
    obstacles: ObstacleMap | None,
    raise_approach: bool,
) -> PushPlan:
    """:func:`plan_push`; ``raise_approach``: the approach passes above the obstacles too."""
    frame = push_frame(target, arms, workspace, cfg, obstacles, raise_approach)
    found = candidates(target, frame, workspace, camera, cfg, obstacles)
    # A tall object is better pushed tilted in another direction than upright in the preferred
    # one (upright, the hand body or the wrist would hit it high and topple it).
    order = free_lowering(ranked(found, target, arms, cfg, frame.tilts[0]))
    free = sum(not g.clearance.path for g in order)
    logger.info("%d of %d candidate pushes have a free path for the object", free, len(order))
    if order[0].turned:
        logger.info("every upright push lowers the hand onto another object; turning the hand")
    arm_reasons: list[str] = []
    for geo in order:
        split = split_heights(geo, target, obstacles, cfg, frame.safe_z, workspace.table_z_m)
        plan = _plan_with_best_arm(
            geo, arms, workspace, camera, cfg, frame.safe_z, arm_reasons, split
        )
        if plan is not None:
            return plan
    shown = said_once(arm_reasons, 3)
    beyond = bool(arm_reasons) and all(r.endswith(BEYOND_REACH) for r in arm_reasons)
    raise PushRefusedError("the target is not reachable by any arm", shown, beyond)


def free_lowering(order: Sequence[Candidate]) -> list[Candidate]:
    """The ranked candidates whose lowered hand would not land on another object's points
    (``Clearance.touching``: a hand lowered onto a neighbour stops on the contact, and presses
    on it, so such a push is never chosen); those that only come within the obstacle
    clearances stay, in the ranking's order (shallowest first).

    Raises:
        PushRefusedError: every push would lower the hand onto another object, or every one
            that does not would leave the object hidden while one in sight would lower it
            onto another (neither is chosen: the push is left for when a neighbour moved).
    """
    free = [g for g in order if not g.clearance.touching]
    if not free:
        raise PushRefusedError("every push would lower the hand onto another object")
    if free[0].clearance.hidden and any(not g.clearance.hidden for g in order):
        raise PushRefusedError(
            "every push that keeps the object in sight would lower the hand onto another "
            "object; the others would hide it"
        )
    return free


def _plan_with_best_arm(
    geo: Candidate,
    arms: Sequence[ArmModel],
    workspace: Workspace,
    camera: CameraModel | None,
    cfg: PushConfig,
    safe_z: float,
    arm_reasons: list[str],
    split: tuple[float | None, float | None] = (None, None),
) -> PushPlan | None:
    """The plan of candidate ``geo`` with the best-placed arm that can follow it (the largest
    joint-limit margin over its waypoints first), or ``None``; why each arm failed is
    appended to ``arm_reasons``. ``split``: the heights where the lowering turns slow and the
    lift fast (:func:`manipulation.guarded.split_heights`)."""
    n = cfg.straight_line_checks
    line = [
        geo.start_world + (geo.end_world - geo.start_world) * (i + 1) / (n + 1) for i in range(n)
    ]
    lifted = np.array([geo.end_world[0], geo.end_world[1], safe_z])
    passing: list[tuple[float, int, ArmModel, np.ndarray]] = []
    for index, arm in enumerate(arms):
        for flip in hand_flips(geo.direction, arm, geo.turned):
            R = push_rotation(geo.direction, geo.tilt_rad, flip, geo.turned)
            ok, margin, why = ik_chain(
                arm, [geo.pre_world, geo.start_world, *line, geo.end_world, lifted], R
            )
            if ok:
                passing.append((margin, index, arm, R))
            else:
                arm_reasons.append(f"{arm.arm_id}: {why}")
    for margin, _, arm, R in sorted(passing, key=lambda t: (-t[0], t[1])):
        for neutral in (True, False):
            plan = _assemble(arm, geo, R, margin, workspace, camera, cfg, safe_z, neutral, split)
            problem = verify_path(arm, plan)
            if problem is None:
                logger.info(
                    "push planned with %s: vector %s, deviation %.0f°, tilt %.0f°, %s",
                    arm.arm_id,
                    np.round(plan.push_vector_world, 3).tolist(),
                    np.degrees(plan.deviation_rad),
                    np.degrees(plan.tilt_rad),
                    geo.clearance.describe(),
                )
                return plan
            arm_reasons.append(f"{arm.arm_id}: {problem}")
    return None


def ik_chain(
    arm: ArmModel, points: Sequence[np.ndarray], R_world: np.ndarray | None = None
) -> tuple[bool, float, str]:
    """IK every point in order with the full hand orientation ``R_world`` (3, 3) (``None``:
    pointing down, turn free), each seeded with the previous solution."""
    q = arm.q_seed
    margin = 0.5
    for i, p in enumerate(points):
        if not arm.roughly_reachable(p):
            return False, 0.0, f"({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) {BEYOND_REACH}"
        # Later points start from the previous solution: restarts would only find another
        # configuration, which the arm could not reach along a straight line anyway.
        res = arm.ik_world(p, q_seed=q, R_world=R_world, restarts=None if i == 0 else 0)
        if not res.success:
            return (
                False,
                0.0,
                f"no IK for ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) with the hand so turned, "
                f"error {res.position_error_m * 100:.1f} cm: {BEYOND_REACH}",
            )
        q = res.q
        margin = min(margin, res.limit_margin)
    return True, margin, ""


def _retreat_point(
    arm: ArmModel,
    workspace: Workspace,
    camera: CameraModel | None,
    from_world: np.ndarray,
    R_world: np.ndarray | None,
) -> np.ndarray | None:
    """A reachable point of the workspace out of the camera's view, nearest the arm base."""
    if camera is None:
        return None
    lo, hi = workspace.min_world, workspace.max_world
    zs = np.linspace(hi[2], 0.5 * (lo[2] + hi[2]), 3)
    xs = np.linspace(lo[0], hi[0], 7)
    ys = np.linspace(lo[1], hi[1], 7)
    grid = np.array([[x, y, z] for z in zs for x in xs for y in ys])
    ok = np.array([workspace.violation(p) is None for p in grid])
    grid = grid[ok]
    # The whole hand must be out of view: test a small box around the TCP.
    hand = np.array(
        [[dx, dy, dz] for dx in (-0.05, 0.05) for dy in (-0.05, 0.05) for dz in (0, 0.15)]
    )
    out = np.array([not np.any(camera.in_view(p + hand)) for p in grid]) if len(grid) else grid
    grid = grid[out] if len(grid) else grid
    if len(grid) == 0:
        return None
    order = np.argsort(np.linalg.norm(grid[:, :2] - arm.base_world[:2], axis=1))
    for i in order[:3]:
        if ik_chain(arm, [from_world, grid[i]], R_world)[0]:
            return np.asarray(grid[i])
    return None


def _assemble(
    arm: ArmModel,
    geo: Candidate,
    R_push: np.ndarray,
    margin: float,
    workspace: Workspace,
    camera: CameraModel | None,
    cfg: PushConfig,
    safe_z: float,
    neutral_travel: bool,
    split: tuple[float | None, float | None] = (None, None),
) -> PushPlan:
    """The stages of a push whose waypoints passed the IK chain; with ``split`` heights, the
    lowering's part above the first and the lift's above the second run at the approach
    speed, each a move of its own under the stage's force limit."""
    lifted = np.array([geo.end_world[0], geo.end_world[1], safe_z])
    retreat = _retreat_point(arm, workspace, camera, lifted, R_push)
    quat = quat_xyzw_from_matrix(R_push)
    approach, orientations = _approach(arm, geo, quat, workspace, safe_z, neutral_travel)

    def stage(
        name: Stage,
        point: np.ndarray | None,
        speed: float,
        limit: float,
        orientations: np.ndarray | None = None,
    ) -> PlannedMove:
        if point is None:
            return PlannedMove(name, None)
        points = np.atleast_2d(point).astype(np.float64)
        return PlannedMove(
            name,
            CartesianMove(
                points.copy(),
                orientations_xyzw=(
                    np.tile(quat, (len(points), 1)) if orientations is None else orientations
                ),
                speed_mps=speed,
                force_limit_N=limit,
                guarded=True,
                arm_id=arm.arm_id,
            ),
        )

    fast, slow = cfg.approach_speed_mps, cfg.guarded_speed_mps
    down, lift, push = cfg.lower_force_limit_N, cfg.push_force_limit_N, cfg.push_force_limit_N
    slow_from, fast_from = split
    start, end = geo.start_world, geo.end_world
    lowering = [(start, slow)]
    if slow_from is not None:
        lowering.insert(0, (np.array([start[0], start[1], slow_from]), fast))
    lifting = [(lifted, slow)]
    if fast_from is not None:
        lifting = [(np.array([end[0], end[1], fast_from]), slow), (lifted, fast)]
    moves = (
        stage(Stage.APPROACH, approach, fast, cfg.approach_force_limit_N, orientations),
        *(stage(Stage.LOWER, p, speed, down) for p, speed in lowering),
        stage(Stage.PUSH, end, slow, push),
        *(stage(Stage.LIFT, p, speed, lift) for p, speed in lifting),
        stage(Stage.RETREAT, retreat, fast, push),
    )
    for pm in moves:
        if pm.move is not None:
            bad = workspace.check_move(pm.move)
            if bad is not None:  # pragma: no cover - guarded by construction
                raise PushRefusedError(f"planned {pm.stage.value} leaves the workspace: {bad}")
    return PushPlan(
        arm.arm_id,
        moves,
        geo.direction * geo.distance_m,
        geo.object_end_world,
        safe_z,
        geo.deviation_rad,
        margin,
        geo.tilt_rad,
    )


def _approach(
    arm: ArmModel,
    geo: Candidate,
    quat: np.ndarray,
    workspace: Workspace,
    safe_z: float,
    neutral_travel: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The approach's waypoints (N, 3) and orientations (N, 4) x, y, z, w, ending above the
    start in the push orientation ``quat``."""
    approach = geo.pre_world[None, :]
    if arm.q_seed is not None:
        # A hand that starts low over the table first rises straight up, clear of the objects.
        here = arm.fk_world(arm.q_seed)[:3, 3]
        rise = np.array([here[0], here[1], safe_z])
        if (
            here[2] < safe_z - 0.01
            and workspace.violation(rise) is None
            and np.linalg.norm(rise[:2] - geo.pre_world[:2]) > 0.01
        ):
            approach = np.vstack([rise, geo.pre_world])
    orientations = np.tile(quat, (len(approach), 1))
    if neutral_travel:
        # Travel with the gripper pointing straight down (the wrist's neutral turn, the easiest
        # from wherever the arm starts, e.g. folded at home), and turn into the push
        # orientation in place above the start.
        neutral = quat_xyzw_from_matrix(push_rotation(arm.T_world_base[:3, 0], 0.0, False))
        approach = np.vstack([approach, geo.pre_world])
        orientations = np.vstack([np.tile(neutral, (len(approach) - 1, 1)), quat])
    return approach, orientations


def verify_path(
    arm: ArmModel,
    plan: PushPlan,
    step_m: float = 0.02,
    step_rad: float = np.radians(10.0),
    max_jump_rad: float = 0.6,
) -> str | None:
    """Follow the plan as a Cartesian controller would: straight lines (and slerped turns)
    sampled every ``step_m`` / ``step_rad``, IK seeded from the previous sample, and no joint
    jumping more than ``max_jump_rad`` between samples. ``None`` when it can be followed."""
    kin = arm.kinematics
    q = kin.q_ready.copy() if arm.q_seed is None else np.asarray(arm.q_seed, dtype=np.float64)
    first = arm.q_seed is None
    T = arm.fk_world(q)
    p_prev, R_prev = T[:3, 3].copy(), T[:3, :3].copy()
    for pm in plan.moves:
        if pm.move is None:
            continue  # the arm's own home move
        quats = pm.move.orientations_xyzw
        for k, p in enumerate(pm.move.waypoints_world):
            R = R_prev if quats is None else matrix_from_quat_xyzw(quats[k])
            if first:
                res = arm.ik_world(p, R_world=R)
                if not res.success:
                    return f"{pm.stage.value}: no IK at the first waypoint"
                q, p_prev, R_prev, first = res.q, p.copy(), R, False
                continue
            axis, angle = rotation_between(R_prev, R)
            dist = float(np.linalg.norm(p - p_prev))
            n = max(1, int(np.ceil(max(dist / step_m, angle / step_rad))))
            for i in range(1, n + 1):
                u = i / n
                res = arm.ik_world(
                    p_prev + u * (p - p_prev),
                    q_seed=q,
                    R_world=rotate(R_prev, axis, u * angle),
                    restarts=0,
                )
                if not res.success:
                    return (
                        f"{pm.stage.value}: the path leaves the reachable space near waypoint {k}"
                    )
                if float(np.max(np.abs(res.q - q))) > max_jump_rad:
                    return f"{pm.stage.value}: the arm would have to reconfigure near waypoint {k}"
                q = res.q
            p_prev, R_prev = p.copy(), R
    return None


def reachability_check(
    arms: Sequence[ArmModel], height_above_m: float = 0.02
) -> Callable[[np.ndarray], bool]:
    """A ``reachable(centroid_world) -> bool`` for :func:`manipulation.choice.choose_push`.

    A point counts as reachable when some arm reaches it (raised by ``height_above_m``) with
    the gripper pointing down.
    """

    def reachable(p_world: np.ndarray) -> bool:
        p = np.asarray(p_world, dtype=np.float64) + np.array([0.0, 0.0, height_above_m])
        return any(arm.roughly_reachable(p) and arm.ik_world(p).success for arm in arms)

    return reachable
