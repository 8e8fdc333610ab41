"""Planning a guarded push (paper §III-B).

The object is pushed a fixed distance (10–20 cm) towards a central point in front of the robot,
so that it stays on the table and in the camera's view. The hand approaches well above the
object, is lowered beside it under a low force limit (an unexpected contact stops it), pushes
under a higher limit, lifts and leaves the camera's view. Of several arms the best-placed one
is chosen: the one that can push closest to the preferred direction with the largest
joint-limit margin.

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
without the target), the directions are ranked by what they would run into: the object must
stay where the arm can push it again, the hand is lowered onto free table, the object's path
and the hand's sweep should be free (a push a little higher lets the hand body pass over low
neighbours; a 10 cm push may keep the object within reach; when no push keeps it within reach,
the one that leaves it least far out); then the preferred tilt and the smallest turn from the
central point win. A contact reported by a guarded move can be marked in the map
(:func:`mark_contact`) before planning again.

Pure: numpy in, :class:`bus.messages.CartesianMove` out. Every waypoint is checked against the
table workspace and the arm's IK before a plan is returned; a target that cannot be pushed is
refused with :class:`PushRefusedError` and its reasons.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from bus.errors import InputError, IntersegError
from bus.messages import CartesianMove
from manipulation.clearance import ObstacleMap
from manipulation.kinematics import ArmModel

logger = logging.getLogger(__name__)


#: the reason a waypoint fails when it lies beyond the arm's reach
BEYOND_REACH = "beyond the arm's reach"


class PushRefusedError(IntersegError):
    """No arm can push the target safely; ``reasons`` says why, per arm and direction, and
    ``beyond_reach`` whether every way to push it failed only because the hand would have to
    go beyond the arms' reach (the object is out of reach, not in the way of anything): to a
    point farther than an arm reaches, or to one that no joint configuration reaches with
    the hand turned as the push needs (seeds 863, 864, 872 and 891: objects at x 0.72-0.76 m,
    pushed toward the centre from beyond 0.8 m, where the few nearer tries failed only so)."""

    def __init__(
        self, message: str, reasons: Sequence[str] = (), beyond_reach: bool = False
    ) -> None:
        super().__init__(message + ("" if not reasons else ": " + "; ".join(reasons)))
        self.reasons = tuple(reasons)
        self.beyond_reach = beyond_reach


@dataclass(frozen=True)
class Workspace:
    """The box the hand may be commanded in; its x–y extent is the table's.

    Attributes:
        min_world: (3,) float64 lower corner, metres, world frame; ``min_world[2]`` is the
            table surface.
        max_world: (3,) float64 upper corner; ``max_world[2]`` is the highest allowed TCP.
        min_clearance_m: the TCP never goes lower than this above the table.
    """

    min_world: np.ndarray
    max_world: np.ndarray
    min_clearance_m: float = 0.01

    def __post_init__(self) -> None:
        lo = np.asarray(self.min_world, dtype=np.float64)
        hi = np.asarray(self.max_world, dtype=np.float64)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(np.r_[lo, hi])):
            raise InputError(
                f"workspace corners must be finite (3,) vectors, got {lo.shape} and {hi.shape}"
            )
        if not np.all(hi > lo):
            raise InputError(f"workspace max {hi.tolist()} must exceed min {lo.tolist()}")
        object.__setattr__(self, "min_world", lo)
        object.__setattr__(self, "max_world", hi)

    @property
    def table_z_m(self) -> float:
        """Height of the table surface, metres."""
        return float(self.min_world[2])

    @property
    def centre_world(self) -> np.ndarray:
        """(3,) centre of the table surface."""
        c = np.asarray(0.5 * (self.min_world + self.max_world), dtype=np.float64)
        c[2] = self.table_z_m
        return c

    def violation(self, p_world: np.ndarray) -> str | None:
        """Why a TCP position (3,) may not be commanded, or ``None`` when it may."""
        p = np.asarray(p_world, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            return f"waypoint {p!r} is not a finite (3,) position"
        lo = self.min_world.copy()
        lo[2] += self.min_clearance_m
        if np.any(p < lo) or np.any(p > self.max_world):
            return (
                f"waypoint ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) outside the workspace "
                f"{np.round(lo, 3).tolist()}–{np.round(self.max_world, 3).tolist()}"
            )
        return None

    def check_move(self, move: CartesianMove) -> str | None:
        """The first workspace violation among a move's waypoints, or ``None``."""
        for p in move.waypoints_world:
            bad = self.violation(p)
            if bad is not None:
                return bad
        return None


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera for the in-view test.

    Attributes:
        K: (3, 3) float64 intrinsics.
        T_world_cam: (4, 4) float64 camera pose (x right, y down, z forward).
        width: image width, pixels.
        height: image height, pixels.
    """

    K: np.ndarray
    T_world_cam: np.ndarray
    width: int
    height: int

    def __post_init__(self) -> None:
        K = np.asarray(self.K, dtype=np.float64)
        T = np.asarray(self.T_world_cam, dtype=np.float64)
        if K.shape != (3, 3) or T.shape != (4, 4):
            raise InputError(f"camera K must be (3, 3) and T (4, 4), got {K.shape}, {T.shape}")
        if self.width <= 0 or self.height <= 0:
            raise InputError(f"camera image size must be positive, got {self.width}×{self.height}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "T_world_cam", T)

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) float64 (u, v) and depths (N,) metres of world points (N, 3)."""
        pts = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        R, t = self.T_world_cam[:3, :3], self.T_world_cam[:3, 3]
        p_cam = (pts - t) @ R  # = R^T (p - t) row-wise
        z = p_cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = (p_cam @ self.K.T)[:, :2] / z[:, None]
        return uv, z

    def in_view(self, points_world: np.ndarray, margin_px: float = 0.0) -> np.ndarray:
        """(N,) bool: in front of the camera and inside the image by ``margin_px``."""
        uv, z = self.project(points_world)
        ok = z > 1e-3
        ok &= uv[:, 0] >= margin_px
        ok &= uv[:, 0] <= self.width - 1 - margin_px
        ok &= uv[:, 1] >= margin_px
        ok &= uv[:, 1] <= self.height - 1 - margin_px
        return np.asarray(ok & np.all(np.isfinite(uv), axis=1))


