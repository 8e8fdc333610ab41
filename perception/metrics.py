"""Segmentation metrics: the tabletop protocol and the dialog paper's point accuracy.

Both label maps are integer arrays of the same shape (a 2-D label image, or per-point labels
for the overlap metrics), ``0`` = not an object, ``k > 0`` = segment / object ``k``. Only
objects count: background pixels of the ground truth are ignored by every metric.

- **Overlap P/R/F** (Richtsfeld et al. / Xie et al. "UOIS" protocol): segments and objects are
  matched one-to-one with the Hungarian algorithm (``scipy.optimize.linear_sum_assignment``)
  maximising the pairwise F-measure. P = Σ matched |S ∩ G| / Σ |S| over all segments,
  R = Σ matched |S ∩ G| / Σ |G| over all objects, F = 2PR / (P + R).
- **Boundary P/R/F**: the same on the boundary pixels of each mask (2-D only), a boundary
  pixel counting as hit when the other mask's boundary lies within ``tolerance_px``.
- **percent_075**: the share of ground-truth objects whose matched segment has overlap
  F ≥ 0.75 (an unmatched object counts as a miss).
- **point_accuracy** (paper §VI-B): the share of object points whose segment is the one matched
  to their object.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

METRIC_NAMES: tuple[str, ...] = (
    "overlap_p",
    "overlap_r",
    "overlap_f",
    "boundary_p",
    "boundary_r",
    "boundary_f",
    "percent_075",
    "point_accuracy",
)


@dataclass(frozen=True)
class Metrics:
    """Scores of one segmentation against its ground truth (fractions in 0…1)."""

    overlap_p: float
    overlap_r: float
    overlap_f: float
    boundary_p: float
    boundary_r: float
    boundary_f: float
    percent_075: float
    point_accuracy: float

    def as_dict(self) -> dict[str, float]:
        """The metrics keyed by :data:`METRIC_NAMES`."""
        return {k: float(v) for k, v in asdict(self).items()}


def mosd_objects(raw: np.ndarray) -> np.ndarray:
    """Object ids from raw mOSD labels (0 invalid, 1–9 table, 10·k + j part j of object k).

    Returns:
        int32 array of the same shape: ``k - 1`` for objects (k = label // 10 ≥ 2), else 0.
    """
    k = np.asarray(raw).astype(np.int64) // 10
    return np.where(k >= 2, k - 1, 0).astype(np.int32)


def ocid_objects(raw: np.ndarray) -> np.ndarray:
    """Object ids from OCID labels (0 unlabeled, 1 floor, 2 table, ≥ 3 objects).

    Returns:
        int32 array of the same shape: ``label - 2`` for objects, else 0.
    """
    r = np.asarray(raw).astype(np.int64)
    return np.where(r >= 3, r - 2, 0).astype(np.int32)


def _f(p: float, r: float) -> float:
    return 0.0 if p + r <= 0 else 2.0 * p * r / (p + r)


def _tie_break(f: np.ndarray, support: np.ndarray) -> np.ndarray:
    """Matching weights: F, ties broken by the larger shared support (ids never matter)."""
    return np.asarray(f + 1e-6 * support / max(float(support.max(initial=0.0)), 1.0))


def contingency(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Counts of every (object, segment) pair, background included.

    Args:
        pred: integer labels, 0 = not an object.
        gt: integer labels of the same shape, 0 = not an object.

    Returns:
        ``(table, gt_ids, pred_ids)``: ``table[i, j]`` = number of elements with object
        ``gt_ids[i]`` and segment ``pred_ids[j]``; ``gt_ids[0] == pred_ids[0] == 0``.
    """
    p = np.asarray(pred).ravel().astype(np.int64)
    g = np.asarray(gt).ravel().astype(np.int64)
    if p.shape != g.shape:
        raise ValueError(f"pred and gt differ in size: {np.shape(pred)} vs {np.shape(gt)}")
    gt_ids = np.union1d([0], np.unique(g))
    pred_ids = np.union1d([0], np.unique(p))
    gi = np.searchsorted(gt_ids, g)
    pj = np.searchsorted(pred_ids, p)
    table = np.zeros((len(gt_ids), len(pred_ids)), dtype=np.int64)
    np.add.at(table, (gi, pj), 1)
    return table, gt_ids, pred_ids


def confusion_matrix(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, list[int], list[int]]:
    """Row-normalised confusion matrix of objects against segments (paper Fig. 6(b)(c)).

    Returns:
        ``(matrix, gt_ids, pred_ids)``: (G+1, S+1) float64, row ``i`` = where the points of
        object ``gt_ids[i]`` went (``gt_ids[0] = 0`` is the background / not-an-object row,
        ``pred_ids[0] = 0`` the "no segment" column); rows sum to 1 (or 0 when empty).
    """
    table, gt_ids, pred_ids = contingency(pred, gt)
    rows = table.sum(axis=1, keepdims=True).astype(np.float64)
    matrix = np.divide(table, rows, out=np.zeros(table.shape), where=rows > 0)
    return matrix, [int(i) for i in gt_ids], [int(j) for j in pred_ids]


def match(pred: np.ndarray, gt: np.ndarray) -> dict[int, int]:
    """Hungarian one-to-one matching of objects to segments maximising pairwise F.

    Returns:
        ``{object id: segment id}`` for matched pairs that overlap at all.
    """
    table, gt_ids, pred_ids = contingency(pred, gt)
    inter = table[1:, 1:].astype(np.float64)
    if inter.size == 0:
        return {}
    g_size = table[1:, :].sum(axis=1).astype(np.float64)
    p_size = table[:, 1:].sum(axis=0).astype(np.float64)
    f = 2.0 * inter / (g_size[:, None] + p_size[None, :])
    rows, cols = linear_sum_assignment(-_tie_break(f, inter))
    return {
        int(gt_ids[r + 1]): int(pred_ids[c + 1])
        for r, c in zip(rows, cols, strict=True)
        if inter[r, c] > 0
    }


def _overlap_scores(
    pred: np.ndarray, gt: np.ndarray
) -> tuple[float, float, float, float, dict[int, int]]:
    """(P, R, F, share of objects with F ≥ 0.75, matching)."""
    table, gt_ids, pred_ids = contingency(pred, gt)
    n_obj = len(gt_ids) - 1
    inter = table[1:, 1:].astype(np.float64)
    g_size = table[1:, :].sum(axis=1).astype(np.float64)
    p_size = table[:, 1:].sum(axis=0).astype(np.float64)
    n_seg = len(pred_ids) - 1
    if n_obj == 0 or n_seg == 0:
        # Nothing to match: perfect only when both are empty; an empty table with
        # segments has P = 0, objects without any segment have R = 0.
        p = 1.0 if n_seg == 0 else 0.0
        r = 1.0 if n_obj == 0 else 0.0
        f_all = 1.0 if n_obj == 0 and n_seg == 0 else 0.0
        return p, r, f_all, (1.0 if n_obj == 0 else 0.0), {}
    f = 2.0 * inter / (g_size[:, None] + p_size[None, :])
    rows, cols = linear_sum_assignment(-_tie_break(f, inter))
    tp = float(sum(inter[r, c] for r, c in zip(rows, cols, strict=True)))
    p = tp / float(p_size.sum())
    r = tp / float(g_size.sum())
    good = sum(1 for r_, c_ in zip(rows, cols, strict=True) if f[r_, c_] >= 0.75)
    matching = {
        int(gt_ids[r_ + 1]): int(pred_ids[c_ + 1])
        for r_, c_ in zip(rows, cols, strict=True)
        if inter[r_, c_] > 0
    }
    return p, r, _f(p, r), good / n_obj, matching


def boundary_mask(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool: the pixels of a 2-D mask that touch a pixel outside it (8-neighbours)."""
    m = np.asarray(mask, dtype=np.uint8)
    eroded = cv2.erode(m, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return np.asarray((m > 0) & (eroded == 0))


def boundary_scores(
    pred: np.ndarray, gt: np.ndarray, tolerance_px: int = 2
) -> tuple[float, float, float]:
    """Boundary P/R/F of 2-D label images, matched one-to-one by boundary F.

    Args:
        pred: (H, W) integer segment labels, 0 = not an object.
        gt: (H, W) integer object labels, 0 = not an object.
        tolerance_px: a boundary pixel is hit when the other boundary is this close.
    """
    if np.ndim(pred) != 2 or np.shape(pred) != np.shape(gt):
        raise ValueError(
            f"boundary metrics need two equal 2-D images, got {np.shape(pred)} and {np.shape(gt)}"
        )
    pred_ids = [int(i) for i in np.unique(pred) if i > 0]
    gt_ids = [int(i) for i in np.unique(gt) if i > 0]
    if not gt_ids or not pred_ids:
        p = 1.0 if not pred_ids else 0.0
        r = 1.0 if not gt_ids else 0.0
        return p, r, (1.0 if not gt_ids and not pred_ids else _f(p, r))
    k = 2 * tolerance_px + 1
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    pb = [boundary_mask(pred == i) for i in pred_ids]
    gb = [boundary_mask(gt == i) for i in gt_ids]
    pd = [cv2.dilate(b.astype(np.uint8), kernel) > 0 for b in pb]
    gd = [cv2.dilate(b.astype(np.uint8), kernel) > 0 for b in gb]
    hit_p = np.zeros((len(gt_ids), len(pred_ids)))
    hit_g = np.zeros((len(gt_ids), len(pred_ids)))
    for i in range(len(gt_ids)):
        for j in range(len(pred_ids)):
            hit_p[i, j] = np.count_nonzero(pb[j] & gd[i])
            hit_g[i, j] = np.count_nonzero(gb[i] & pd[j])
    n_p = np.array([np.count_nonzero(b) for b in pb], dtype=np.float64)
    n_g = np.array([np.count_nonzero(b) for b in gb], dtype=np.float64)
    prec = hit_p / np.maximum(n_p[None, :], 1.0)
    rec = hit_g / np.maximum(n_g[:, None], 1.0)
    f = np.divide(2 * prec * rec, prec + rec, out=np.zeros_like(prec), where=prec + rec > 0)
    rows, cols = linear_sum_assignment(-_tie_break(f, hit_p + hit_g))
    tp_p = float(sum(hit_p[r, c] for r, c in zip(rows, cols, strict=True)))
    tp_g = float(sum(hit_g[r, c] for r, c in zip(rows, cols, strict=True)))
    p = tp_p / max(float(n_p.sum()), 1.0)
    r = tp_g / max(float(n_g.sum()), 1.0)
    return p, r, _f(p, r)


def point_accuracy(pred: np.ndarray, gt: np.ndarray, objects: list[int] | None = None) -> float:
    """Share of object points labelled with the segment matched to their object.

    Args:
        pred: integer segment labels, 0 = not an object.
        gt: integer object labels of the same shape, 0 = not an object.
        objects: restrict to these object ids (e.g. the objects a person helped with);
            matching is still done over the whole scene.

    Returns:
        The fraction in 0…1 (1.0 when there are no object points to score).
    """
    matching = match(pred, gt)
    g = np.asarray(gt).ravel()
    p = np.asarray(pred).ravel()
    keep = g > 0 if objects is None else np.isin(g, np.asarray(objects, dtype=g.dtype))
    total = int(np.count_nonzero(keep))
    if total == 0:
        return 1.0
    want = np.zeros(int(g.max()) + 1 if g.size else 1, dtype=np.int64) - 1
    for obj, segid in matching.items():
        want[obj] = segid
    correct = np.count_nonzero(p[keep] == want[g[keep]])
    return float(correct) / float(total)


def evaluate(pred: np.ndarray, gt: np.ndarray, tolerance_px: int = 2) -> Metrics:
    """Every metric of a 2-D label image against its ground truth.

    Args:
        pred: (H, W) integer segment labels, 0 = not an object.
        gt: (H, W) integer object labels, 0 = not an object.
        tolerance_px: boundary tolerance in pixels.
    """
    if np.shape(pred) != np.shape(gt):
        raise ValueError(f"pred and gt differ in shape: {np.shape(pred)} vs {np.shape(gt)}")
    op, orr, of, p075, _ = _overlap_scores(pred, gt)
    bp, br, bf = boundary_scores(pred, gt, tolerance_px)
    return Metrics(op, orr, of, bp, br, bf, p075, point_accuracy(pred, gt))


def mean_metrics(items: list[Metrics]) -> Metrics:
    """The mean of each metric over scenes (all zeros when empty)."""
    if not items:
        return Metrics(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    arr = np.array([[getattr(m, k) for k in METRIC_NAMES] for m in items], dtype=np.float64)
    return Metrics(*[float(v) for v in arr.mean(axis=0)])
