"""Organised coloured clouds built from one :class:`~bus.messages.RgbdFrame`.

Pure numpy: the frame's pixels are back-projected with its pinhole intrinsics and moved into
the world with ``T_world_cam`` (:func:`perception.cloud.pixels_to_world`, the back-projection
the segmentation's clouds use too); the grid structure is kept so image-space operations
(change masks, regions) and 3-D operations (ICP, distances) address the same points.

Both pipelines fit planes with one function, :func:`perception.table.ransac_plane` (Open3D's
RANSAC on one seeded thread). The push pipeline's supporting plane (:func:`fit_support_plane`)
is the dominant plane of the whole frame, one call on at most 20 000 valid points, for the
heights of the initial hypotheses and the descriptor's usable pixels;
:func:`perception.table.find_table` searches several planes, tells the table from the floor,
walls and the tops of flat objects, and refines by least squares — several times the work,
another result, and the push pipeline's figures were measured with the dominant plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.cloud import pixels_to_world
from perception.table import open3d_seeded, ransac_plane

#: Largest Euclidean distance between two normalised-RGB vectors (r+g+b = 1): sqrt(2).
MAX_CHROMA_DISTANCE = float(np.sqrt(2.0))


@dataclass
class OrganisedCloud:
    """The points of one frame, on its (H, W) grid.

    Attributes:
        points_world: (H*W, 3) float64 positions, metres, world frame (NaN where invalid).
        valid: (H*W,) bool, depth valid.
        rgb: (H*W, 3) float32 colour in 0…1.
        chroma: (H*W, 3) float32 normalised RGB (r, g, b) / (r + g + b).
        image_shape: (H, W).
        K: (3, 3) float64 intrinsics.
        T_world_cam: (4, 4) float64 camera pose.
        labels: optional (H*W,) int32 ground-truth instance labels.
    """

    points_world: np.ndarray
    valid: np.ndarray
    rgb: np.ndarray
    chroma: np.ndarray
    image_shape: tuple[int, int]
    K: np.ndarray
    T_world_cam: np.ndarray
    labels: np.ndarray | None = None

    @property
    def n_valid(self) -> int:
        """How many pixels carry a valid 3-D point."""
        return int(self.valid.sum())

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project world points into this frame's image (see :func:`project`)."""
        return project(points_world, self.K, self.T_world_cam, self.image_shape)


def project(
    points_world: np.ndarray, K: np.ndarray, T_world_cam: np.ndarray, image_shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Project world points into a pinhole camera's image.

    Args:
        points_world: (N, 3) float64, metres, world frame.
        K: (3, 3) intrinsics.
        T_world_cam: (4, 4) camera pose.
        image_shape: (H, W).

    Returns:
        ``(pixel_index, inside)``: (N,) int64 flat index ``row * W + col`` (0 where outside)
        and (N,) bool, in front of the camera and inside the image.
    """
    h, w = image_shape
    T_cam_world = np.linalg.inv(T_world_cam)
    p = points_world @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * p[:, 0] / z + K[0, 2]
        v = K[1, 1] * p[:, 1] / z + K[1, 2]
    col = np.round(u)
    row = np.round(v)
    inside = (z > 1e-6) & (col >= 0) & (col < w) & (row >= 0) & (row < h)
    idx = np.zeros(len(points_world), dtype=np.int64)
    idx[inside] = row[inside].astype(np.int64) * w + col[inside].astype(np.int64)
    return idx, inside


def axis_depth(points_world: np.ndarray, T_world_cam: np.ndarray) -> np.ndarray:
    """(N,) depth of world points along a camera's optical axis, metres (NaN stays NaN)."""
    return np.asarray((points_world - T_world_cam[:3, 3]) @ T_world_cam[:3, 2])


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """Normalised RGB of (N, 3) colours in 0…1 → (N, 3) float32 summing to 1 (grey for black)."""
    s = rgb.sum(axis=1, keepdims=True)
    out = np.full(rgb.shape, 1.0 / 3.0, dtype=np.float32)
    ok = s[:, 0] > 1e-3
    out[ok] = (rgb[ok] / s[ok]).astype(np.float32)
    return out


def organise(frame: RgbdFrame, max_depth_m: float = 5.0) -> OrganisedCloud:
    """Back-project a frame into an organised world cloud.

    Args:
        frame: the RGB-D frame (depth in metres, 0/NaN invalid).
        max_depth_m: depths beyond this are treated as invalid.

    Raises:
        InputError: when the frame holds no valid depth at all.
    """
    h, w = frame.shape
    depth = frame.depth.astype(np.float64)
    valid = np.isfinite(depth) & (depth > 1e-4) & (depth < max_depth_m)
    if not valid.any():
        raise InputError(
            f"frame {frame.frame_id or '<unnamed>'} ({h}x{w}) has no valid depth pixel"
        )
    K, T = frame.K, frame.T_world_cam
    cols, rows = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    p_world = pixels_to_world(rows, cols, np.where(valid, depth, np.nan), K, T)
    rgb = frame.rgb.reshape(-1, 3).astype(np.float32) / 255.0
    labels = None if frame.labels is None else frame.labels.reshape(-1).astype(np.int32)
    return OrganisedCloud(
        points_world=p_world,
        valid=valid.reshape(-1),
        rgb=rgb,
        chroma=chromaticity(rgb),
        image_shape=(h, w),
        K=K.copy(),
        T_world_cam=T.copy(),
        labels=labels,
    )


def fit_support_plane(
    cloud: OrganisedCloud, distance_m: float = 0.008, seed: int = 0
) -> np.ndarray:
    """The dominant plane of the frame (:func:`perception.table.ransac_plane` on at most
    20 000 valid points, 200 hypotheses), normal pointing to the camera; deterministic.

    Returns:
        (4,) float64 ``a, b, c, d`` with unit normal, world frame.

    Raises:
        InputError: fewer than 10 valid points.
    """
    pts = cloud.points_world[cloud.valid]
    rng = np.random.default_rng(seed)
    if len(pts) > 20000:
        pts = pts[rng.choice(len(pts), 20000, replace=False)]
    if len(pts) < 10:
        raise InputError(f"only {len(pts)} valid points: cannot fit a supporting plane")
    with open3d_seeded(seed):
        return ransac_plane(pts, distance_m, 200, cloud.T_world_cam[:3, 3])