def _main_groups(points: np.ndarray, link_m: float, min_share: float) -> np.ndarray:
    """The points (N, 3) of the groups linked by gaps under ``link_m`` that hold at least
    ``min_share`` of them (the largest group always)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = len(points)
    if n < 2 or link_m <= 0:
        return points
    pairs = cKDTree(points).query_pairs(link_m, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, group = connected_components(graph, directed=False)
    sizes = np.bincount(group)
    keep = (sizes >= min_share * n) | (sizes == sizes.max())
    return np.asarray(points[keep[group]])


@dataclass(frozen=True)
class PushTarget:
    """What to push: an axis-aligned box around the object, world frame.

    Attributes:
        min_world: (3,) float64 lower corner, metres.
        max_world: (3,) float64 upper corner, metres.
    """

    min_world: np.ndarray
    max_world: np.ndarray

    def __post_init__(self) -> None:
        lo = np.asarray(self.min_world, dtype=np.float64)
        hi = np.asarray(self.max_world, dtype=np.float64)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(np.r_[lo, hi])):
            raise InputError(f"target box must be finite (3,) corners, got {lo!r}, {hi!r}")
        if np.any(hi < lo):
            raise InputError(f"target box max {hi.tolist()} below min {lo.tolist()}")
        object.__setattr__(self, "min_world", lo)
        object.__setattr__(self, "max_world", hi)

    @staticmethod
    def from_points(
        points_world: np.ndarray, link_m: float = 0.03, min_share: float = 0.1
    ) -> PushTarget:
        """The box around (N, 3) points (non-finite rows dropped), without stray parts: of
        the groups of points linked by gaps under ``link_m``, those holding less than
        ``min_share`` of the points are left out (a hypothesis' few pixels on an object far
        behind it made a 4 cm banana's box 21 cm tall, and the hand passed over it)."""
        pts = np.asarray(points_world, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(f"target points must be (N, 3), got {pts.shape}")
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) == 0:
            raise InputError("target points hold no finite point")
        pts = _main_groups(pts, link_m, min_share)
        return PushTarget(pts.min(axis=0), pts.max(axis=0))

    @staticmethod
    def from_centroid(centroid_world: np.ndarray, extent_m: np.ndarray) -> PushTarget:
        """The box of size ``extent_m`` (3,) centred at ``centroid_world`` (3,)."""
        c = np.asarray(centroid_world, dtype=np.float64)
        e = np.abs(np.asarray(extent_m, dtype=np.float64))
        if c.shape != (3,) or e.shape != (3,):
            raise InputError(f"centroid and extent must be (3,), got {c.shape}, {e.shape}")
        return PushTarget(c - e / 2, c + e / 2)

    @property
    def centre_world(self) -> np.ndarray:
        """(3,) box centre."""
        return np.asarray(0.5 * (self.min_world + self.max_world))

    @property
    def half_extent_m(self) -> np.ndarray:
        """(3,) half sizes."""
        return np.asarray(0.5 * (self.max_world - self.min_world))

    def corners(self, shift_world: np.ndarray | None = None) -> np.ndarray:
        """(8, 3) corners, optionally shifted by (3,)."""
        lo, hi = self.min_world, self.max_world
        c = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        return c if shift_world is None else c + np.asarray(shift_world)


@dataclass(frozen=True)
class PushConfig:
    """Settings of the push planner.

    Attributes:
        push_distance_m: how far the object is to move (10–20 cm).
        central_point_world: (3,) where pushes head (only x, y count); ``None`` = the centre
            of the table workspace.
        approach_clearance_m: the hand passes this far above the object's top.
        standoff_m: gap between the fingers and the object when lowered beside it.
        push_overshoot_m: the hand travels this much beyond the nominal contact, for the
            slack of the contact (the hand's true outline is slimmer than its bounds).
        hand_boxes: the pushing hand as boxes ``(half depth, z_min, z_max)`` in the tool
            frame, metres: half depth along the push (the hand's long axis lies across it),
            z along the tool axis from the TCP, positive towards the finger tips — the closed
            fingers, the hand body and the wrist of a Panda with ``panda_grasptarget`` as TCP.
            The parts below the object's top set how far behind it the hand is lowered.
        tilt_rad: an object that reaches up to the hand body is pushed with the tool tilted
            this much forward, so the finger tips lead and touch it low (a tall object pushed
            by the hand body topples) …
        tilt_above_m: … when its top is more than this above the TCP.
        push_height_fraction: the TCP pushes at this fraction of the object's height …
        min_push_height_m: … but at least this far above the table …
        max_push_height_m: … and at most this far (the TCP height; pushed lower, the hand
            body and wrist of an upright push met tall objects high and toppled them) …
        tip_height_fraction: … while the finger tips stay no higher than this fraction of
            the object's height, so a low object (a banana, a tuna can) is met about its
            middle rather than passed over …
        tip_engagement_m: … or, when that is higher, this far below its top (an object of
            middle height is not pushed lower than it needs: lowered deeper, the hand meets
            its neighbours more often); never lower than the workspace's clearance
            (``tip_height_fraction=None``: the TCP at 5–8 cm whatever the object's height).
        approach_force_limit_N: contact limit of the approach well above the objects (the
            arm's own accelerations show on the wrist sensor).
        lower_force_limit_N: contact limit while lowering beside the object.
        push_force_limit_N: contact limit while pushing.
        approach_speed_mps: speed above the objects.
        guarded_speed_mps: speed of the lowering and the push.
        table_margin_m: the pushed object must stay this far inside the table edge.
        image_margin_px: the pushed object must stay this far inside the image.
        direction_step_rad: alternatives to the preferred direction, in steps of this …
        max_deviation_rad: … up to this far from it (π: all the way round the object).
        straight_line_checks: intermediate points of the push checked by IK.
        hand_half_widths_m: the half widths of ``hand_boxes`` across the push (along the
            hand's long axis), metres.
        obstacle_clearance_m: with an obstacle map, the hand keeps this far (horizontally)
            from other objects where it is lowered and along its push …
        obstacle_margin_m: … and passes this far above their tops.
        path_clearance_m: the pushed object's path counts as free when no other object stands
            within this of its swept footprint.
        pushable_margin_m: directions after which the object's far side (from the arm) plus
            this is out of the arm's reach come after the others …
        approach_margin_m: with an obstacle map, the approach passes above the obstacles
            within the push distance plus this of the target (when the arm reaches so high).
        keep_pushable: … so that the object can be pushed again (``False``: the last push);
        pushable_step_m: … and of those, the ones that leave it less far out of reach first,
            in steps of this (an object already near the edge of reach is pushed along it
            rather than away from the arm);
        short_push_m: with an obstacle map, pushes this long are tried too, for when the full
            distance would leave the object out of reach.
        raised_push_heights_m: with an obstacle map, each direction is also tried this much
            higher (the hand body then passes over low neighbours) …
        max_push_height_fraction: … but no higher than this fraction of the object's height
            (nor than ``max_push_height_m``) …
        min_engagement_m: … and with the finger tips at least this far below its top.
        avoid_directions_world: (x, y) push directions that did not move the object before;
            directions within ``avoid_within_rad`` of one of them come after all others
            (even those that leave the object out of reach).
        turn_when_boxed_in: with an obstacle map, when the upright hand would be lowered onto
            another object in every direction, the hand turned 90° about the tool axis is
            tried too (untilted): its narrow side (the 7 cm hand body, the 2.8 cm finger
            pads) leads and its 21 cm long axis lies along the push, so it fits a gap behind
            an object boxed in by its neighbours; an upright push comes first where both
            are lowered equally freely. Twin runs, lockstep, before -> after: seed 103 obj 4
            and seed 82's boxed-in cubes pushed on push 3 instead of three contacts (0.96 ->
            0.97, 0.95 -> 0.97); seeds 90 and 92 identical; seed 80 first-try contacts 4 ->
            1, push 1 / 2 / 3 ratio 0.958 / 0.963 / 0.986 -> 0.981 / 0.964 / 0.980.
        max_hidden_share: with an obstacle map and a camera, directions after which more
            than this share of the object would be hidden behind other objects
            (:func:`hidden_share`) come after all others but the directions to avoid: after
            those that leave the object less pushable or lower the hand onto another object
            too (an object out of sight is lost to the analysis; a hand lowered onto a
            neighbour stops at the contact, and the push is planned again). They came after
            only those as free of obstacles until seed 893's apple, pushed behind a tall box
            in both trials, was lost. Paired lockstep evals of seeds 860-894 (152 trials,
            before -> after): 893 obj 1 push 3 0.00 / 1.00 -> 0.95 / 0.00 and its second
            trial's push 2 0.00 -> 0.95, 880 obj 1 push 2 0.00 -> 0.96 and 0.99, 893 obj 2
            push 2 0.00 / 1.00 -> 0.98 / 0.01; but 891 obj 2's push 2 met a neighbour three
            times (0.97 -> 0.87, and Table I learned from a 44-pixel view after push 3 lost
            its similar, different and occluded finds) and 890 obj 4's push 3 went 0.97 ->
            0.88. 1: off. Predicted from the
            frame before each push of the eval-push dumps of seeds 190-204 (240 pushes,
            the object's true box and shift): the 7 pushes after which under 30 % of the
            object's pixels were left all predict more than 0.59 hidden; of the 7
            predicting more than 0.85, 5 left under 15 % (4 none), while lower thresholds
            mostly flag objects that stayed in view (the occluder was pushed along too:
            0.84 predicted, 85 % of the pixels left).
    """

    push_distance_m: float = 0.15
    central_point_world: np.ndarray | None = None
    approach_clearance_m: float = 0.10
    push_overshoot_m: float = 0.02
    standoff_m: float = 0.03
    hand_boxes: tuple[tuple[float, float, float], ...] = (
        (0.015, -0.05, 0.011),
        (0.037, -0.135, -0.035),
        (0.094, -0.164, -0.10),
    )
    tilt_rad: float = np.pi / 4
    tilt_above_m: float = 0.03
    push_height_fraction: float = 0.4
    min_push_height_m: float = 0.05
    max_push_height_m: float = 0.08
    tip_height_fraction: float | None = 0.5
    tip_engagement_m: float = 0.02
    approach_force_limit_N: float = 20.0
    lower_force_limit_N: float = 8.0
    push_force_limit_N: float = 30.0
    approach_speed_mps: float = 0.2
    guarded_speed_mps: float = 0.05
    table_margin_m: float = 0.02
    image_margin_px: float = 8.0
    direction_step_rad: float = np.pi / 8
    max_deviation_rad: float = np.pi
    straight_line_checks: int = 2
    hand_half_widths_m: tuple[float, ...] = (0.03, 0.105, 0.06)
    pushable_margin_m: float = 0.08
    approach_margin_m: float = 0.15
    keep_pushable: bool = True
    pushable_step_m: float = 0.03
    short_push_m: float = 0.10
    raised_push_heights_m: tuple[float, ...] = (0.015, 0.03)
    max_push_height_fraction: float = 0.8
    min_engagement_m: float = 0.015
    obstacle_clearance_m: float = 0.015
    obstacle_margin_m: float = 0.01
    path_clearance_m: float = 0.005
    avoid_directions_world: tuple[tuple[float, float], ...] = ()
    avoid_within_rad: float = np.pi / 6
    turn_when_boxed_in: bool = True
    max_hidden_share: float = 0.85

    def __post_init__(self) -> None:
        if not 0.10 <= self.push_distance_m <= 0.20:
            raise InputError(
                f"push_distance_m must be within 0.10–0.20, got {self.push_distance_m}"
            )
        if not self.approach_force_limit_N > 0:
            raise InputError(
                f"approach_force_limit_N must be > 0, got {self.approach_force_limit_N}"
            )
        if not 0.10 <= self.short_push_m <= 0.20:
            raise InputError(f"short_push_m must be within 0.10–0.20, got {self.short_push_m}")
        if len(self.hand_half_widths_m) != len(self.hand_boxes):
            raise InputError(
                f"hand_half_widths_m needs one width per hand box ({len(self.hand_boxes)}), "
                f"got {len(self.hand_half_widths_m)}"
            )
        if not 0 < self.lower_force_limit_N < self.push_force_limit_N:
            raise InputError(
                "force limits must satisfy 0 < lower < push, got "
                f"{self.lower_force_limit_N} and {self.push_force_limit_N}"
            )


class Stage(str, Enum):
    """The stages of a push, in order."""

    APPROACH = "approach"
    LOWER = "lower"
    PUSH = "push"
    LIFT = "lift"
    RETREAT = "retreat"


@dataclass(frozen=True)
class PlannedMove:
    """One stage of a plan.

    Attributes:
        stage: which stage.
        move: the Cartesian move; ``None`` for a retreat to the arm's home pose (the driver's
            out-of-view pose) when no reachable out-of-view point exists in the workspace.
    """

    stage: Stage
    move: CartesianMove | None


@dataclass(frozen=True)
class PushPlan:
    """A checked push.

    Attributes:
        arm_id: the arm that executes it.
        moves: the stages in order.
        push_vector_world: (3,) float64 intended object displacement, metres.
        predicted_end_world: (3,) float64 predicted object centre after the push.
        safe_z_m: height of the approach, lift and retreat, metres.
        deviation_rad: angle between the push and the preferred direction.
        limit_margin: the smallest joint-limit margin over the waypoints (0 … 0.5).
        tilt_rad: the tool's forward tilt (0 = pointing straight down).
    """

    arm_id: str
    moves: tuple[PlannedMove, ...]
    push_vector_world: np.ndarray
    predicted_end_world: np.ndarray
    safe_z_m: float
    deviation_rad: float
    limit_margin: float
    tilt_rad: float = 0.0

    def waypoints(self) -> np.ndarray:
        """(N, 3) every commanded waypoint in order."""
        parts = [m.move.waypoints_world for m in self.moves if m.move is not None]
        return np.vstack(parts) if parts else np.zeros((0, 3))


def _unit_xy(v: np.ndarray) -> np.ndarray | None:
    n = float(np.hypot(v[0], v[1]))
    return None if n < 1e-6 else np.array([v[0] / n, v[1] / n, 0.0])


def _rotate_xy(d: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], 0.0])


