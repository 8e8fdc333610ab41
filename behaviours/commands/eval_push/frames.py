"""Scoring a frame against the twin's ground truth (:func:`ratio_fp`,
:func:`relocalisation_ok`) and saving frames and overlays to replay or look at offline."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy.spatial import cKDTree

from bus.messages import RgbdFrame
from perception.push.colour_icp import transform
from perception.push.types import Hypothesis, PushAnalysis


def ratio_fp(segment: np.ndarray, labels: np.ndarray, label: int) -> tuple[float, float]:
    """Segmentation ratio and false-positive rate of a mask for one ground-truth label."""
    seg = segment.reshape(-1).astype(bool)
    gt = labels.reshape(-1) == label
    ratio = float((seg & gt).sum() / max(1, int(gt.sum())))
    fp = float((seg & ~gt).sum() / seg.sum()) if seg.any() else 0.0
    return ratio, fp


def relocalisation_ok(
    T_est: np.ndarray,
    hyp: Hypothesis,
    labels_before: np.ndarray,
    after_points_on_object: np.ndarray,
    label: int,
    tol_m: float = 0.01,
    T_true: np.ndarray | None = None,
) -> bool | None:
    """Did the estimated motion put the hypothesis' object points onto the object?

    A symmetric object turned about its axis of symmetry fits as well (the paper accepts
    that), so success is judged by where the points land, not by the pose: at least 80 % of
    the hypothesis' points that lay on the object must land within ``tol_m`` of the object's
    points after the push. With the object's true motion ``T_true`` only the points it puts
    onto the object's visible points are judged (a side the push turned away or hid behind
    another object has nothing to land on). ``None`` when the hypothesis held no point of the
    object (still in view).
    """
    on = labels_before.reshape(-1)[hyp.pixel_index] == label
    if on.sum() < 10 or len(after_points_on_object) < 10:
        return None
    pts = hyp.points_world[on]
    tree = cKDTree(after_points_on_object)
    if T_true is not None:
        d_true, _ = tree.query(transform(T_true, pts), distance_upper_bound=tol_m)
        pts = pts[np.isfinite(d_true)]
        if len(pts) < 10:
            return None
    d, _ = tree.query(transform(T_est, pts), distance_upper_bound=tol_m)
    return bool(np.mean(np.isfinite(d)) >= 0.8)


def save_frame(
    path: Path,
    frame: RgbdFrame,
    pushed_id: int,
    T_world_obj: np.ndarray,
    copies: list[int] | None = None,
    push_vector: np.ndarray | None = None,
    label: int | None = None,
) -> None:
    """The frame (with its labels, the object's pose, after a push the push's intended
    displacement, and for a Table I frame the labels a recognition may land on, empty for
    the scene without the object, and the object's own label, which differs from the
    trial's where objects were left out) as ``.npz``, to replay offline."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, Any] = {
        "rgb": frame.rgb,
        "depth": frame.depth,
        "K": frame.K,
        "T_world_cam": frame.T_world_cam,
        "labels": frame.labels if frame.labels is not None else np.zeros(0, np.int32),
        "pushed_id": np.int64(pushed_id),
        "T_world_obj": np.asarray(T_world_obj, dtype=np.float64),
    }
    if push_vector is not None:
        arrays["push_vector_world"] = np.asarray(push_vector, dtype=np.float64)
    if copies is not None:
        arrays["copies"] = np.asarray(copies, dtype=np.int64)
    if label is not None:
        arrays["label"] = np.int64(label)
    np.savez_compressed(path, **arrays)


def dump_overlay(path: Path, frame: RgbdFrame, a: PushAnalysis, label: int) -> None:
    """Overlay: segmentation green, other changed pixels magenta, the object outlined."""
    img = frame.rgb.astype(np.float64)
    h, w = frame.shape
    seg = a.segment_mask.reshape(h, w) if a.segment_mask is not None else np.zeros((h, w), bool)
    ch = a.change.changed_after.reshape(h, w) if a.change is not None else np.zeros((h, w), bool)
    img[seg] = 0.5 * img[seg] + [0, 127, 0]
    img[ch & ~seg] = 0.5 * img[ch & ~seg] + [127, 0, 127]
    out = np.ascontiguousarray(img.astype(np.uint8)[:, :, ::-1])
    if frame.labels is not None:
        m = (frame.labels == label).astype(np.uint8)
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, (255, 255, 255), 1)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), out)
