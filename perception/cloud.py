"""From an RGB-D frame to the coloured point cloud of what stands on the table.

Steps: back-project the valid depth pixels, move them to the world frame with the frame's
``T_world_cam``; find the table's plane among the scene's planes (:mod:`perception.table`:
not the floor, a wall or the top of a pile of books); keep the points higher above it than a
margin over the table's depth noise (``min_height_floor_m`` … ``min_height_m``) and lower than
``max_height_m`` whose projection falls inside the table's
extent (convex hull of its patches of plane inliers); downsample them on a voxel grid,
keeping for every voxel the mean position and colour, the pixel of one member, the majority
ground-truth label and the map from every member pixel to its voxel point (so label images
can be written densely on the input grid).

Frames: points stay in the frame's world frame (camera frame for bare recordings whose
``T_world_cam`` is identity). "Up" is the plane's unit normal, oriented towards the camera;
:meth:`perception.types.SceneCloud.table_axes` gives the table frame built from it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.rows import column_max, column_min, in_box
from perception.table import (
    TableConfig,
    TableFit,
    find_table,
    noise_height_threshold,
    table_extent_mask,
    table_pixels,
    thin_layer_beyond,
)
from perception.threads import one_thread
from perception.types import SceneCloud

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CloudConfig:
    """Parameters of :func:`frame_to_cloud`.

    Attributes:
        voxel_size_m: edge of the downsampling voxels, metres.
        max_depth_m: depth beyond which pixels are ignored, metres.
        min_height_m: points lower than this above the table are table when the depth is
            noisy, metres; 12 mm is four times a depth camera's noise at 1 m.
        min_height_floor_m: the least margin when the depth is clean, metres (the margin is
            ``height_noise_factor`` × the table's measured noise, between the two).
        height_noise_factor: margin in units of the table's depth noise.
        max_height_m: points higher than this above the table are ignored, metres.
        table: how the table's plane and extent are found.
        seed: random seed of the table-colour sample (results are deterministic).
    """

    voxel_size_m: float = 0.005
    max_depth_m: float = 3.0
    min_height_m: float = 0.012
    min_height_floor_m: float = 0.004
    height_noise_factor: float = 4.0
    max_height_m: float = 0.6
    table: TableConfig = field(default_factory=TableConfig)
    seed: int = 0


def backproject(frame: RgbdFrame, max_depth_m: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """The valid depth pixels of a frame as world points.

    Args:
        frame: the RGB-D frame.
        max_depth_m: farther pixels are invalid, metres.

    Returns:
        ``(points_world, pixel_index)``: (M, 3) float64 metres, world frame, and (M,) int64
        flat pixel indices ``row * W + col``.

    Raises:
        InputError: the frame has no valid depth.
    """
    depth = frame.depth
    valid = np.isfinite(depth) & (depth > 0) & (depth < max_depth_m)
    pix = np.flatnonzero(valid)
    if len(pix) < 3:
        raise InputError(
            f"frame {frame.frame_id or '<unnamed>'}: no valid depth "
            f"({len(pix)} of {depth.size} pixels are finite, > 0 and < {max_depth_m} m)"
        )
    w = depth.shape[1]
    rows, cols = np.divmod(pix, w)
    z = depth.reshape(-1)[pix].astype(np.float64)
    return pixels_to_world(rows, cols, z, frame.K, frame.T_world_cam), pix.astype(np.int64)


def pixels_to_world(
    rows: np.ndarray, cols: np.ndarray, z: np.ndarray, K: np.ndarray, T_world_cam: np.ndarray
) -> np.ndarray:
    """Pixels at their depths as world points: the pinhole back-projection every cloud uses.

    Args:
        rows, cols: pixel coordinates, any one shape (broadcast with ``z``).
        z: depth along the optical axis, metres (NaN stays NaN).
        K: (3, 3) pinhole intrinsics, pixels.
        T_world_cam: (4, 4) camera pose in the world.

    Returns:
        (N, 3) float64 world points, metres, in the flattened order of ``z``.
    """
    rows, cols, z = (np.ravel(a) for a in np.broadcast_arrays(rows, cols, z))
    # one (N, 3) array filled column by column and moved in place: fewer temporaries of a
    # frame's size than a stack and a sum
    pts_cam = np.empty((len(z), 3), dtype=np.float64)
    pts_cam[:, 0] = (cols - K[0, 2]) * z / K[0, 0]
    pts_cam[:, 1] = (rows - K[1, 2]) * z / K[1, 1]
    pts_cam[:, 2] = z
    pts_world: np.ndarray = pts_cam @ T_world_cam[:3, :3].T
    pts_world += T_world_cam[:3, 3]
    return pts_world


def _table_colors(
    frame: RgbdFrame,
    table_pix: np.ndarray,
    table_pts: np.ndarray,
    object_pts: np.ndarray,
    cfg: CloudConfig,
) -> np.ndarray:
    """(M, 3) float32 RGB 0…1 of up to 2000 table points, those near the objects first."""
    if len(table_pix) == 0:
        return np.zeros((0, 3), np.float32)
    rng = np.random.default_rng(cfg.seed)
    pick = rng.choice(len(table_pix), size=min(len(table_pix), 8000), replace=False)
    if len(object_pts):
        lo = column_min(object_pts) - 0.1
        hi = column_max(object_pts) + 0.1
        near = in_box(table_pts[pick], lo, hi)
        if np.count_nonzero(near) >= 200:
            pick = pick[near]
    pick = pick[:2000]
    rgb = frame.rgb.reshape(-1, 3)[table_pix[pick]].astype(np.float32) / np.float32(255.0)
    return np.asarray(rgb, dtype=np.float32)


def _above_table(
    pts: np.ndarray,
    pix: np.ndarray,
    shape: tuple[int, int],
    fit: TableFit,
    R: np.ndarray,
    cfg: CloudConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the points that stand on the table (above the noise margin, below
    ``max_height_m``, off the walls, inside the table's extent or a thin layer lying on the
    table beyond it) and the table's own points (a mask), of (N, 3) world points ``pts``
    from pixels ``pix``."""
    plane = fit.plane
    height = pts @ plane[:3] + plane[3]
    uv = pts @ R[:2].T
    on_table = table_pixels(height, pix, shape, cfg.max_height_m, cfg.table)
    min_h = noise_height_threshold(
        height[on_table], cfg.min_height_m, cfg.min_height_floor_m, cfg.height_noise_factor
    )
    keep = (height > min_h) & (height < cfg.max_height_m)
    for wall in fit.walls:
        keep &= np.abs(pts @ wall[:3] + wall[3]) >= cfg.table.plane_distance_m
    if np.count_nonzero(on_table) >= 3 and np.any(keep):
        kept = np.flatnonzero(keep)
        inside = table_extent_mask(uv[kept], uv[on_table], cfg.table)
        out = kept[~inside]
        if not len(out):
            return kept[inside], on_table
        anchors = np.concatenate([np.flatnonzero(on_table), kept[inside]])
        layer = thin_layer_beyond(uv[out], height[out], pts[out], pts[anchors], cfg.table)
        return np.sort(np.concatenate([kept[inside], out[layer]])), on_table
    return np.zeros(0, dtype=np.int64), on_table


def _voxel_means(
    sel: np.ndarray, rgb: np.ndarray, R: np.ndarray, voxel_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mean position and colour per voxel of a grid aligned with the table frame ``R``.

    Returns:
        ``(points, colors, first, inverse)``: (V, 3) float64 metres, (V, 3) float32 0–1, the
        index of one member per voxel and each point's voxel.
    """
    key3 = np.floor((sel @ R.T) / voxel_m).astype(np.int64)
    key3 -= column_min(key3)
    span = column_max(key3) + 1
    key = (key3[:, 0] * span[1] + key3[:, 1]) * span[2] + key3[:, 2]
    _, first, inverse, counts = np.unique(
        key, return_index=True, return_inverse=True, return_counts=True
    )
    inverse = inverse.reshape(-1)
    nv = len(first)
    sums = np.stack([np.bincount(inverse, sel[:, k], minlength=nv) for k in range(3)], axis=1)
    csum = np.stack([np.bincount(inverse, rgb[:, k], minlength=nv) for k in range(3)], axis=1)
    return sums / counts[:, None], (csum / counts[:, None]).astype(np.float32), first, inverse


def _majority_labels(lab: np.ndarray, inverse: np.ndarray, nv: int) -> np.ndarray:
    """(V,) int32 majority of the (N,) labels ``lab`` per voxel ``inverse`` (sort by (voxel,
    label) and count runs)."""
    order = np.lexsort((lab, inverse))
    v_sorted, l_sorted = inverse[order], lab[order]
    change = np.ones(len(order), dtype=bool)
    change[1:] = (v_sorted[1:] != v_sorted[:-1]) | (l_sorted[1:] != l_sorted[:-1])
    starts = np.flatnonzero(change)
    run_len = np.diff(np.append(starts, len(order)))
    run_v, run_l = v_sorted[starts], l_sorted[starts]
    best = np.lexsort((-run_len, run_v))
    first_of_v = np.ones(len(best), dtype=bool)
    first_of_v[1:] = run_v[best][1:] != run_v[best][:-1]
    gt = np.zeros(nv, dtype=np.int32)
    gt[run_v[best][first_of_v]] = run_l[best][first_of_v].astype(np.int32)
    return gt


def frame_to_cloud(frame: RgbdFrame, cfg: CloudConfig | None = None) -> SceneCloud:
    """The voxel-downsampled coloured cloud of the points above the table.

    Args:
        frame: an RGB-D frame (colour may be all zero: the geometry still works).
        cfg: parameters; defaults to :class:`CloudConfig`.

    Returns:
        A :class:`SceneCloud` in the world frame; ``gt_labels`` holds, per voxel point, the
        majority of ``frame.labels`` (raw, as the frame has them) over its pixels when the
        frame has labels. An empty table gives a cloud of zero points.

    Raises:
        InputError: the frame has no valid depth.
    """
    # one BLAS/OpenMP thread: on a shared 2-core machine the threads' spinning over these
    # (N, 3) products costs more CPU than they save
    with one_thread():
        return _frame_to_cloud(frame, cfg or CloudConfig())


def _frame_to_cloud(frame: RgbdFrame, cfg: CloudConfig) -> SceneCloud:
    pts, pix = backproject(frame, cfg.max_depth_m)
    fit = find_table(pts, frame.T_world_cam, cfg.max_height_m, cfg.table)
    plane = fit.plane
    shell = SceneCloud(
        points_world=np.zeros((0, 3)),
        colors=np.zeros((0, 3), np.float32),
        pixel_index=np.zeros(0, np.int64),
        image_shape=frame.shape,
        plane=plane,
        T_world_cam=frame.T_world_cam.copy(),
    )
    R = shell.table_axes()
    idx, on_table = _above_table(pts, pix, frame.shape, fit, R, cfg)
    labels_img = None if frame.labels is None else frame.labels.reshape(-1)
    shell.background_colors = _table_colors(frame, pix[on_table], pts[on_table], pts[idx], cfg)
    if len(idx) == 0:
        log.info("frame %s: nothing above the table", frame.frame_id)
        shell.gt_labels = None if labels_img is None else np.zeros(0, np.int32)
        shell.pixel_members = np.zeros(0, np.int64)
        shell.pixel_owner = np.zeros(0, np.int64)
        return shell
    sel = pts[idx]
    sel_pix = pix[idx]
    rgb = frame.rgb.reshape(-1, 3)[sel_pix].astype(np.float64) / 255.0
    points, colors, first, inverse = _voxel_means(sel, rgb, R, cfg.voxel_size_m)
    gt = None
    if labels_img is not None:
        gt = _majority_labels(labels_img[sel_pix].astype(np.int64), inverse, len(first))
    return SceneCloud(
        points_world=points,
        colors=colors,
        pixel_index=sel_pix[first].astype(np.int64),
        image_shape=frame.shape,
        plane=plane,
        gt_labels=gt,
        T_world_cam=frame.T_world_cam.copy(),
        pixel_members=sel_pix.astype(np.int64),
        pixel_owner=inverse.astype(np.int64),
        background_colors=shell.background_colors,
    )