@dataclass(frozen=True)
class _Clearance:
    """What a push would run into, by the obstacle map (all ``False`` without one).

    Attributes:
        lowering: the hand lowered beside the object would land on another object …
        lowering_depth_m: … this far below that object's top (plus the margin).
        sweep: the hand pushing would run into another object.
        path: the pushed object would be pushed into another object.
        hidden: the pushed object would end behind another, out of the camera's sight
            (:func:`hidden_share` above ``PushConfig.max_hidden_share``).
    """

    lowering: bool = False
    sweep: bool = False
    path: bool = False
    lowering_depth_m: float = 0.0
    hidden: bool = False

    def describe(self) -> str:
        parts = [
            name
            for name, bad in (
                ("the hand would be lowered onto another object", self.lowering),
                ("the hand would run into another object", self.sweep),
                ("the object would be pushed into another", self.path),
                ("the object would end hidden behind another", self.hidden),
            )
            if bad
        ]
        return "; ".join(parts) or "clear"


@dataclass(frozen=True)
class _Geometry:
    direction: np.ndarray
    deviation_rad: float
    pre_world: np.ndarray
    start_world: np.ndarray
    end_world: np.ndarray
    object_end_world: np.ndarray
    tilt_rad: float
    distance_m: float
    clearance: _Clearance = _Clearance()
    level: int = 0  # 0: the planned push height, k: the k-th raised one
    turned: bool = False  # the hand's long axis along the push (see _turned)


