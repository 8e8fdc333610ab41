"""Which object hypothesis to push (paper §III-B).

Choose the hypothesis nearest a good location in front of the robot that has a minimal size,
is higher than its surroundings and is reachable. Everything here is pure: hypotheses are
point sets in the world frame (z up, metres), reachability is a callable the caller supplies
(normally :func:`manipulation.planner.reachability_check` built from the arm models).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from bus.errors import InputError

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Hypothesis:
    """An object hypothesis: a set of coloured points.

    Attributes:
        points_world: (N, 3) float64 positions, metres, world frame (z up).
        colors: optional (N, 3) uint8 RGB of the points.
        relative_height: the relative local height score of its region (higher than the
            surroundings > 0); ``None`` = compute it from the scene in :func:`choose_push`.
        hypothesis_id: the caller's name for it.
    """

    points_world: np.ndarray
    colors: np.ndarray | None = None
    relative_height: float | None = None
    hypothesis_id: int = 0

    def __post_init__(self) -> None:
        pts = np.asarray(self.points_world, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(
                f"hypothesis {self.hypothesis_id}: points_world must be (N, 3), got {pts.shape}"
            )
        if self.colors is not None and np.asarray(self.colors).shape != pts.shape:
            raise InputError(
                f"hypothesis {self.hypothesis_id}: colors must be {pts.shape}, "
                f"got {np.asarray(self.colors).shape}"
            )
        object.__setattr__(self, "points_world", pts)


@dataclass(frozen=True)
class ChoiceConfig:
    """Criteria of the push choice.

    Attributes:
        good_location_world: (3,) the preferred place in front of the robot, world frame
            (only x, y count).
        table_z_m: height of the table surface, metres.
        min_points: fewer points is not a usable hypothesis.
        min_extent_m: the largest horizontal side of the hypothesis must reach this.
        max_extent_m: larger than this is not one pushable object (a table edge, a wall).
        min_height_m: its top must be at least this far above the table.
        min_relative_height_m: its mean height minus that of its surroundings must exceed this.
        surround_ring_m: width of the ring around the hypothesis that counts as surroundings.
        table_min_xy: optional (2,) lower x, y corner of the table; a centroid outside the
            table is rejected.
        table_max_xy: optional (2,) upper corner.
    """

    good_location_world: np.ndarray = field(default_factory=lambda: np.array([0.5, 0.0, 0.0]))
    table_z_m: float = 0.0
    min_points: int = 30
    min_extent_m: float = 0.03
    max_extent_m: float = 0.5
    min_height_m: float = 0.015
    min_relative_height_m: float = 0.005
    surround_ring_m: float = 0.05
    table_min_xy: np.ndarray | None = None
    table_max_xy: np.ndarray | None = None


@dataclass(frozen=True)
class Candidate:
    """A hypothesis judged for pushing.

    Attributes:
        hypothesis_id: which hypothesis.
        index: its position in the input list.
        accepted: whether it passed every criterion.
        reasons: why it was rejected (empty when accepted).
        distance_m: horizontal distance of its centroid to the good location.
        centroid_world: (3,) float64 centroid.
        extent_m: (3,) float64 axis-aligned size (x, y, z).
        relative_height: the relative height score used.
    """

    hypothesis_id: int
    index: int
    accepted: bool
    reasons: tuple[str, ...]
    distance_m: float
    centroid_world: np.ndarray
    extent_m: np.ndarray
    relative_height: float


def relative_height(
    points_world: np.ndarray, scene_world: np.ndarray, ring_m: float, table_z_m: float
) -> float:
    """Mean height of a hypothesis minus the mean height of its surroundings.

    The surroundings are the scene points within ``ring_m`` (horizontally) of the hypothesis's
    footprint box but outside it; an empty ring counts as the table (``table_z_m``).

    Args:
        points_world: (N, 3) hypothesis points, world frame.
        scene_world: (M, 3) scene points (may include the hypothesis), world frame.
        ring_m: width of the surrounding ring, metres.
        table_z_m: table height, metres.
    """
    pts = np.asarray(points_world, dtype=np.float64)
    scene = np.asarray(scene_world, dtype=np.float64).reshape(-1, 3)
    lo, hi = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
    xy = scene[:, :2]
    inside = np.all((xy >= lo) & (xy <= hi), axis=1)
    near = np.all((xy >= lo - ring_m) & (xy <= hi + ring_m), axis=1)
    ring = scene[near & ~inside, 2]
    around = float(ring.mean()) if len(ring) else table_z_m
    return float(pts[:, 2].mean()) - around


def choose_push(
    hypotheses: Sequence[Hypothesis],
    config: ChoiceConfig,
    reachable: Callable[[np.ndarray], bool],
    scene_world: np.ndarray | None = None,
) -> list[Candidate]:
    """Rank hypotheses for pushing.

    Args:
        hypotheses: the object hypotheses.
        config: the criteria.
        reachable: ``reachable(centroid_world (3,)) -> bool``, the IK check.
        scene_world: (M, 3) scene points for hypotheses without a ``relative_height``; when
            ``None`` the other hypotheses' points are the surroundings.

    Returns:
        Every hypothesis as a :class:`Candidate`: the accepted ones first, nearest the good
        location first; then the rejected ones (same order) with their reasons. The best is
        ``result[0]`` if ``result[0].accepted``.
    """
    good_xy = np.asarray(config.good_location_world, dtype=np.float64)[:2]
    if scene_world is None and hypotheses:
        scene_world = np.vstack([h.points_world for h in hypotheses])
    surroundings = np.zeros((0, 3)) if scene_world is None else scene_world
    out = [
        _judge(hyp, index, config, reachable, surroundings, good_xy)
        for index, hyp in enumerate(hypotheses)
    ]
    out.sort(key=lambda c: (not c.accepted, c.distance_m, c.index))
    for cand in out:
        logger.debug(
            "hypothesis %d: %s", cand.hypothesis_id, "ok" if cand.accepted else cand.reasons
        )
    return out


def _judge(
    hyp: Hypothesis,
    index: int,
    config: ChoiceConfig,
    reachable: Callable[[np.ndarray], bool],
    scene_world: np.ndarray,
    good_xy: np.ndarray,
) -> Candidate:
    """One hypothesis as a :class:`Candidate`: accepted, or rejected with its reasons."""
    pts = hyp.points_world
    finite = pts[np.all(np.isfinite(pts), axis=1)]
    reasons: list[str] = []
    if len(finite) < max(config.min_points, 1):
        reasons.append(f"too few points ({len(finite)} < {config.min_points})")
    if len(finite) == 0:
        nan = float("nan")
        return Candidate(
            hyp.hypothesis_id, index, False, tuple(reasons), float("inf"),
            np.full(3, np.nan), np.zeros(3), nan,
        )  # fmt: skip
    centroid = finite.mean(axis=0)
    extent = finite.max(axis=0) - finite.min(axis=0)
    reasons += _shape_reasons(finite, extent, config)
    if hyp.relative_height is not None:
        rel = float(hyp.relative_height)
    else:
        rel = relative_height(finite, scene_world, config.surround_ring_m, config.table_z_m)
    if not rel > config.min_relative_height_m:
        reasons.append(f"not higher than its surroundings (relative height {rel:.3f})")
    off_table = (
        config.table_min_xy is not None and np.any(centroid[:2] < config.table_min_xy)
    ) or (config.table_max_xy is not None and np.any(centroid[:2] > config.table_max_xy))
    if off_table:
        reasons.append("not on the table")
    elif not reachable(centroid):
        reasons.append("unreachable")
    distance = float(np.linalg.norm(centroid[:2] - good_xy))
    return Candidate(
        hyp.hypothesis_id, index, not reasons, tuple(reasons), distance, centroid, extent, rel
    )


def _shape_reasons(finite: np.ndarray, extent: np.ndarray, config: ChoiceConfig) -> list[str]:
    """Why the hypothesis' size or height rules it out (none: ``[]``)."""
    reasons: list[str] = []
    size = float(np.max(extent[:2]))
    if size < config.min_extent_m:
        reasons.append(f"too small ({size * 100:.1f} cm < {config.min_extent_m * 100:.1f} cm)")
    if size > config.max_extent_m:
        reasons.append(f"too large ({size * 100:.1f} cm > {config.max_extent_m * 100:.1f} cm)")
    top = float(finite[:, 2].max()) - config.table_z_m
    if top < config.min_height_m:
        reasons.append(f"too flat (top {top * 100:.1f} cm above the table)")
    return reasons
