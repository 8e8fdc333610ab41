"""What changed between the frames before and after a push (paper §III-C).

Two methods: the image difference, searching the shift of up to ±4 px that best aligns the
two images (for heads that return to the same pose), and the cloud alignment, which registers
the two clouds and marks points far from their nearest neighbour or of a different colour.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import Enum

import cv2
import numpy as np
from scipy.spatial import cKDTree

from perception.push.cloud import MAX_CHROMA_DISTANCE, OrganisedCloud

log = logging.getLogger(__name__)


class ChangeMethod(str, Enum):
    """How change is detected."""

    IMAGE = "image"
    CLOUD = "cloud"


@dataclass(frozen=True)
class ChangeConfig:
    """Parameters of change detection.

    Attributes:
        method: image difference or cloud alignment.
        max_shift_px: the image-shift search covers ±this many pixels.
        colour_threshold: a pixel changed when a channel differs by more than this (0…1).
        depth_threshold_m: … or its depth differs by more than this, metres.
        cloud_distance_m: cloud method: farther than this from the nearest neighbour = changed.
        chroma_threshold: cloud method: normalised-RGB distance above which a point changed.
        open_px: morphological opening radius removing isolated changed pixels.
        min_changed_fraction: below this share of valid pixels, nothing changed.
        min_changed_pixels: … or below this many pixels.
    """

    method: ChangeMethod = ChangeMethod.IMAGE
    max_shift_px: int = 4
    colour_threshold: float = 0.10
    depth_threshold_m: float = 0.012
    cloud_distance_m: float = 0.01
    chroma_threshold: float = 0.06
    open_px: int = 1
    min_changed_fraction: float = 0.001
    min_changed_pixels: int = 40


@dataclass
class ChangeResult:
    """Changed regions, on each frame's own grid.

    Attributes:
        changed_before: (H*W,) bool, pixels of the before frame whose content changed.
        changed_after: (H*W,) bool, pixels of the after frame whose content changed.
        shift_px: (dy, dx) that best aligned after to before (image method; (0, 0) otherwise).
        changed_fraction: share of valid pixels that changed.
        any_change: whether anything changed at all.
    """

    changed_before: np.ndarray
    changed_after: np.ndarray
    shift_px: tuple[int, int]
    changed_fraction: float
    any_change: bool


def shift_image(img: np.ndarray, dy: int, dx: int) -> np.ndarray:
    """``out[r, c] = img[r + dy, c + dx]`` (edges repeated)."""
    h, w = img.shape[:2]
    rows = np.clip(np.arange(h) + dy, 0, h - 1)
    cols = np.clip(np.arange(w) + dx, 0, w - 1)
    return img[rows][:, cols]


def _best_shift(grey_b: np.ndarray, grey_a: np.ndarray, max_shift: int) -> tuple[int, int]:
    m = max_shift
    core_b = grey_b[m:-m, m:-m] if m > 0 else grey_b
    best, best_cost = (0, 0), np.inf
    h, w = grey_b.shape
    for dy in range(-m, m + 1):
        for dx in range(-m, m + 1):
            core_a = grey_a[m + dy : h - m + dy, m + dx : w - m + dx]
            cost = float(np.mean(np.abs(core_b - core_a)))
            if cost < best_cost - 1e-9 or (
                abs(cost - best_cost) <= 1e-9 and abs(dy) + abs(dx) < sum(map(abs, best))
            ):
                best, best_cost = (dy, dx), cost
    return best


def _clean(mask: np.ndarray, open_px: int) -> np.ndarray:
    if open_px <= 0:
        return mask
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * open_px + 1, 2 * open_px + 1))
    return cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, k).astype(bool)


def detect_change(
    before: OrganisedCloud, after: OrganisedCloud, config: ChangeConfig | None = None
) -> ChangeResult:
    """Find what changed between two frames of the same head.

    Args:
        before: the cloud before the push.
        after: the cloud after it (same image size for the image method).
        config: parameters.
    """
    cfg = config or ChangeConfig()
    if cfg.method is ChangeMethod.CLOUD or before.image_shape != after.image_shape:
        return _cloud_change(before, after, cfg)
    h, w = before.image_shape
    img_b = before.rgb.reshape(h, w, 3)
    img_a = after.rgb.reshape(h, w, 3)
    grey_b = img_b.mean(axis=2)
    grey_a = img_a.mean(axis=2)
    # coarse search on half resolution, then ±1 px refinement at full resolution
    half = _best_shift(grey_b[::2, ::2], grey_a[::2, ::2], max(1, cfg.max_shift_px // 2))
    best, best_cost = (0, 0), np.inf
    m = cfg.max_shift_px
    core_b = grey_b[m : h - m, m : w - m]
    for dy in range(2 * half[0] - 1, 2 * half[0] + 2):
        for dx in range(2 * half[1] - 1, 2 * half[1] + 2):
            if abs(dy) > m or abs(dx) > m:
                continue
            cost = float(np.mean(np.abs(core_b - grey_a[m + dy : h - m + dy, m + dx : w - m + dx])))
            if cost < best_cost:
                best, best_cost = (dy, dx), cost
    dy, dx = best
    a_al = shift_image(img_a, dy, dx)
    diff = np.abs(img_b - a_al).max(axis=2) > cfg.colour_threshold
    depth_b = before.points_world.reshape(h, w, 3)
    valid_b = before.valid.reshape(h, w)
    valid_a = shift_image(after.valid.reshape(h, w), dy, dx)
    # depth along each camera's optical axis (what an image shift leaves unchanged)
    Tb, Ta = before.T_world_cam, after.T_world_cam
    rng_b = (depth_b - Tb[:3, 3]) @ Tb[:3, 2]
    rng_a = shift_image((after.points_world.reshape(h, w, 3) - Ta[:3, 3]) @ Ta[:3, 2], dy, dx)
    both = valid_b & valid_a
    with np.errstate(invalid="ignore"):
        ddiff = np.zeros((h, w), dtype=bool)
        ddiff[both] = np.abs(rng_b[both] - rng_a[both]) > cfg.depth_threshold_m
    changed_b = _clean((diff | ddiff) & (valid_b | valid_a), cfg.open_px)
    if m > 0:  # the image borders see new content when the head shifted: not a change
        changed_b[:m], changed_b[-m:], changed_b[:, :m], changed_b[:, -m:] = (
            False,
            False,
            False,
            False,
        )
    # the same content at after-pixel (r, c) sits at before-pixel (r - dy, c - dx)
    changed_a = shift_image(changed_b, -dy, -dx)
    n_valid = max(1, before.n_valid)
    frac = float(changed_b.sum()) / n_valid
    any_change = frac >= cfg.min_changed_fraction and int(changed_b.sum()) >= cfg.min_changed_pixels
    log.debug("change: shift %s, %.4f of the pixels changed", best, frac)
    return ChangeResult(
        changed_before=changed_b.reshape(-1) & before.valid,
        changed_after=changed_a.reshape(-1) & after.valid,
        shift_px=(dy, dx),
        changed_fraction=frac,
        any_change=bool(any_change),
    )


def _features(cloud: OrganisedCloud, idx: np.ndarray) -> np.ndarray:
    w = 0.1 / MAX_CHROMA_DISTANCE
    return np.hstack([cloud.points_world[idx], w * cloud.chroma[idx].astype(np.float64)])


def _cloud_change(before: OrganisedCloud, after: OrganisedCloud, cfg: ChangeConfig) -> ChangeResult:
    """Align after to before (point-to-point ICP, identity start), then compare neighbours."""
    import open3d as o3d

    ib = np.flatnonzero(before.valid)
    ia = np.flatnonzero(after.valid)
    pb = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(before.points_world[ib]))
    pa = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(after.points_world[ia]))
    reg = o3d.pipelines.registration.registration_icp(
        pa.voxel_down_sample(0.01),
        pb.voxel_down_sample(0.01),
        0.03,
        np.eye(4),
        o3d.pipelines.registration.TransformationEstimationPointToPoint(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=20),
    )
    T = np.asarray(reg.transformation)
    pa_al = after.points_world[ia] @ T[:3, :3].T + T[:3, 3]
    tree_b = cKDTree(before.points_world[ib])
    tree_a = cKDTree(pa_al)
    d_ab, j_ab = tree_b.query(pa_al, workers=2)
    pb_pts = before.points_world[ib]
    d_ba, j_ba = tree_a.query(pb_pts, workers=2)
    chg_a = (d_ab > cfg.cloud_distance_m) | (
        np.linalg.norm(after.chroma[ia] - before.chroma[ib[j_ab]], axis=1) > cfg.chroma_threshold
    )
    chg_b = (d_ba > cfg.cloud_distance_m) | (
        np.linalg.norm(before.chroma[ib] - after.chroma[ia[j_ba]], axis=1) > cfg.chroma_threshold
    )
    raw_a = np.zeros(after.valid.shape, dtype=bool)
    raw_b = np.zeros(before.valid.shape, dtype=bool)
    raw_a[ia[chg_a]] = True
    raw_b[ib[chg_b]] = True
    changed_a = _clean(raw_a.reshape(after.image_shape), cfg.open_px).reshape(-1)
    changed_b = _clean(raw_b.reshape(before.image_shape), cfg.open_px).reshape(-1)
    frac = float(changed_b.sum()) / max(1, before.n_valid)
    any_change = frac >= cfg.min_changed_fraction and int(changed_b.sum()) >= cfg.min_changed_pixels
    return ChangeResult(changed_b, changed_a, (0, 0), frac, bool(any_change))