def _directions(preferred: np.ndarray, cfg: PushConfig) -> list[tuple[np.ndarray, float]]:
    out = [(preferred, 0.0)]
    k = 1
    while k * cfg.direction_step_rad <= cfg.max_deviation_rad + 1e-9:
        a = k * cfg.direction_step_rad
        out.append((_rotate_xy(preferred, a), a))
        if a < np.pi - 1e-9:  # the half turn only once
            out.append((_rotate_xy(preferred, -a), a))
        k += 1
    return out


def _hand_samples(cfg: PushConfig, tilt_rad: float) -> np.ndarray:
    """(M, 3) samples of the hand's volume: (forward along the push, across it, height) from
    the TCP, about 2 cm apart."""
    c, s = np.cos(tilt_rad), np.sin(tilt_rad)
    pts = []
    for (half, z_min, z_max), width in zip(cfg.hand_boxes, cfg.hand_half_widths_m, strict=True):
        n_y = max(2, int(np.ceil(2 * width / 0.02)) + 1)
        for x in np.linspace(-half, half, max(2, int(np.ceil(2 * half / 0.02)) + 1)):
            for z in np.linspace(z_min, z_max, max(2, int(np.ceil((z_max - z_min) / 0.02)) + 1)):
                for y in np.linspace(-width, width, n_y):
                    pts.append((x * c + z * s, y, x * s - z * c))
    return np.asarray(pts, dtype=np.float64)


def _turned(cfg: PushConfig) -> PushConfig:
    """The hand turned 90° about the tool axis: each box's depth along the push and half
    width across it swap."""
    boxes = tuple(
        (w, z_min, z_max)
        for (_, z_min, z_max), w in zip(cfg.hand_boxes, cfg.hand_half_widths_m, strict=True)
    )
    return dataclasses.replace(
        cfg, hand_boxes=boxes, hand_half_widths_m=tuple(b[0] for b in cfg.hand_boxes)
    )


