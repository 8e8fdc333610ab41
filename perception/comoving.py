"""Which points moved with a pushed object: its last accepted rigid motion against the scene
before it.

A part of a segment that a verified object left over (:func:`perception.segment.impose_known`)
belongs to the object when it moved rigidly with it, whatever its colour: moved back by the
object's motion it lands on matching points (position and colour) of the frame before that
motion, where it did not stand still (at its own place the frame before showed something
else). A part that stayed matches at its own place instead. Small motions, or a part that both
explains, tell nothing. Moved back, a part of the object cannot land where the object's own
(known) points were: a neighbour pushed along that lands there is not explained by the motion.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "Comoving",
    "JoinRecord",
    "MotionEvidence",
    "MotionMatch",
    "chromaticity",
    "comoving",
    "join_hypotheses",
    "motion_direction",
    "moved_shares",
]

#: Largest Euclidean distance between two normalised-RGB vectors (r+g+b = 1): sqrt(2).
_MAX_CHROMA = float(np.sqrt(2.0))


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """(N, 3) float64 normalised RGB ``(r, g, b) / (r + g + b)`` of (N, 3) colours (black: ⅓)."""
    c = np.asarray(rgb, np.float64)
    s = c.sum(axis=1, keepdims=True)
    out = np.full_like(c, 1.0 / 3.0)
    np.divide(c, s, out=out, where=s > 1e-9)
    return out


@dataclass(frozen=True)
class MotionEvidence:
    """A verified object's last accepted motion and the scene before it.

    Attributes:
        before_points_world: (M, 3) float64 points above the table in the frame before the
            motion, metres, world frame.
        before_chroma: (M, 3) float64 their normalised-RGB colours.
        T_motion: (4, 4) float64 the object's rigid motion, world frame (before → after).
        distance_m: a point matches when its nearest neighbour in position + colour is
            closer than this, metres (the push tracker's verification distance).
        colour_weight_m: the largest normalised-RGB distance counts as this many metres
            (the tracker's colour ICP weight).
    """

    before_points_world: np.ndarray
    before_chroma: np.ndarray
    T_motion: np.ndarray
    distance_m: float = 0.012
    colour_weight_m: float = 0.10

    def __post_init__(self) -> None:
        p = np.asarray(self.before_points_world)
        if p.ndim != 2 or p.shape[1] != 3 or np.asarray(self.before_chroma).shape != p.shape:
            raise ValueError(
                f"before points {p.shape} and chroma {np.asarray(self.before_chroma).shape} "
                "must both be (M, 3)"
            )
        if np.asarray(self.T_motion).shape != (4, 4):
            raise ValueError(f"T_motion must be (4, 4), got {np.asarray(self.T_motion).shape}")

    @property
    def motion_m(self) -> float:
        """Mean displacement of the before points the motion moves, metres (0: none)."""
        p = self.before_points_world
        if not len(p):
            return 0.0
        T = np.asarray(self.T_motion, np.float64)
        return float(np.linalg.norm(p @ T[:3, :3].T + T[:3, 3] - p, axis=1).mean())


class MotionMatch:
    """The frame before a motion, ready to tell which points moved with the object (the
    trees of :func:`moved_shares`, built once for many parts)."""

    def __init__(self, ev: MotionEvidence, object_after: np.ndarray | None = None) -> None:
        """``object_after`` (K, 3), metres: the object's own known points after the motion.
        Moved back they mark where the object itself was; a before point within half the
        match distance of one (about a point spacing) explains no other point by the motion,
        since two points of one rigid body do not land on one place."""
        self.ev = ev
        self._scale = ev.colour_weight_m / _MAX_CHROMA
        T = np.asarray(ev.T_motion, np.float64)
        self._R, self._t = T[:3, :3], T[:3, 3]
        before = np.asarray(ev.before_points_world, np.float64)
        chroma = self._scale * np.asarray(ev.before_chroma, np.float64)
        self._full = cKDTree(np.hstack([before, chroma])) if len(before) else None
        free = np.ones(len(before), dtype=bool)
        if object_after is not None and len(object_after) and len(before):
            own_back = (np.asarray(object_after, np.float64) - self._t) @ self._R
            d_own, _ = cKDTree(own_back).query(before, distance_upper_bound=0.5 * ev.distance_m)
            free = ~np.isfinite(d_own)
        if free.all():
            self._moved = self._full
        else:
            self._moved = cKDTree(np.hstack([before[free], chroma[free]])) if free.any() else None

    def shares(self, points_world: np.ndarray, chroma: np.ndarray) -> tuple[float, float]:
        """See :func:`moved_shares`."""
        if not len(points_world) or self._full is None:
            return 0.0, 0.0
        pts = np.asarray(points_world, np.float64)
        col = self._scale * np.asarray(chroma, np.float64)
        d = self.ev.distance_m
        moved = 0.0
        if self._moved is not None:
            back = (pts - self._t) @ self._R  # R^T (p − t), row-wise
            d_moved, _ = self._moved.query(np.hstack([back, col]), distance_upper_bound=d)
            moved = float(np.isfinite(d_moved).mean())
        d_stay, _ = self._full.query(np.hstack([pts, col]), distance_upper_bound=d)
        return moved, float(np.isfinite(d_stay).mean())


def moved_shares(
    points_world: np.ndarray,
    chroma: np.ndarray,
    ev: MotionEvidence,
    object_after: np.ndarray | None = None,
) -> tuple[float, float]:
    """The shares of ``points_world`` (N, 3) with colours ``chroma`` (N, 3), seen after the
    motion, that the frame before explains by the object's motion (moved back, they match
    there, away from where the object's own points ``object_after`` were: see
    :class:`MotionMatch`) and by standing still (they match at their own place); (0, 0) for
    no points."""
    return MotionMatch(ev, object_after).shares(points_world, chroma)


class Comoving(Enum):
    """What the motion evidence says of a part."""

    MOVED = "moved with the object"
    STAYED = "stayed where it was"
    UNKNOWN = "cannot tell"


def comoving(
    points_world: np.ndarray,
    chroma: np.ndarray,
    ev: MotionEvidence | MotionMatch | None,
    min_share: float = 0.5,
    margin: float = 0.3,
    object_after: np.ndarray | None = None,
) -> Comoving:
    """Whether the points (N, 3) with colours (N, 3) moved rigidly with the object of ``ev``.

    Args:
        points_world: the part's points after the motion, metres, world frame.
        chroma: their normalised-RGB colours.
        ev: the object's motion evidence, or a :class:`MotionMatch` of it (None: unknown).
        min_share: the explanation that wins must hold at least this share of the points …
        margin: … and this much more than the other (both explaining alike tells nothing).
        object_after: the object's own known points after the motion (see
            :class:`MotionMatch`; None: unknown; ignored when ``ev`` is a match).

    Returns:
        MOVED, STAYED, or UNKNOWN (no evidence, a motion under twice the match distance, or
        no clear winner).
    """
    if ev is None:
        return Comoving.UNKNOWN
    evidence = ev.ev if isinstance(ev, MotionMatch) else ev
    if evidence.motion_m < 2.0 * evidence.distance_m:
        return Comoving.UNKNOWN
    match = ev if isinstance(ev, MotionMatch) else MotionMatch(ev, object_after)
    moved, stayed = match.shares(points_world, chroma)
    if moved >= min_share and moved >= stayed + margin:
        return Comoving.MOVED
    if stayed >= min_share and stayed >= moved + margin:
        return Comoving.STAYED
    return Comoving.UNKNOWN


def motion_direction(ev: MotionEvidence, object_after: np.ndarray) -> np.ndarray | None:
    """(2,) unit horizontal (world x–y) direction of the mean displacement of the object's
    points ``object_after`` (K, 3, after the motion) under ``ev``'s motion; None when they
    moved less than a millimetre across the table or there are none."""
    if not len(object_after):
        return None
    T = np.asarray(ev.T_motion, np.float64)
    after = np.asarray(object_after, np.float64)
    back = (after - T[:3, 3]) @ T[:3, :3]
    d = (after - back).mean(axis=0)[:2]
    n = float(np.linalg.norm(d))
    return None if n < 1e-3 else d / n


@dataclass
class JoinRecord:
    """One tracked object's joins by motion (:func:`perception.segment.join_moved`) over its
    pushes: a join under one push direction is a hypothesis (a neighbour pushed along moves
    with the object too); one that held under two pushes at least ``other_direction_deg``
    apart is confirmed. A push whose motion took no segment ends the hypothesis.

    Attributes:
        other_direction_deg: two push directions this far apart, degrees, are two different
            pushes of the question (two steps of the planner's 22.5° directions).
    """

    other_direction_deg: float = 45.0
    directions: list[np.ndarray] = field(default_factory=list)
    seen: MotionEvidence | None = None

    def update(self, ev: MotionEvidence, joined: bool, direction: np.ndarray | None) -> bool:
        """Note a segmentation that used ``ev`` (the object's last motion; ``joined``: it took
        a segment; ``direction``: :func:`motion_direction`). Returns whether the object's
        join is a hypothesis still (joined, not confirmed)."""
        new = ev is not self.seen
        self.seen = ev
        if not joined:
            if new:
                self.directions.clear()
            return False
        if direction is not None and (new or not self.directions):
            self.directions.append(np.asarray(direction, np.float64))
        return not self.confirmed

    def may_join(self, ev: MotionEvidence) -> bool:
        """Whether a segment may join the object by ``ev``: the motion is new (the push that
        made it was just analysed), or a join by it already stands. An old motion whose
        segmentation took nothing says nothing of a segment that a later push moved."""
        return ev is not self.seen or bool(self.directions)

    @property
    def confirmed(self) -> bool:
        """Two joins under push directions at least ``other_direction_deg`` apart."""
        cos = float(np.cos(np.radians(self.other_direction_deg)))
        d = self.directions
        return any(float(a @ b) <= cos for i, a in enumerate(d) for b in d[i + 1 :])


def join_hypotheses(
    records: Sequence[JoinRecord | None],
    motions: Sequence[MotionEvidence | None],
    object_points: Sequence[np.ndarray],
    took: Sequence[int],
) -> list[int]:
    """Of the known objects of one segmentation (per object: its :class:`JoinRecord`, its
    last motion, its points (K, 3) in the frame, metres), those that took a segment by their
    motion (``took``, :func:`perception.segment.join_moved`) under one push direction only;
    every record with a motion notes the segmentation."""
    out: list[int] = []
    for k, (rec, ev, pts) in enumerate(zip(records, motions, object_points, strict=False)):
        if (
            rec is not None
            and ev is not None
            and rec.update(ev, k in took, motion_direction(ev, pts))
        ):
            out.append(k)
    return out
