"""Candidate pushes: every direction, height, tilt and distance that keeps the object on the
table and in the camera's view, each checked against the obstacle map (:func:`candidates`).

The hand's long axis lies across the push (or, turned, along it, its narrow side leading, when
every upright push would lower it onto a neighbour). The TCP pushes at a height set by the
object's (:func:`push_height_m`); with obstacles each direction is also tried a little higher
(the hand body then passes over low neighbours) and shorter (the object may stay within reach).
Directions are tried all the way round the preferred one (towards the central point) in steps
of ``PushConfig.direction_step_rad``. :mod:`manipulation.ranking` orders what this returns.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from bus.wording import said_once
from manipulation.clearance import ObstacleMap
from manipulation.footprint import fitting_push
from manipulation.hand import hand_outline, hand_samples, push_height_m, turned_hand
from manipulation.kinematics import ArmModel
from manipulation.push_types import (
    CameraModel,
    PushConfig,
    PushRefusedError,
    PushTarget,
    Workspace,
)
from manipulation.rotations import rotate_xy, unit_xy
from manipulation.visibility import hidden_share


@dataclass(frozen=True)
class Clearance:
    """What a push would run into, by the obstacle map (all ``False`` without one).

    Attributes:
        lowering: the hand lowered beside the object would come within the obstacle
            clearances of another object …
        lowering_depth_m: … this far below that object's top (plus the margin).
        touching: … and would land on another object's own points (the obstacle map
            undilated, no margin): such a push is never chosen.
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
    touching: bool = False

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
class Candidate:
    """One way to push: a direction, height, tilt and distance that keeps the object on the
    table and in view, with what it would run into.

    Attributes:
        direction: (3,) unit push direction, world frame (z = 0).
        deviation_rad: angle from the preferred direction (towards the central point).
        pre_world: (3,) above the start, at the safe height.
        start_world: (3,) where the hand is lowered beside the object.
        end_world: (3,) where the push ends.
        object_end_world: (3,) the object's predicted centre after the push.
        tilt_rad: the tool's forward tilt (0 = pointing straight down).
        distance_m: how far the object is pushed.
        clearance: what the push would run into (all clear without an obstacle map).
        level: 0 for the planned push height, k for the k-th raised one.
        turned: the hand's long axis along the push (see :func:`turned_hand`).
    """

    direction: np.ndarray
    deviation_rad: float
    pre_world: np.ndarray
    start_world: np.ndarray
    end_world: np.ndarray
    object_end_world: np.ndarray
    tilt_rad: float
    distance_m: float
    clearance: Clearance = Clearance()
    level: int = 0
    turned: bool = False


def _directions(preferred: np.ndarray, cfg: PushConfig) -> list[tuple[np.ndarray, float]]:
    out = [(preferred, 0.0)]
    k = 1
    while k * cfg.direction_step_rad <= cfg.max_deviation_rad + 1e-9:
        a = k * cfg.direction_step_rad
        out.append((rotate_xy(preferred, a), a))
        if a < np.pi - 1e-9:  # the half turn only once
            out.append((rotate_xy(preferred, -a), a))
        k += 1
    return out


def _clearance(
    geo: Candidate,
    target: PushTarget,
    hand: np.ndarray,
    near: ObstacleMap,
    touching: ObstacleMap,
    cfg: PushConfig,
    raw: ObstacleMap | None = None,
) -> Clearance:
    """Check a push against the obstacle map: ``near`` dilated by the hand's clearance,
    ``touching`` by the object's, ``raw`` (the map itself) for where the hand would land on
    another object's points."""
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
    xy0 = geo.start_world[:2] + hand_xy
    touch = raw is not None and bool(np.any(raw.top_at(xy0) > z))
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
    return Clearance(lowering_depth > 0.0, sweep, path, lowering_depth, touching=touch)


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
) -> tuple[Candidate | None, str]:
    c = target.centre_world
    half = target.half_extent_m
    support = abs(direction[0]) * half[0] + abs(direction[1]) * half[1]
    hand = hand_outline(cfg, tilt_rad)
    # The hand must clear the table with its lowest point …
    push_z = max(push_z, workspace.table_z_m + workspace.min_clearance_m - float(hand[:, 1].min()))
    # … and is lowered behind the object by the reach of its parts below the object's top.
    below_top = hand[:, 1] < float(target.max_world[2]) - push_z + 0.005
    radius = max(float(hand[below_top, 0].max()) if below_top.any() else 0.0, 0.0)
    back = support + cfg.standoff_m + radius
    # The object, as far as it may slide, must stay on the table and in view: the push is
    # shortened until it does (down to the short push), or this direction is not taken.
    floor = min(cfg.short_push_m, distance_m)
    fit, why = fitting_push(target, direction, distance_m, floor, workspace, camera, cfg)
    if fit is None:
        return None, why
    distance_m = fit
    shift = direction * distance_m
    start = np.array([c[0] - direction[0] * back, c[1] - direction[1] * back, push_z])
    travel = distance_m + cfg.standoff_m + cfg.push_overshoot_m
    end = start + direction * travel
    pre = np.array([start[0], start[1], safe_z])
    for p in (pre, start, end):
        bad = workspace.violation(p)
        if bad is not None:
            return None, bad
    return Candidate(direction, deviation, pre, start, end, c + shift, tilt_rad, distance_m), ""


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


@dataclass(frozen=True)
class PushFrame:
    """What one planning of a push fixes before the candidates are generated.

    Attributes:
        preferred: (3,) unit direction towards the central point (z = 0).
        push_z: the planned TCP height of the push, world frame, metres.
        safe_z: the height of the approach, lift and retreat, metres.
        tilts: the tool tilts to try, the preferred first (tilted forward for a tall object).
        heights: the TCP heights to try: the planned one, then the raised ones.
        distances: the push distances to try: the configured one, then the short one.
    """

    preferred: np.ndarray
    push_z: float
    safe_z: float
    tilts: tuple[float, ...]
    heights: tuple[float, ...]
    distances: tuple[float, ...]


