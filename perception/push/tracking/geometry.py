"""Small point-set helpers the tracker's stages share: how far two motions move one object
apart, how much of one point set lies near another, a hypothesis restricted to some of its
points, its distinct colours, its width, and dropping contained hypotheses."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from perception.push.cloud import OrganisedCloud
from perception.push.colour_icp import transform
from perception.push.types import Hypothesis


def motion_gap(T_a: np.ndarray, T_b: np.ndarray, points: np.ndarray) -> float:
    """Mean distance between ``points`` (N, 3) moved by ``T_a`` and moved by ``T_b``, metres:
    how differently two motions move one object."""
    return float(np.linalg.norm(transform(T_a, points) - transform(T_b, points), axis=1).mean())


def near_share(tree: cKDTree, points: np.ndarray, distance_m: float) -> float:
    """Share of ``points`` (N, 3) within ``distance_m`` of the points in ``tree``."""
    d, _ = tree.query(points, distance_upper_bound=distance_m)
    return float(np.mean(np.isfinite(d)))


def near_pixels(
    cloud: OrganisedCloud, index: np.ndarray, points: np.ndarray, distance_m: float
) -> np.ndarray:
    """The flat pixels of ``index`` whose points lie within ``distance_m`` of ``points``."""
    if len(points) == 0 or len(index) == 0:
        return np.zeros(0, dtype=np.int64)
    d, _ = cKDTree(points).query(cloud.points_world[index], distance_upper_bound=distance_m)
    return np.asarray(index[np.isfinite(d)], dtype=np.int64)


def subset(hyp: Hypothesis, keep: np.ndarray) -> Hypothesis:
    """The hypothesis restricted to the points where ``keep`` (same id and history)."""
    return Hypothesis(
        id=hyp.id,
        points_world=hyp.points_world[keep],
        rgb=hyp.rgb[keep],
        chroma=hyp.chroma[keep],
        pixel_index=hyp.pixel_index[keep],
        confirmations=hyp.confirmations[keep],
        source=hyp.source,
        pushes_moved=hyp.pushes_moved,
        core=None if hyp.core is None else hyp.core[keep],
        core_chroma=hyp.core_chroma,
    )


def colour_set(chroma: np.ndarray, step: float = 0.01) -> np.ndarray:
    """(K, 3) float32 the distinct colours of (N, 3) normalised RGB, on a ``step`` grid."""
    if len(chroma) == 0:
        return np.zeros((0, 3), dtype=np.float32)
    c = np.asarray(chroma, dtype=np.float64)
    q = np.unique(np.round(c / step).astype(np.int64), axis=0)
    return np.asarray(q * step, dtype=np.float32)


def width_m(points: np.ndarray) -> float:
    """Second principal extent (5–95 % spread) of (N, 3) points, metres: slivers are thin."""
    if len(points) < 5:
        return 0.0
    c = points - points.mean(axis=0)
    _, _, Vt = np.linalg.svd(c[:: max(1, len(c) // 2000)], full_matrices=False)
    proj = c @ Vt[1]
    lo, hi = np.percentile(proj, [5, 95])
    return float(hi - lo)


def dedupe(hyps: list[Hypothesis], max_overlap: float) -> list[Hypothesis]:
    """Drop hypotheses (sorted largest first) mostly contained in an earlier one."""
    kept: list[Hypothesis] = []
    for h in hyps:
        if all(np.isin(h.pixel_index, k.pixel_index).mean() <= max_overlap for k in kept):
            kept.append(h)
    return kept
