"""A rendered stereo recording: an ideal calibrated pair looking at a textured box, as PNG
image sequences and a calibration file that :mod:`hw.stereo` opens like a device's. The same
files serve the driver's tests, the contract tests and trying the driver without a camera.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hw.calibration import StereoCalibration, save_stereo_calibration

__all__ = ["SyntheticRecording", "write_synthetic_recording"]


@dataclass(frozen=True)
class SyntheticRecording:
    """A rendered stereo recording on disk (see :func:`write_synthetic_recording`).

    Attributes:
        calibration_path: its calibration file.
        left_pattern: left image sequence, ``folder/left_%04d.png``.
        right_pattern: right image sequence.
        side_by_side_pattern: both images in one frame, ``folder/sbs_%04d.png``.
        depth_m: (H, W) float32 true depth of the left view, metres.
        n_frames: how many pairs were written.
    """

    calibration_path: str
    left_pattern: str
    right_pattern: str
    side_by_side_pattern: str
    depth_m: np.ndarray
    n_frames: int


def write_synthetic_recording(
    folder: str | os.PathLike[str],
    *,
    size: tuple[int, int] = (320, 240),
    fx: float = 300.0,
    baseline_m: float = 0.12,
    background_m: float = 1.2,
    box_m: float = 0.6,
    n_frames: int = 2,
    seed: int = 0,
) -> SyntheticRecording:
    """Render a textured fronto-parallel scene seen by an ideal stereo pair, as PNG files.

    The scene is a background plane at ``background_m`` with a box face at ``box_m`` in the
    middle of the view; both carry random blob textures fixed to their surfaces, so the left
    and right views agree (up to occlusion) with integer disparities ``fx * baseline_m / z``.

    Returns:
        Paths, the true depth of the left view and the frame count.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    w, h = size
    d_bg = round(fx * baseline_m / background_m)
    d_box = round(fx * baseline_m / box_m)
    left, right, box = _render_pair(size, d_bg, d_box, np.random.default_rng(seed))
    (y0, y1), (x0, x1) = box
    depth = np.full((h, w), fx * baseline_m / d_bg, dtype=np.float32)
    depth[y0:y1, x0:x1] = fx * baseline_m / d_box

    for i in range(n_frames):
        cv2.imwrite(str(out / f"left_{i:04d}.png"), left)
        cv2.imwrite(str(out / f"right_{i:04d}.png"), right)
        cv2.imwrite(str(out / f"sbs_{i:04d}.png"), np.hstack([left, right]))
    calib_path = out / "stereo.yaml"
    save_stereo_calibration(calib_path, _ideal_pair(size, fx, baseline_m))
    return SyntheticRecording(
        calibration_path=str(calib_path),
        left_pattern=str(out / "left_%04d.png"),
        right_pattern=str(out / "right_%04d.png"),
        side_by_side_pattern=str(out / "sbs_%04d.png"),
        depth_m=depth,
        n_frames=n_frames,
    )


def _render_pair(
    size: tuple[int, int], d_bg: int, d_box: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, tuple[tuple[int, int], tuple[int, int]]]:
    """(H, W, 3) uint8 left and right views of the background (disparity ``d_bg`` pixels) and
    the box (``d_box``), and the box's rows and columns in the left view."""
    w, h = size

    def texture(width: int) -> np.ndarray:
        small = rng.integers(0, 256, size=(h // 2 + 1, width // 2 + 1, 3), dtype=np.uint8)
        big: np.ndarray = cv2.resize(small, (width, h), interpolation=cv2.INTER_LINEAR)
        fine = rng.integers(-40, 40, size=big.shape)
        out: np.ndarray = np.clip(big.astype(np.int32) + fine, 0, 255).astype(np.uint8)
        return out

    tex_bg = texture(w + d_box + 1)
    tex_box = texture(w + d_box + 1)
    x0, x1 = w * 3 // 8, w * 5 // 8
    y0, y1 = h // 4, h * 3 // 4
    cols = np.arange(w)
    in_box_rows = np.zeros(h, dtype=bool)
    in_box_rows[y0:y1] = True

    left = tex_bg[:, :w].copy()
    left[y0:y1, x0:x1] = tex_box[y0:y1, x0:x1]
    # Right view: a right pixel x_r sees the box where x_r + d_box falls on it, else background.
    box_cols = (cols + d_box >= x0) & (cols + d_box < x1)
    right = tex_bg[:, cols + d_bg].copy()
    rows = np.flatnonzero(in_box_rows)
    rc = np.flatnonzero(box_cols)
    right[np.ix_(rows, rc)] = tex_box[np.ix_(rows, rc + d_box)]
    return left, right, ((y0, y1), (x0, x1))


def _ideal_pair(size: tuple[int, int], fx: float, baseline_m: float) -> StereoCalibration:
    """A distortion-free, rectified pair: same intrinsics, the right camera ``baseline_m``
    to the right of the left one."""
    w, h = size
    K = np.array([[fx, 0.0, (w - 1) / 2], [0.0, fx, (h - 1) / 2], [0.0, 0.0, 1.0]])
    return StereoCalibration(
        K1=K,
        D1=np.zeros(5),
        K2=K.copy(),
        D2=np.zeros(5),
        R=np.eye(3),
        T=np.array([-baseline_m, 0.0, 0.0]),
        image_size=(w, h),
    )