def push_frame(
    target: PushTarget,
    arms: Sequence[ArmModel],
    workspace: Workspace,
    cfg: PushConfig,
    obstacles: ObstacleMap | None,
    raise_approach: bool,
) -> PushFrame:
    """The push heights, tilts, distances and the safe height for ``target``;
    ``raise_approach``: the approach passes above the obstacles around it too.

    Raises:
        PushRefusedError: the target is off the table, or its approach above the workspace.
    """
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
    return PushFrame(
        _preferred(target, arms, workspace, cfg),
        push_z,
        safe_z,
        tilts,
        tuple(heights),
        tuple(distances),
    )


def _preferred(
    target: PushTarget, arms: Sequence[ArmModel], workspace: Workspace, cfg: PushConfig
) -> np.ndarray:
    """(3,) unit direction from the target towards the central point; at the central point,
    away from the nearest arm (the object stays in front)."""
    c = target.centre_world
    central = (
        workspace.centre_world
        if cfg.central_point_world is None
        else np.asarray(cfg.central_point_world, dtype=np.float64)
    )
    preferred = unit_xy(central - c)
    if preferred is None:
        nearest = min(arms, key=lambda a: float(np.linalg.norm(a.base_world[:2] - c[:2])))
        preferred = unit_xy(c - nearest.base_world)
        if preferred is None:
            preferred = np.array([1.0, 0.0, 0.0])
    return preferred


@dataclass
class _Search:
    """The candidates of one planning: the obstacle map grown by the hand's and the object's
    clearances (once for both hand turns), the refusals met, the sight predictions made."""

    target: PushTarget
    frame: PushFrame
    workspace: Workspace
    camera: CameraModel | None
    cfg: PushConfig
    obstacles: ObstacleMap | None
    near: ObstacleMap | None = None
    touching: ObstacleMap | None = None
    reasons: list[str] = field(default_factory=list)
    sight: dict[tuple[float, float, float], bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.obstacles is not None:
            self.near = self.obstacles.dilated(self.cfg.obstacle_clearance_m)
            self.touching = self.obstacles.dilated(self.cfg.path_clearance_m)

    def generate(self, hand_tilts: Sequence[float], turned: bool) -> list[Candidate]:
        """Every push direction, height, tilt and distance that keeps the object on the table
        and in view, checked against the obstacles when there are any."""
        cfg, frame = self.cfg, self.frame
        hand_cfg = turned_hand(cfg) if turned else cfg
        out: list[Candidate] = []
        for level, z in enumerate(frame.heights):
            for direction, deviation in _directions(frame.preferred, cfg):
                for tilt, dist in itertools.product(hand_tilts, frame.distances):
                    geo, why = _geometry(
                        self.target,
                        direction,
                        deviation,
                        self.workspace,
                        self.camera,
                        hand_cfg,
                        frame.safe_z,
                        z,
                        tilt,
                        dist,
                    )
                    if geo is None:
                        if level == 0 and dist == frame.distances[0] and not turned:
                            angle = np.degrees(np.arctan2(direction[1], direction[0]))
                            self.reasons.append(
                                f"direction {angle:.0f}°, tilt {np.degrees(tilt):.0f}°: {why}"
                            )
                    else:
                        out.append(dataclasses.replace(geo, level=level, turned=turned))
        if self.near is None or self.touching is None:
            return out
        samples = {t: hand_samples(hand_cfg, t) for t in hand_tilts}
        return [
            dataclasses.replace(
                g,
                clearance=dataclasses.replace(
                    _clearance(
                        g,
                        self.target,
                        samples[g.tilt_rad],
                        self.near,
                        self.touching,
                        cfg,
                        self.obstacles,
                    ),
                    hidden=self.hidden(g),
                ),
            )
            for g in out
        ]

    def hidden(self, g: Candidate) -> bool:
        """Whether the object would end out of the camera's sight (by direction and
        distance; the same for every height and tilt)."""
        cfg = self.cfg
        if self.camera is None or self.obstacles is None or cfg.max_hidden_share >= 1.0:
            return False
        key = (round(float(g.direction[0]), 6), round(float(g.direction[1]), 6), g.distance_m)
        if key not in self.sight:
            shift = g.direction * g.distance_m  # (= object_end_world - the target's centre)
            share = hidden_share(self.target, shift, self.obstacles, self.camera)
            self.sight[key] = share > cfg.max_hidden_share
        return self.sight[key]


def candidates(
    target: PushTarget,
    frame: PushFrame,
    workspace: Workspace,
    camera: CameraModel | None,
    cfg: PushConfig,
    obstacles: ObstacleMap | None,
) -> list[Candidate]:
    """Every candidate push of ``target`` (unordered; :func:`manipulation.ranking.ranked`
    orders them): the upright hand at every tilt of ``frame``, and, with an obstacle map and
    ``PushConfig.turn_when_boxed_in``, the hand turned (untilted) when every upright push
    would lower it onto another object.

    Raises:
        PushRefusedError: no direction keeps the object on the table and in view (the first
            reasons attached).
    """
    search = _Search(target, frame, workspace, camera, cfg, obstacles)
    found = search.generate(frame.tilts, False)
    if not found:
        reasons = search.reasons
        shown = said_once(reasons, 4)
        raise PushRefusedError("no push direction keeps the object on the table and in view", shown)
    if (
        obstacles is not None
        and cfg.turn_when_boxed_in
        and all(g.clearance.lowering for g in found)
    ):
        found += search.generate((0.0,), True)
    return found