def hidden_share(
    target: PushTarget,
    shift_world: np.ndarray,
    obstacles: ObstacleMap,
    camera: CameraModel,
    samples: int = 5,
    tolerance_m: float = 0.005,
) -> float:
    """The share of the target's box, moved by ``shift_world`` (3,), that the obstacles
    would hide from the camera: of sample points on its top face and on the side faces
    turned to the camera (``samples`` × ``samples`` on each), those whose line of sight
    passes more than ``tolerance_m`` below an obstacle's top outside the box's own
    footprint. The map holds what the camera saw of the other objects, so a hidden point
    is hidden by a surface seen in front of it; what stands unseen behind them is table.

    Raises:
        InputError: the shift is not 3 finite numbers, or ``samples`` is below 2.
    """
    shift = np.asarray(shift_world, dtype=np.float64).reshape(-1)
    if shift.shape != (3,) or not np.all(np.isfinite(shift)):
        raise InputError(f"shift_world must be 3 finite numbers (metres), got {shift_world!r}")
    if samples < 2:
        raise InputError(f"hidden_share needs at least 2 samples per side, got {samples}")
    top = obstacles.highest_m
    if top <= obstacles.table_z_m:
        return 0.0  # nothing stands on the table to hide it
    lo, hi = target.min_world + shift, target.max_world + shift
    eye = np.asarray(camera.T_world_cam[:3, 3], dtype=np.float64)
    u = np.linspace(0.0, 1.0, samples)
    faces = []
    grid = np.meshgrid(u, u, indexing="ij")
    a, b = grid[0].reshape(-1), grid[1].reshape(-1)

    def face(axis: int, value: float) -> np.ndarray:
        others = [i for i in range(3) if i != axis]
        p = np.empty((len(a), 3))
        p[:, axis] = value
        p[:, others[0]] = lo[others[0]] + a * (hi[others[0]] - lo[others[0]])
        p[:, others[1]] = lo[others[1]] + b * (hi[others[1]] - lo[others[1]])
        return p

    if eye[2] > hi[2]:
        faces.append(face(2, hi[2]))
    for axis in (0, 1):
        if eye[axis] > hi[axis]:
            faces.append(face(axis, hi[axis]))
        elif eye[axis] < lo[axis]:
            faces.append(face(axis, lo[axis]))
    if not faces:
        return 0.0
    pts = np.vstack(faces)
    ray = eye - pts
    # march each sight line until it passes above the highest obstacle
    with np.errstate(divide="ignore", invalid="ignore"):
        t_end = np.where(ray[:, 2] > 1e-9, (top - pts[:, 2]) / ray[:, 2], 1.0)
    t_end = np.clip(t_end, 0.0, 1.0)
    run = float(np.max(np.hypot(ray[:, 0], ray[:, 1]) * t_end))
    n = max(2, int(np.ceil(run / (0.5 * obstacles.cell_m))) + 1)
    t = np.linspace(0.0, 1.0, n)[1:][None, :] * t_end[:, None]  # (N, S)
    along = pts[:, None, :] + t[..., None] * ray[:, None, :]
    xy = along[..., :2].reshape(-1, 2)
    own = np.all((xy >= lo[:2] - obstacles.cell_m) & (xy <= hi[:2] + obstacles.cell_m), axis=1)
    under = obstacles.top_at(xy) > along[..., 2].reshape(-1) + tolerance_m
    hidden = (under & ~own).reshape(t.shape).any(axis=1)
    return float(hidden.mean())


def _clearance(
    geo: _Geometry,
    target: PushTarget,
    hand: np.ndarray,
    near: ObstacleMap,
    touching: ObstacleMap,
    cfg: PushConfig,
) -> _Clearance:
    """Check a push against the obstacle map: ``near`` dilated by the hand's clearance,
    ``touching`` by the object's."""
    d = geo.direction[:2]
    n = np.array([-d[1], d[0]])
    hand_xy = hand[:, 0:1] * d + hand[:, 1:2] * n
    z = geo.start_world[2] + hand[:, 2]
    margin = cfg.obstacle_margin_m

    def depth(offset_xy: np.ndarray, margin_m: float) -> float:
        xy = geo.start_world[:2] + hand_xy + offset_xy
        return max(float(np.max(near.top_at(xy) + margin_m - z)), 0.0)

    def hits(offset_xy: np.ndarray, margin_m: float) -> bool:
        return depth(offset_xy, margin_m) > 0.0

    # Lowered straight down: the hand's volume at the start covers every column it passed.
    lowering_depth = depth(np.zeros(2), margin)
    travel = float(np.linalg.norm(geo.end_world[:2] - geo.start_world[:2]))
    steps = np.linspace(0.0, travel, max(2, int(np.ceil(travel / 0.01)) + 1))[1:]
    sweep = any(hits(t * d, 0.0) for t in steps)
    # The object's footprint swept along the push.
    lo, hi = target.min_world[:2], target.max_world[:2]
    gx = np.linspace(lo[0], hi[0], max(2, int(np.ceil((hi[0] - lo[0]) / 0.01)) + 1))
    gy = np.linspace(lo[1], hi[1], max(2, int(np.ceil((hi[1] - lo[1]) / 0.01)) + 1))
    foot = np.array([[x, y] for x in gx for y in gy])
    shift = geo.object_end_world[:2] - target.centre_world[:2]
    path_steps = np.linspace(0.0, 1.0, max(2, int(np.ceil(np.linalg.norm(shift) / 0.01)) + 1))
    swept = np.vstack([foot + u * shift for u in path_steps])
    path = bool(np.any(touching.top_at(swept) > touching.table_z_m + cfg.obstacle_margin_m))
    return _Clearance(lowering_depth > 0.0, sweep, path, lowering_depth)


def _hand_points(cfg: PushConfig, tilt_rad: float) -> np.ndarray:
    """(M, 2) samples of the hand outline: (forward along the push, height) from the TCP."""
    c, s = np.cos(tilt_rad), np.sin(tilt_rad)
    pts = [
        (x * c + z * s, x * s - z * c)
        for half, z_min, z_max in cfg.hand_boxes
        for x in np.linspace(-half, half, 5)
        for z in np.linspace(z_min, z_max, 6)
    ]
    return np.asarray(pts, dtype=np.float64)


def tool_axis_world(direction_world: np.ndarray, tilt_rad: float) -> np.ndarray:
    """(3,) tool z axis: down, tilted by ``tilt_rad`` towards the push direction."""
    d = np.array([direction_world[0], direction_world[1], 0.0])
    d /= np.linalg.norm(d)
    return np.asarray(np.cos(tilt_rad) * np.array([0.0, 0.0, -1.0]) + np.sin(tilt_rad) * d)


def _geometry(
    target: PushTarget,
    direction: np.ndarray,
    deviation: float,
    workspace: Workspace,
    camera: CameraModel | None,
    cfg: PushConfig,
    safe_z: float,
    push_z: float,
    tilt_rad: float,
    distance_m: float,
) -> tuple[_Geometry | None, str]:
    c = target.centre_world
    half = target.half_extent_m
    support = abs(direction[0]) * half[0] + abs(direction[1]) * half[1]
    hand = _hand_points(cfg, tilt_rad)
    # The hand must clear the table with its lowest point …
    push_z = max(push_z, workspace.table_z_m + workspace.min_clearance_m - float(hand[:, 1].min()))
    # … and is lowered behind the object by the reach of its parts below the object's top.
    below_top = hand[:, 1] < float(target.max_world[2]) - push_z + 0.005
    radius = max(float(hand[below_top, 0].max()) if below_top.any() else 0.0, 0.0)
    back = support + cfg.standoff_m + radius
    shift = direction * distance_m
    start = np.array([c[0] - direction[0] * back, c[1] - direction[1] * back, push_z])
    travel = distance_m + cfg.standoff_m + cfg.push_overshoot_m
    end = start + direction * travel
    pre = np.array([start[0], start[1], safe_z])
    # The object must stay on the table …
    corners = target.corners(shift)
    lo = workspace.min_world[:2] + cfg.table_margin_m
    hi = workspace.max_world[:2] - cfg.table_margin_m
    if np.any(corners[:, :2] < lo) or np.any(corners[:, :2] > hi):
        return None, "object would leave the table"
    # … and in view.
    if camera is not None and not np.all(camera.in_view(corners, cfg.image_margin_px)):
        return None, "object would leave the camera's view"
    for p in (pre, start, end):
        bad = workspace.violation(p)
        if bad is not None:
            return None, bad
    return _Geometry(direction, deviation, pre, start, end, c + shift, tilt_rad, distance_m), ""


