"""Which points moved with a pushed object: its last accepted rigid motion against the scene
before it.

A part of a segment that a verified object left over (:func:`perception.segment.impose_known`)
belongs to the object when it moved rigidly with it, whatever its colour: moved back by the
object's motion it lands on matching points (position and colour) of the frame before that
motion, where it did not stand still (at its own place the frame before showed something
else). A part that stayed matches at its own place instead. Small motions, or a part that both
explains, tell nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["Comoving", "MotionEvidence", "chromaticity", "comoving", "moved_shares"]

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


def moved_shares(
    points_world: np.ndarray, chroma: np.ndarray, ev: MotionEvidence
) -> tuple[float, float]:
    """The shares of ``points_world`` (N, 3) with colours ``chroma`` (N, 3), seen after the
    motion, that the frame before explains by the object's motion (moved back, they match
    there) and by standing still (they match at their own place); (0, 0) for no points."""
    if not len(points_world) or not len(ev.before_points_world):
        return 0.0, 0.0
    scale = ev.colour_weight_m / _MAX_CHROMA
    tree = cKDTree(np.hstack([ev.before_points_world, scale * ev.before_chroma]))
    T = np.asarray(ev.T_motion, np.float64)
    R, t = T[:3, :3], T[:3, 3]
    back = (np.asarray(points_world, np.float64) - t) @ R  # R^T (p − t), row-wise
    col = scale * np.asarray(chroma, np.float64)
    d_moved, _ = tree.query(np.hstack([back, col]), distance_upper_bound=ev.distance_m)
    d_stay, _ = tree.query(np.hstack([points_world, col]), distance_upper_bound=ev.distance_m)
    return float(np.isfinite(d_moved).mean()), float(np.isfinite(d_stay).mean())


class Comoving(Enum):
    """What the motion evidence says of a part."""

    MOVED = "moved with the object"
    STAYED = "stayed where it was"
    UNKNOWN = "cannot tell"


def comoving(
    points_world: np.ndarray,
    chroma: np.ndarray,
    ev: MotionEvidence | None,
    min_share: float = 0.5,
    margin: float = 0.3,
) -> Comoving:
    """Whether the points (N, 3) with colours (N, 3) moved rigidly with the object of ``ev``.

    Args:
        points_world: the part's points after the motion, metres, world frame.
        chroma: their normalised-RGB colours.
        ev: the object's motion evidence (None: unknown).
        min_share: the explanation that wins must hold at least this share of the points …
        margin: … and this much more than the other (both explaining alike tells nothing).

    Returns:
        MOVED, STAYED, or UNKNOWN (no evidence, a motion under twice the match distance, or
        no clear winner).
    """
    if ev is None or ev.motion_m < 2.0 * ev.distance_m:
        return Comoving.UNKNOWN
    moved, stayed = moved_shares(points_world, chroma, ev)
    if moved >= min_share and moved >= stayed + margin:
        return Comoving.MOVED
    if stayed >= min_share and stayed >= moved + margin:
        return Comoving.STAYED
    return Comoving.UNKNOWN
