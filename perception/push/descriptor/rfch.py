"""The descriptor: a learned object (:class:`ObjectModel`, the camera's view of it) and its
receptive-field co-occurrence histogram (RFCH, Ekvall & Kragić): per-pixel receptive-field
vectors, quantised against cluster centres learned on the object, pairs of quantised pixels a
few pixels apart counted."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.push.cloud import OrganisedCloud, axis_depth, project

#: Feature definition version; a model with another version is refused.
DESCRIPTOR_VERSION = 1


@dataclass
class ObjectModel:
    """A learned object.

    Attributes:
        centres: (k, 4) float64 receptive-field cluster centres.
        radius: mean distance of training pixels to their centre.
        histogram: (k * k,) float64 normalised co-occurrence histogram.
        window_px: (h, w) bounding box of the training region, pixels.
        points_world: (N, 3) float64 learned RGB-D points, world frame.
        chroma: (N, 3) their normalised RGB.
        version: :data:`DESCRIPTOR_VERSION` of the feature definition.
        view: where the camera saw the object from when it was learned (None: unknown).
        outside_learned: the share of the surface of the object's colours joined to the
            learned points in the frame they were learned from that lay outside their box
            (:func:`learned_outside`): more than 0 when the mask held only part of the
            object, or a touching neighbour of its colour stood there.
    """

    centres: np.ndarray
    radius: float
    histogram: np.ndarray
    window_px: tuple[int, int]
    points_world: np.ndarray
    chroma: np.ndarray
    version: int = DESCRIPTOR_VERSION
    view: LearnedView | None = None
    outside_learned: float = 0.0


@dataclass(frozen=True)
class LearnedView:
    """The camera's view of a learned object: what it could and could not have seen then.

    Attributes:
        depth: (H*W,) float32 depth of every pixel along the camera axis, metres (NaN
            where invalid).
        K: (3, 3) intrinsics.
        T_world_cam: (4, 4) camera pose.
        image_shape: (H, W).
        table_z: height (world z) of the supporting plane under the learned points, metres
            (None: unknown).
    """

    depth: np.ndarray
    K: np.ndarray
    T_world_cam: np.ndarray
    image_shape: tuple[int, int]
    table_z: float | None = None

    @classmethod
    def of(
        cls, cloud: OrganisedCloud, plane: np.ndarray | None = None, at: np.ndarray | None = None
    ) -> LearnedView:
        """The view of a frame's cloud; with the supporting ``plane`` (4,) and a point ``at``
        (3,) above it, also the table's height there."""
        Tc = cloud.T_world_cam
        z = axis_depth(cloud.points_world, Tc).astype(np.float32)
        table_z = None
        if plane is not None and at is not None and abs(plane[2]) > 0.5:
            table_z = float(-(plane[3] + plane[0] * at[0] + plane[1] * at[1]) / plane[2])
        return cls(z, cloud.K.copy(), Tc.copy(), cloud.image_shape, table_z)

    def hidden(self, points_world: np.ndarray, tol_m: float) -> np.ndarray:
        """(N,) bool: the points lay more than ``tol_m`` behind the surface the camera saw
        (inside the image, with valid depth): the camera could not have seen them."""
        idx, inside = project(points_world, self.K, self.T_world_cam, self.image_shape)
        z = axis_depth(points_world, self.T_world_cam)
        z_seen = np.where(inside, self.depth[idx], np.nan)
        with np.errstate(invalid="ignore"):
            return np.asarray(z > z_seen + tol_m)


def receptive_fields(rgb: np.ndarray, derivative_weight: float) -> np.ndarray:
    """(H, W, 4) float64 features: chroma r, g; gradient magnitude; Laplacian of intensity.

    Args:
        rgb: (H, W, 3) float colour in 0…1.
        derivative_weight: scale of the two derivative channels.
    """
    img = rgb.astype(np.float32)
    s = np.maximum(img.sum(axis=2), 1e-3)
    r, g = img[..., 0] / s, img[..., 1] / s
    grey = cv2.GaussianBlur(img.mean(axis=2), (0, 0), 1.0)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    mag = np.sqrt(gx * gx + gy * gy)
    lap = cv2.Laplacian(grey, cv2.CV_32F, ksize=3)
    f = np.stack([r, g, derivative_weight * mag, derivative_weight * lap], axis=-1)
    return f.astype(np.float64)


def quantise(feat: np.ndarray, model_centres: np.ndarray, max_dist: float) -> np.ndarray:
    """(H, W) int label of the nearest centre, ``k`` where farther than ``max_dist``."""
    h, w, d = feat.shape
    flat = feat.reshape(-1, d)
    d2 = ((flat[:, None, :] - model_centres[None, :, :]) ** 2).sum(axis=2)
    lab = np.argmin(d2, axis=1)
    far = np.sqrt(d2[np.arange(len(flat)), lab]) > max_dist
    lab[far] = len(model_centres)
    return np.asarray(lab.reshape(h, w))


def pair_codes(lab: np.ndarray, k: int, dy: int, dx: int) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric pair code per pixel for one offset (``-1`` where invalid) and the valid mask."""
    h, w = lab.shape
    a = lab[max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)]
    b = lab[max(0, dy) : h + min(0, dy), max(0, dx) : w + min(0, dx)]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    code = lo * k + hi
    ok = (a < k) & (b < k)
    full = np.full((h, w), -1, dtype=np.int64)
    full[max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)] = np.where(ok, code, -1)
    return full, full >= 0


def histogram(
    lab: np.ndarray, mask: np.ndarray, k: int, offsets: tuple[tuple[int, int], ...]
) -> np.ndarray:
    hist = np.zeros(k * k)
    for dy, dx in offsets:
        code, ok = pair_codes(lab, k, dy, dx)
        # both pixels of a pair must lie in the mask
        shifted = np.zeros_like(mask)
        h, w = mask.shape
        shifted[max(0, -dy) : h - max(0, dy), max(0, -dx) : w - max(0, dx)] = mask[
            max(0, dy) : h + min(0, dy), max(0, dx) : w + min(0, dx)
        ]
        sel = ok & mask & shifted
        hist += np.bincount(code[sel], minlength=k * k)
    return np.asarray(hist / max(float(hist.sum()), 1.0))