def _ik_chain(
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
        if _ik_chain(arm, [from_world, grid[i]], R_world)[0]:
            return np.asarray(grid[i])
    return None


def quat_xyzw_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) x, y, z, w of a (3, 3) rotation matrix."""
    m = np.asarray(R, dtype=np.float64)
    tr = float(np.trace(m))
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = s / 4
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    out = np.asarray(q, dtype=np.float64)
    return out / np.linalg.norm(out)


def push_rotation(
    direction_world: np.ndarray, tilt_rad: float, flip: bool, turned: bool = False
) -> np.ndarray:
    """The pushing hand orientation (3, 3), world frame: tool z down (tilted ``tilt_rad``
    towards the push), the hand's long axis (tool y) across the push, tool x along the push
    (``flip``: against it — the hand is symmetric under a half turn about tool z);
    ``turned``: a quarter turn further about tool z, the long axis along the push."""
    d = np.array([direction_world[0], direction_world[1], 0.0])
    d /= np.linalg.norm(d)
    z = tool_axis_world(d, tilt_rad)
    x = np.cos(tilt_rad) * d + np.sin(tilt_rad) * np.array([0.0, 0.0, 1.0])
    if flip:
        x = -x
    y = np.cross(z, x)
    if turned:
        x, y = y, -x
    return np.column_stack([x, y, z])


def _flips(direction_world: np.ndarray, arm: ArmModel, turned: bool = False) -> tuple[bool, bool]:
    """Both half turns of the hand, the one whose tool x is nearer the arm's forward axis
    (least wrist turn) first."""
    x = push_rotation(direction_world, 0.0, False, turned)[:2, 0]
    flip = float(x @ arm.T_world_base[:2, 0]) < 0
    return (flip, not flip)


def hand_orientation_xyzw(
    direction_world: np.ndarray, arm: ArmModel, tilt_rad: float = 0.0
) -> np.ndarray:
    """The preferred pushing orientation (4,) x, y, z, w (see :func:`push_rotation`): of the
    two half turns, the one nearer the arm's forward axis."""
    return quat_xyzw_from_matrix(
        push_rotation(direction_world, tilt_rad, _flips(direction_world, arm)[0])
    )


def obstacle_map(
    points_world: np.ndarray, workspace: Workspace, target: PushTarget, cell_m: float = 0.01
) -> ObstacleMap:
    """The obstacles for pushing ``target``: the scene points (N, 3) over the table's
    workspace, the target's own box (and a margin around it) left out."""
    return ObstacleMap.from_points(
        points_world,
        workspace.min_world[:2],
        workspace.max_world[:2],
        workspace.table_z_m,
        target.min_world,
        target.max_world,
        cell_m=cell_m,
    )


def hand_points_world(T_world_tcp: np.ndarray, config: PushConfig | None = None) -> np.ndarray:
    """(M, 3) samples of the hand's volume (``hand_boxes``, about 2 cm apart) at the TCP pose
    ``T_world_tcp`` (4, 4) of a push orientation (tool x along the push, y across it)."""
    cfg = config or PushConfig()
    local = _hand_samples(cfg, 0.0)  # (forward, across, height) = (x, y, -z) in the tool frame
    tool = np.column_stack([local[:, 0], local[:, 1], -local[:, 2]])
    T = np.asarray(T_world_tcp, dtype=np.float64)
    return np.asarray(tool @ T[:3, :3].T + T[:3, 3])


def mark_contact(
    obstacles: ObstacleMap,
    T_world_tcp: np.ndarray,
    config: PushConfig | None = None,
    depth_m: float = 0.04,
) -> ObstacleMap:
    """The obstacle map with what the hand met at ``T_world_tcp`` (4, 4): the cells under the
    hand's lowest parts (within ``depth_m`` of its lowest point) are taken up to their height,
    so a new plan lowers the hand elsewhere."""
    pts = hand_points_world(T_world_tcp, config)
    low = pts[pts[:, 2] <= float(pts[:, 2].min()) + depth_m]
    return obstacles.with_points(low, radius_m=0.01)


def after_contact(
    obstacles: ObstacleMap,
    T_world_tcp: np.ndarray,
    push_vector_world: np.ndarray,
    config: PushConfig,
) -> tuple[ObstacleMap, PushConfig]:
    """What planning again after a push stopped on contact knows: the spot the hand met at
    ``T_world_tcp`` (4, 4) is taken (:func:`mark_contact`) and the push's direction
    (``push_vector_world``, (3,)) comes after the others (``avoid_directions_world``) — it may
    have been the arm, not the hand, that met something, with the hand's own spot free."""
    d = np.asarray(push_vector_world, dtype=np.float64)
    avoid = (*config.avoid_directions_world, (float(d[0]), float(d[1])))
    return (
        mark_contact(obstacles, T_world_tcp, config),
        dataclasses.replace(config, avoid_directions_world=avoid),
    )


def push_height_m(object_height_m: float, config: PushConfig | None = None) -> float:
    """How high above the table the TCP pushes an object ``object_height_m`` tall.

    ``push_height_fraction`` of its height within ``min_push_height_m``–``max_push_height_m``,
    lowered so that the finger tips (``hand_boxes[0]`` reaches below the TCP) are no higher
    than ``tip_height_fraction`` of its height or ``tip_engagement_m`` below its top,
    whichever is higher: a 20 cm box is pushed at 8 cm, a 10 cm can at 5 cm, a 5.7 cm cube at
    4.8 cm (its tips 2 cm below the top), a 3.5 cm banana at 2.9 cm (its tips at 1.75 cm).
    The planner raises a push whose hand would come closer to the table than the workspace
    allows.
    """
    cfg = config or PushConfig()
    h = max(float(object_height_m), 0.0)
    z = float(np.clip(cfg.push_height_fraction * h, cfg.min_push_height_m, cfg.max_push_height_m))
    if cfg.tip_height_fraction is None:
        return z
    tip_below_tcp = max(float(cfg.hand_boxes[0][2]), 0.0)
    tip = max(cfg.tip_height_fraction * h, h - cfg.tip_engagement_m)
    return min(z, tip + tip_below_tcp)


