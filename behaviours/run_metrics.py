"""What a run scored against the ground truth: ``metrics.json``'s figures and the Fig. 6
measures of one segmentation.

``metrics.json`` holds at least ``{"objects": n, "segmented": k, "overlap_f": f, "pushes": p,
"pushes_made": h, "push_attempts": a, "questions": q, "seconds": s}`` (``pushes``: pushes that
moved something, their analysis accepted a motion of the pushed object or another;
``pushes_made``: pushes the hand made, also those that moved nothing; ``push_attempts``: pushes
the arm began, the budget's count, which also holds those that met something on the way down
or were stopped): an object counts as segmented when the segment
matched to it (Hungarian matching on overlap F, :mod:`perception.metrics`) has overlap F ≥ 0.75
on the final frame's ground-truth labels.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from perception.metrics import contingency, evaluate, match

__all__ = ["compute_metrics", "fig6_point", "object_scores"]


def object_scores(pred: np.ndarray, gt: np.ndarray, min_pixels: int = 50) -> dict[int, float]:
    """Overlap F of every ground-truth object with its matched segment.

    Args:
        pred: (H, W) integer segments, 0 = none.
        gt: (H, W) integer objects, 0 = none.
        min_pixels: objects with fewer visible pixels are left out (hidden objects).

    Returns:
        ``{object id: F}`` (0 for an object no segment was matched to).
    """
    table, gt_ids, pred_ids = contingency(pred, gt)
    pairs = match(pred, gt)
    g_size = table.sum(axis=1)
    p_size = table.sum(axis=0)
    out: dict[int, float] = {}
    for i, g in enumerate(gt_ids):
        if g == 0 or g_size[i] < min_pixels:
            continue
        s = pairs.get(int(g))
        if s is None:
            out[int(g)] = 0.0
            continue
        j = int(np.searchsorted(pred_ids, s))
        out[int(g)] = float(2.0 * table[i, j] / (g_size[i] + p_size[j]))
    return out


def fig6_point(pred: np.ndarray, gt: np.ndarray, min_pixels: int = 50) -> dict[str, Any]:
    """The paper's Fig. 6 measures of one segmentation against the ground truth, averaged
    over the visible objects: the segmentation ratio (share of an object's pixels in the
    segment matched to it, 0 when none is) and the false-positive rate (share of that
    segment's pixels not on the object; objects without a segment left out).

    Args:
        pred: (H, W) integer segments, 0 = none.
        gt: (H, W) integer objects, 0 = none, same shape.
        min_pixels: objects with fewer visible pixels are left out (hidden objects).

    Returns:
        ``{"segmentation_ratio", "false_positive_rate", "n"}`` (``n``: objects counted;
        the rates are None when it is 0).
    """
    table, gt_ids, pred_ids = contingency(pred, gt)
    pairs = match(pred, gt)
    g_size = table.sum(axis=1)
    p_size = table.sum(axis=0)
    ratios, fps = [], []
    for i, g in enumerate(gt_ids):
        if g == 0 or g_size[i] < min_pixels:
            continue
        s = pairs.get(int(g))
        if s is None:
            ratios.append(0.0)
            continue
        j = int(np.searchsorted(pred_ids, s))
        ratios.append(float(table[i, j] / g_size[i]))
        fps.append(float(1.0 - table[i, j] / p_size[j]))
    return {
        "segmentation_ratio": round(float(np.mean(ratios)), 4) if ratios else None,
        "false_positive_rate": round(float(np.mean(fps)), 4) if fps else None,
        "n": len(ratios),
    }


def compute_metrics(
    labels: np.ndarray | None,
    gt: np.ndarray | None,
    pushes: int,
    questions: int,
    seconds: float,
    n_objects: int | None = None,
    segmented_f: float = 0.75,
    push_attempts: int | None = None,
    pushes_made: int | None = None,
) -> dict[str, Any]:
    """The run's metrics (see the module docstring); ground truth may be missing (real runs).

    Args:
        labels: (H, W) final segmentation.
        gt: (H, W) ground-truth object labels of the same frame (``None``: unknown).
        pushes, questions, seconds: what the run spent (``pushes``: those that moved
            something).
        n_objects: objects in the scene (default: those visible in ``gt``); invisible ones
            count as not segmented.
        segmented_f: the F an object's segment needs.
        push_attempts: pushes the arm began (default: ``pushes_made``).
        pushes_made: pushes the hand made (default: ``pushes``).
    """
    made = int(pushes if pushes_made is None else pushes_made)
    out: dict[str, Any] = {
        "pushes": int(pushes),
        "pushes_made": made,
        "push_attempts": int(made if push_attempts is None else push_attempts),
        "questions": int(questions),
        "seconds": round(float(seconds), 2),
    }
    if labels is None or gt is None or labels.shape != gt.shape:
        out.update(
            {
                "objects": n_objects,
                "segmented": None,
                "overlap_f": None,
                "ground_truth": False,
                "segments": None if labels is None else int(len(np.unique(labels)) - 1),
            }
        )
        return out
    gt = np.asarray(gt).astype(np.int64)
    pred = np.asarray(labels).astype(np.int64)
    scores = object_scores(pred, gt)
    m = evaluate(pred, np.where(np.isin(gt, list(scores)), gt, 0))
    n = len(scores) if n_objects is None else max(int(n_objects), len(scores))
    out.update(
        {
            "objects": n,
            "segmented": int(sum(1 for f in scores.values() if f >= segmented_f)),
            "overlap_f": round(m.overlap_f, 4),
            "overlap_p": round(m.overlap_p, 4),
            "overlap_r": round(m.overlap_r, 4),
            "boundary_f": round(m.boundary_f, 4),
            "point_accuracy": round(m.point_accuracy, 4),
            "per_object_f": {str(k): round(v, 4) for k, v in sorted(scores.items())},
            "segments": len([i for i in np.unique(pred) if i > 0]),
            "ground_truth": True,
        }
    )
    return out
