"""The push planner's types: what to push, where the hand may go, the camera, the settings
and the checked plan (:mod:`manipulation.planner` plans with them).

Pure: numpy in, :class:`bus.messages.CartesianMove` out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from bus.errors import InputError, IntersegError
from bus.messages import CartesianMove

BEYOND_REACH = "beyond the arm's reach"


class PushRefusedError(IntersegError):
    """No arm can push the target safely; ``reasons`` says why, per arm and direction, and
    ``beyond_reach`` whether every way to push it failed only because the hand would have to
    go beyond the arms' reach (the object is out of reach, not in the way of anything): to a
    point farther than an arm reaches, or to one that no joint configuration reaches with
    the hand turned as the push needs (an object near the far edge of the table, whose
    pushes would all start beyond the arm)."""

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
    """Settings of the push planner. Lengths in metres, angles in radians, forces in newtons,
    speeds in metres per second; the planner checks the ranges marked (checked).

    Attributes:
        push_distance_m: how far the object is pushed, 0.10–0.20 (checked): the paper's
            10–20 cm; 0.15 is the middle of that range.
        central_point_world: (3,) where pushes head (only x, y count); ``None`` = the centre
            of the table workspace, which keeps the object on the table and in view.
        approach_clearance_m: the hand passes this far above the object's top (and, with an
            obstacle map, above its neighbours' tops), >= 0.
        standoff_m: gap between the fingers and the object when lowered beside it, >= 0.
        push_overshoot_m: the hand travels this much beyond the nominal contact, >= 0, for
            the slack of the contact (the hand's true outline is slimmer than its boxes).
        hand_boxes: the pushing hand as boxes ``(half depth, z_min, z_max)`` in the tool
            frame: half depth along the push (the hand's long axis lies across it), z along
            the tool axis from the TCP, positive towards the finger tips — the closed
            fingers, the hand body and the wrist of a Panda with ``panda_grasptarget`` as TCP.
            The parts below the object's top set how far behind it the hand is lowered.
        tilt_rad: an object that reaches up to the hand body is pushed with the tool tilted
            this much forward, 0–π/2, so the finger tips lead and touch it low (pushed by the
            upright hand body or wrist, a tall object topples) …
        tilt_above_m: … when its top is more than this above the TCP.
        push_height_fraction: the TCP pushes at this fraction of the object's height, 0–1 …
        min_push_height_m: … but at least this far above the table …
        max_push_height_m: … and at most this far (pushed higher, the hand body and wrist of
            an upright push meet tall objects high and topple them) …
        tip_height_fraction: … while the finger tips stay no higher than this fraction of
            the object's height, 0–1, so a low object (a banana, a tuna can) is met about
            its middle rather than passed over …
        tip_engagement_m: … or, when that is higher, this far below its top (an object of
            middle height is not pushed lower than it needs: lowered deeper, the hand meets
            its neighbours more often); never lower than the workspace's clearance
            (``tip_height_fraction=None``: the TCP at 5–8 cm whatever the object's height).
        approach_force_limit_N: contact limit of the approach well above the objects, > 0
            (checked); higher than the lowering's, as the arm's own accelerations show on the
            wrist sensor.
        lower_force_limit_N: contact limit while lowering beside the object, > 0 and below
            the push limit (checked): an unexpected contact stops the hand.
        push_force_limit_N: contact limit while pushing (higher: the push itself is a
            contact).
        approach_speed_mps: speed above the objects.
        guarded_speed_mps: speed of the lowering and the push.
        guarded_zone_m: with an obstacle map, the lowering and the lift run at the guarded
            speed only where some part of the hand is within this height of what lies under
            it (the map's tops, the object's box); above, at the approach speed, still
            guarded (:mod:`manipulation.guarded`); ``None``: all the way between the safe
            height and the push. 0.05: a hand lowered beside the object creeps the last 5 cm
            above whatever it could meet, not the whole way down from over the tallest
            neighbour (evidence: ``docs/tuning.md``).
        table_margin_m: the pushed object must stay this far inside the table edge, >= 0.
        image_margin_px: the pushed object must stay this far inside the image, pixels.
        slide_margin_m: the pushed object may slide or roll this much past the hand's
            overshoot, >= 0; its footprint, this much longer, must stay on the table and in
            view (a push that would not is shortened, down to ``short_push_m``, or another
            direction taken); 0.03 is the standoff's length, an object's slide after the
            hand stops.
        direction_step_rad: alternatives to the preferred direction, in steps of this, > 0 …
        max_deviation_rad: … up to this far from it, 0–π (π: all the way round the object).
        straight_line_checks: intermediate points of the push checked by IK, >= 0.
        hand_half_widths_m: the half widths of ``hand_boxes`` across the push (along the
            hand's long axis), one per box (checked).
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
            in steps of this, > 0 (an object already near the edge of reach is pushed along
            it rather than away from the arm);
        short_push_m: with an obstacle map, pushes this long are tried too, 0.10–0.20
            (checked), for when the full distance would leave the object out of reach.
        raised_push_heights_m: with an obstacle map, each direction is also tried this much
            higher (the hand body then passes over low neighbours) …
        max_push_height_fraction: … but no higher than this fraction of the object's height,
            0–1 (nor than ``max_push_height_m``) …
        min_engagement_m: … and with the finger tips at least this far below its top.
        avoid_directions_world: (x, y) push directions that did not move the object before;
            directions within ``avoid_within_rad`` of one of them come after all others
            (even those that leave the object out of reach).
        avoid_within_rad: see ``avoid_directions_world``, 0–π; π/6 also avoids the
            neighbouring directions of a 22.5° step.
        turn_from_world: (x, y) push directions under which the object moved with another
            segment (a neighbour pushed along, or a piece of it: one direction cannot tell);
            directions within ``turn_from_rad`` of one of them come after the others but the
            directions to avoid and those that hide the object …
        turn_from_rad: … 0–π; π/4, the 45° the perception service needs between two push
            directions to settle such a hypothesis (``JoinRecord``, ``MergeBook``).
        turn_when_boxed_in: with an obstacle map, when the upright hand would be lowered onto
            another object in every direction, the hand turned 90° about the tool axis is
            tried too (untilted): its narrow side (the 7 cm hand body, the 2.8 cm finger
            pads) leads and its 21 cm long axis lies along the push, so it fits a gap behind
            an object boxed in by its neighbours; an upright push comes first where both are
            lowered equally freely. On by default: boxed-in objects are then pushed instead
            of stopping on contacts (evidence: ``docs/tuning.md``).
        tip_friction: the friction between an object and the table the planner assumes, >= 0:
            a push whose TCP height above the object's base times this exceeds the object's
            half depth along the push would tip it rather than slide it, and comes after the
            pushes that would not (:meth:`manipulation.ranking.Ranking.tips`); 0.5, a
            cardboard or plastic object on a wooden table (0.3–0.5), errs towards caution;
            0: off.
        max_hidden_share: with an obstacle map and a camera, directions after which more
            than this share (0–1) of the object would be hidden behind other objects
            (:func:`manipulation.visibility.hidden_share`) come after all others but the
            directions to avoid: after those that leave the object less pushable or lower the
            hand onto another object too (an object out of sight is lost to the analysis; a
            hand lowered onto a neighbour stops at the contact, and the push is planned
            again). 1: off. 0.85 flags the pushes that hide most of the object while sparing
            those whose occluder is pushed along with it (evidence: ``docs/tuning.md``).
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
    guarded_zone_m: float | None = 0.05
    table_margin_m: float = 0.02
    image_margin_px: float = 8.0
    slide_margin_m: float = 0.03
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
    turn_from_world: tuple[tuple[float, float], ...] = ()
    turn_from_rad: float = np.pi / 4
    turn_when_boxed_in: bool = True
    max_hidden_share: float = 0.85
    tip_friction: float = 0.5

    def __post_init__(self) -> None:
        if not 0.10 <= self.push_distance_m <= 0.20:
            raise InputError(
                f"push_distance_m must be within 0.10–0.20, got {self.push_distance_m}"
            )
        if not self.approach_force_limit_N > 0:
            raise InputError(
                f"approach_force_limit_N must be > 0, got {self.approach_force_limit_N}"
            )
        if self.guarded_zone_m is not None and not self.guarded_zone_m >= 0.0:
            raise InputError(f"guarded_zone_m must be >= 0 or None, got {self.guarded_zone_m}")
        if not self.tip_friction >= 0.0:
            raise InputError(f"tip_friction must be >= 0, got {self.tip_friction}")
        if not self.slide_margin_m >= 0.0:
            raise InputError(f"slide_margin_m must be >= 0, got {self.slide_margin_m}")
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