def plan_push(
    target: PushTarget,
    arms: Sequence[ArmModel],
    workspace: Workspace,
    camera: CameraModel | None,
    config: PushConfig | None = None,
    obstacles: ObstacleMap | None = None,
) -> PushPlan:
    """Plan a guarded push of ``target`` with the best-placed of ``arms``.

    With an obstacle map, the directions are ranked by what they would run into: first
    those where the hand is lowered onto free table, then those whose push sweeps the hand
    past the other objects, then those that push the object into free space; within each,
    the preferred tilt and the smallest turn from the central point come first. The approach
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
    c = target.centre_world
    if np.any(c[:2] < workspace.min_world[:2]) or np.any(c[:2] > workspace.max_world[:2]):
        raise PushRefusedError(
            f"target centre ({c[0]:.3f}, {c[1]:.3f}) is not on the table workspace",
        )
    height = max(float(target.max_world[2]) - workspace.table_z_m, 0.0)
    push_z = workspace.table_z_m + push_height_m(height, cfg)
    push_z = max(push_z, workspace.table_z_m + workspace.min_clearance_m)
    safe_z = float(target.max_world[2]) + cfg.approach_clearance_m
    if safe_z > workspace.max_world[2]:
        raise PushRefusedError(
            f"the approach height {safe_z:.3f} m (object top + clearance) is above the "
            f"workspace top {workspace.max_world[2]:.3f} m"
        )
    if obstacles is not None and raise_approach:
        # Above the other objects around the target too, as far as the workspace allows.
        around = cfg.push_distance_m + cfg.approach_margin_m
        near_top = obstacles.highest_within(
            target.min_world[:2] - around, target.max_world[:2] + around
        )
        safe_z = max(safe_z, min(near_top + cfg.approach_clearance_m, workspace.max_world[2]))
    central = (
        workspace.centre_world
        if cfg.central_point_world is None
        else np.asarray(cfg.central_point_world, dtype=np.float64)
    )
    preferred = _unit_xy(central - c)
    if preferred is None:
        # Already at the central point: push away from the nearest arm, it stays in front.
        nearest = min(arms, key=lambda a: float(np.linalg.norm(a.base_world[:2] - c[:2])))
        preferred = _unit_xy(c - nearest.base_world)
        if preferred is None:
            preferred = np.array([1.0, 0.0, 0.0])
    reasons: list[str] = []
    geometries: list[_Geometry] = []
    tall = float(target.max_world[2]) - push_z > cfg.tilt_above_m
    tilts = (cfg.tilt_rad, 0.0) if tall and cfg.tilt_rad > 0 else (0.0,)
    heights = [push_z]
    distances = [cfg.push_distance_m]
    if obstacles is not None:
        # Higher pushes let the hand body pass over low neighbours; the finger tips still
        # meet the object well below its top and below its middle.
        cap = min(
            workspace.table_z_m + cfg.max_push_height_fraction * height,
            workspace.table_z_m + cfg.max_push_height_m,
            float(target.max_world[2]) - cfg.min_engagement_m + cfg.hand_boxes[0][2],
        )
        heights += [push_z + dz for dz in cfg.raised_push_heights_m if push_z + dz <= cap]
        if cfg.keep_pushable and cfg.short_push_m < cfg.push_distance_m:
            distances.append(cfg.short_push_m)

    # the obstacle map grown by the hand's and the object's clearances, once for both hands
    near = None if obstacles is None else obstacles.dilated(cfg.obstacle_clearance_m)
    touching = None if obstacles is None else obstacles.dilated(cfg.path_clearance_m)

    def candidates(hand_tilts: Sequence[float], turned: bool) -> list[_Geometry]:
        """Every push direction, height, tilt and distance that keeps the object on the table
        and in view, checked against the obstacles when there are any."""
        hand_cfg = _turned(cfg) if turned else cfg
        out: list[_Geometry] = []
        for level, z in enumerate(heights):
            for direction, deviation in _directions(preferred, cfg):
                for tilt, dist in itertools.product(hand_tilts, distances):
                    geo, why = _geometry(
                        target,
                        direction,
                        deviation,
                        workspace,
                        camera,
                        hand_cfg,
                        safe_z,
                        z,
                        tilt,
                        dist,
                    )
                    if geo is None:
                        if level == 0 and dist == distances[0] and not turned:
                            angle = np.degrees(np.arctan2(direction[1], direction[0]))
                            reasons.append(
                                f"direction {angle:.0f}°, tilt {np.degrees(tilt):.0f}°: {why}"
                            )
                    else:
                        out.append(dataclasses.replace(geo, level=level, turned=turned))
        if near is None or touching is None:
            return out
        samples = {t: _hand_samples(hand_cfg, t) for t in hand_tilts}
        return [
            dataclasses.replace(
                g,
                clearance=dataclasses.replace(
                    _clearance(g, target, samples[g.tilt_rad], near, touching, cfg),
                    hidden=hidden(g),
                ),
            )
            for g in out
        ]

    sight: dict[tuple[float, float, float], bool] = {}

    def hidden(g: _Geometry) -> bool:
        """Whether the object would end out of the camera's sight (by direction and
        distance; the same for every height and tilt)."""
        if camera is None or obstacles is None or cfg.max_hidden_share >= 1.0:
            return False
        key = (round(float(g.direction[0]), 6), round(float(g.direction[1]), 6), g.distance_m)
        if key not in sight:
            shift = g.direction * g.distance_m  # (= object_end_world - the target's centre)
            sight[key] = hidden_share(target, shift, obstacles, camera) > cfg.max_hidden_share
        return sight[key]

    geometries = candidates(tilts, False)
    if not geometries:
        shown = reasons[:4] + ([f"… {len(reasons) - 4} more"] if len(reasons) > 4 else [])
        raise PushRefusedError("no push direction keeps the object on the table and in view", shown)
    if (
        obstacles is not None
        and cfg.turn_when_boxed_in
        and all(g.clearance.lowering for g in geometries)
    ):
        geometries += candidates((0.0,), True)

    # A tall object is better pushed tilted in another direction than upright in the preferred
    # one (upright, the hand body or the wrist would hit it high and topple it).
    # With obstacles: free lowering first, then a free path for the object, then a free sweep
    # of the hand; the lowest push height last.
    reach_probe = float(np.max(target.half_extent_m[:2])) + cfg.pushable_margin_m

    def out_of_reach(g: _Geometry) -> int:
        """How far out of every arm's reach the object's far side (from the arm) is after this
        push, in ``pushable_step_m`` steps (0: it can be pushed again)."""
        end = np.array([g.object_end_world[0], g.object_end_world[1], g.start_world[2]])
        excess = np.inf
        for arm in arms:
            away = _unit_xy(end - arm.base_world)
            probe = end if away is None else end + away * reach_probe
            excess = min(excess, arm.reach_excess_m(probe))
        if excess <= 0.0:
            return 0
        return 1 + int(excess // max(cfg.pushable_step_m, 1e-6))

    avoid = [
        u
        for u in (_unit_xy(np.array([x, y, 0.0])) for x, y in cfg.avoid_directions_world)
        if u is not None
    ]

    def avoided(g: _Geometry) -> bool:
        return any(float(g.direction @ u) > np.cos(cfg.avoid_within_rad) for u in avoid)

    def rank(
        g: _Geometry,
    ) -> tuple[bool, bool, int, int, bool, int, bool, bool, bool, float, int]:
        k = g.clearance
        tilt_rank = 0 if g.tilt_rad == tilts[0] else 1
        return (
            avoided(g),
            # an object pushed out of sight is lost to the analysis of the push: worse than
            # one left less pushable, or a hand lowered onto a neighbour (which stops at the
            # contact, and the push is planned again)
            k.hidden,
            out_of_reach(g) if cfg.keep_pushable else 0,
            # when every way down is taken: the shallowest (e.g. the target's own unseen part
            # rather than a tall neighbour), in 2 cm steps
            int(np.ceil(k.lowering_depth_m / 0.02)),
            g.turned,
            # a tall object pushed upright topples: the tilt before a free path or sweep
            tilt_rank,
            k.path,
            k.sweep,
            g.distance_m < cfg.push_distance_m,
            round(g.deviation_rad, 6),
            g.level,
        )

    geometries.sort(key=rank)
    if geometries[0].clearance.lowering:
        logger.info("every push direction lowers the hand onto another object; trying anyway")
    elif geometries[0].turned:
        logger.info("every upright push lowers the hand onto another object; turning the hand")
    arm_reasons: list[str] = []
    for geo in geometries:
        n = cfg.straight_line_checks
        line = [
            geo.start_world + (geo.end_world - geo.start_world) * (i + 1) / (n + 1)
            for i in range(n)
        ]
        lifted = np.array([geo.end_world[0], geo.end_world[1], safe_z])
        passing: list[tuple[float, int, ArmModel, np.ndarray]] = []
        for index, arm in enumerate(arms):
            for flip in _flips(geo.direction, arm, geo.turned):
                R = push_rotation(geo.direction, geo.tilt_rad, flip, geo.turned)
                ok, margin, why = _ik_chain(
                    arm, [geo.pre_world, geo.start_world, *line, geo.end_world, lifted], R
                )
                if ok:
                    passing.append((margin, index, arm, R))
                else:
                    arm_reasons.append(f"{arm.arm_id}: {why}")
        # The best-placed arm first: the largest joint-limit margin.
        for margin, _, arm, R in sorted(passing, key=lambda t: (-t[0], t[1])):
            for neutral in (True, False):
                plan = _assemble(arm, geo, R, margin, workspace, camera, cfg, safe_z, neutral)
                problem = _verify_path(arm, plan)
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
    shown = arm_reasons[:3] + ([f"… {len(arm_reasons) - 3} more"] if len(arm_reasons) > 3 else [])
    beyond = bool(arm_reasons) and all(r.endswith(BEYOND_REACH) for r in arm_reasons)
    raise PushRefusedError("the target is not reachable by any arm", shown, beyond)


def _assemble(
    arm: ArmModel,
    geo: _Geometry,
    R_push: np.ndarray,
    margin: float,
    workspace: Workspace,
    camera: CameraModel | None,
    cfg: PushConfig,
    safe_z: float,
    neutral_travel: bool,
) -> PushPlan:
    """The stages of a push whose waypoints passed the IK chain."""
    lifted = np.array([geo.end_world[0], geo.end_world[1], safe_z])
    retreat = _retreat_point(arm, workspace, camera, lifted, R_push)
    quat = quat_xyzw_from_matrix(R_push)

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
    moves = (
        stage(
            Stage.APPROACH,
            approach,
            cfg.approach_speed_mps,
            cfg.approach_force_limit_N,
            orientations,
        ),
        stage(Stage.LOWER, geo.start_world, cfg.guarded_speed_mps, cfg.lower_force_limit_N),
        stage(Stage.PUSH, geo.end_world, cfg.guarded_speed_mps, cfg.push_force_limit_N),
        stage(Stage.LIFT, lifted, cfg.guarded_speed_mps, cfg.push_force_limit_N),
        stage(Stage.RETREAT, retreat, cfg.approach_speed_mps, cfg.push_force_limit_N),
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


def matrix_from_quat_xyzw(q: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a quaternion (4,) x, y, z, w (normalised here)."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _rotation_between(R0: np.ndarray, R1: np.ndarray) -> tuple[np.ndarray, float]:
    """Axis (3,) in R0's frame and angle of R0ᵀ·R1."""
    M = R0.T @ R1
    angle = float(np.arccos(np.clip(0.5 * (np.trace(M) - 1.0), -1.0, 1.0)))
    axis = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    n = float(np.linalg.norm(axis))
    if n < 1e-9:
        if angle < 1e-6:
            return np.array([0.0, 0.0, 1.0]), 0.0
        # a half turn: the axis is the eigenvector of M with eigenvalue 1
        w, v = np.linalg.eigh(0.5 * (M + M.T))
        return np.asarray(v[:, int(np.argmax(w))]), angle
    return axis / n, angle


def _rotate(R0: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.asarray(R0 @ (np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K))


def _verify_path(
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
            axis, angle = _rotation_between(R_prev, R)
            dist = float(np.linalg.norm(p - p_prev))
            n = max(1, int(np.ceil(max(dist / step_m, angle / step_rad))))
            for i in range(1, n + 1):
                u = i / n
                res = arm.ik_world(
                    p_prev + u * (p - p_prev),
                    q_seed=q,
                    R_world=_rotate(R_prev, axis, u * angle),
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
