"""The replay head: serves recorded real frames as if a camera took them.

Two kinds of recording:

* PCL ``.pcd`` files (organized or not; ascii, binary or binary_compressed). An organized
  cloud gives the image grid directly; its intrinsics are recovered from the points
  themselves (least squares of ``u = fx x / z + cx``) unless given. An unorganized cloud is
  projected with the given intrinsics (or a 640×480 virtual camera that sees every point).
  The ``label`` field, when present, becomes the frame's ``labels``.
* RGB-D folders: ``rgb/*.png``, ``depth/*.png`` (uint16 millimetres, 0 = invalid), optional
  ``label/*.png``, and ``intrinsics.json`` (``fx, fy, cx, cy``) in the folder or its parent,
  or intrinsics passed by the caller.

Recorded frames are in the camera frame: ``T_world_cam`` is the identity.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Sequence
from dataclasses import astuple, dataclass
from pathlib import Path

import cv2
import numpy as np

from bus.errors import InputError
from bus.messages import RgbdFrame
from hw.interfaces import look_at_target
from hw.pcd import PcdCloud, read_pcd

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels."""

    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> np.ndarray:
        """(3, 3) float64 K."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], np.float64)

    @staticmethod
    def parse(text: str) -> Intrinsics:
        """From ``"fx,fy,cx,cy"``."""
        try:
            fx, fy, cx, cy = (float(v) for v in text.split(","))
        except ValueError as exc:
            raise InputError(f"intrinsics must be 'fx,fy,cx,cy', got {text!r}") from exc
        return Intrinsics(fx, fy, cx, cy)

    @staticmethod
    def load(path: Path) -> Intrinsics:
        """From an ``intrinsics.json`` with fx, fy, cx, cy."""
        try:
            data = json.loads(path.read_text())
            return Intrinsics(*(float(data[k]) for k in ("fx", "fy", "cx", "cy")))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise InputError(f"{path}: needs numbers fx, fy, cx, cy ({exc})") from exc


# --------------------------------------------------------------------------- PCD frames


def intrinsics_from_organized(xyz: np.ndarray, width: int, height: int) -> Intrinsics:
    """Recover fx, fy, cx, cy from an organized cloud's points (camera frame)."""
    pts = xyz.reshape(height, width, 3)
    v, u = np.mgrid[0:height, 0:width]
    valid = np.isfinite(pts).all(axis=2) & (pts[..., 2] > 1e-6)
    if valid.sum() < 10:
        raise InputError("organized cloud has fewer than 10 valid points")
    z = pts[..., 2][valid]
    a = pts[..., 0][valid] / z
    b = pts[..., 1][valid] / z
    fx, cx = np.linalg.lstsq(np.stack([a, np.ones_like(a)], 1), u[valid].astype(float), rcond=None)[
        0
    ]
    fy, cy = np.linalg.lstsq(np.stack([b, np.ones_like(b)], 1), v[valid].astype(float), rcond=None)[
        0
    ]
    return Intrinsics(float(fx), float(fy), float(cx), float(cy))


def _organized_intrinsics(cloud: PcdCloud, xyz: np.ndarray, given: Intrinsics | None) -> Intrinsics:
    """An organized cloud's intrinsics: recovered from its points, which fix them; ``given``
    only when they cannot be recovered (a warning when it disagrees with the points)."""
    try:
        own = intrinsics_from_organized(xyz, cloud.width, cloud.height)
    except InputError:
        if given is None:
            raise
        return given
    mine, theirs = np.array(astuple(own)), None if given is None else np.array(astuple(given))
    if theirs is not None and not np.allclose(mine, theirs, rtol=0.01, atol=1.0):
        log.warning(
            "%s: the given intrinsics %s are not used: an organized cloud's points fix its "
            "own (fx %.1f, fy %.1f, cx %.1f, cy %.1f)",
            cloud.path, given, own.fx, own.fy, own.cx, own.cy,
        )  # fmt: skip
    return own


def check_principal_point(intr: Intrinsics, width: int, height: int, path: str | Path) -> None:
    """An :class:`~bus.errors.InputError` naming ``path`` when the principal point lies
    outside its ``width`` × ``height`` image (intrinsics of another camera)."""
    if not (0 <= intr.cx < width and 0 <= intr.cy < height):
        raise InputError(
            f"{path}: the principal point (cx {intr.cx:g}, cy {intr.cy:g}) lies outside the "
            f"{width}×{height} image: intrinsics of another camera?"
        )


def frame_from_pcd(
    cloud: PcdCloud, intrinsics: Intrinsics | None = None, size: tuple[int, int] = (480, 640)
) -> RgbdFrame:
    """An RGB-D frame from a PCD cloud (camera frame; see the module docstring)."""
    xyz = cloud.xyz()
    rgb = cloud.rgb()
    if rgb is None:
        log.warning("%s: no rgb/rgba field; colour set to zero", cloud.path)
        rgb = np.zeros((cloud.n_points, 3), np.uint8)
    labels = cloud.fields.get("label")
    if cloud.organized:
        h, w = cloud.height, cloud.width
        K = _organized_intrinsics(cloud, xyz, intrinsics).matrix()
        depth = xyz[:, 2].astype(np.float32).reshape(h, w)
        depth[~np.isfinite(depth)] = 0.0
        lab = None if labels is None else labels.astype(np.int64).astype(np.int32).reshape(h, w)
        return RgbdFrame(rgb.reshape(h, w, 3).copy(), depth, K, np.eye(4), 0.0, lab, cloud.path)
    h, w = size
    valid = np.isfinite(xyz).all(axis=1) & (xyz[:, 2] > 1e-6)
    if not valid.any():
        raise InputError(f"{cloud.path}: no point in front of the camera (z > 0)")
    p = xyz[valid]
    if intrinsics is None:
        a, b = p[:, 0] / p[:, 2], p[:, 1] / p[:, 2]
        f = 0.95 * min((w / 2) / max(np.abs(a).max(), 1e-6), (h / 2) / max(np.abs(b).max(), 1e-6))
        intrinsics = Intrinsics(f, f, (w - 1) / 2, (h - 1) / 2)
    check_principal_point(intrinsics, w, h, cloud.path)
    K = intrinsics.matrix()
    u = np.round(K[0, 0] * p[:, 0] / p[:, 2] + K[0, 2]).astype(int)
    v = np.round(K[1, 1] * p[:, 1] / p[:, 2] + K[1, 2]).astype(int)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    order = np.argsort(-p[inside, 2])  # far first, near points overwrite
    idx = (v[inside] * w + u[inside])[order]
    depth_flat = np.zeros(h * w, np.float32)
    depth_flat[idx] = p[inside, 2][order]
    colour = np.zeros((h * w, 3), np.uint8)
    colour[idx] = rgb[valid][inside][order]
    lab = None
    if labels is not None:
        flat = np.zeros(h * w, np.int32)
        flat[idx] = labels[valid][inside][order].astype(np.int32)
        lab = flat.reshape(h, w)
    return RgbdFrame(
        colour.reshape(h, w, 3), depth_flat.reshape(h, w), K, np.eye(4), 0.0, lab, cloud.path
    )


# ------------------------------------------------------------------------ RGB-D folders


def _read_png(path: Path, flags: int) -> np.ndarray:
    img = cv2.imread(str(path), flags)
    if img is None:
        raise InputError(f"{path}: not a readable image")
    return img


def _find_intrinsics(rgb_path: Path) -> Intrinsics | None:
    for folder in (rgb_path.parent.parent, rgb_path.parent.parent.parent):
        candidate = folder / "intrinsics.json"
        if candidate.is_file():
            return Intrinsics.load(candidate)
    return None


def frame_from_rgbd(rgb_path: Path, intrinsics: Intrinsics | None = None) -> RgbdFrame:
    """An RGB-D frame from ``<root>/rgb/<name>.png`` and its ``depth`` (and ``label``) twins."""
    root, name = rgb_path.parent.parent, rgb_path.name
    depth_path = root / "depth" / name
    if not depth_path.is_file():
        raise InputError(f"{rgb_path}: no depth image at {depth_path}")
    bgr = _read_png(rgb_path, cv2.IMREAD_COLOR)
    depth_raw = _read_png(depth_path, cv2.IMREAD_ANYDEPTH)
    if depth_raw.dtype != np.uint16:
        raise InputError(f"{depth_path}: depth must be uint16 millimetres, got {depth_raw.dtype}")
    if depth_raw.shape != bgr.shape[:2]:
        raise InputError(f"{depth_path}: size {depth_raw.shape} differs from rgb {bgr.shape[:2]}")
    intr = intrinsics or _find_intrinsics(rgb_path)
    if intr is None:
        raise InputError(
            f"{rgb_path}: no intrinsics.json beside rgb/ and none given "
            "(use --intrinsics fx,fy,cx,cy)"
        )
    check_principal_point(intr, bgr.shape[1], bgr.shape[0], rgb_path)
    labels = None
    label_path = root / "label" / name
    if label_path.is_file():
        lab = _read_png(label_path, cv2.IMREAD_ANYDEPTH)
        labels = lab.astype(np.int32)
    return RgbdFrame(
        np.ascontiguousarray(bgr[..., ::-1]),
        (depth_raw.astype(np.float32) / 1000.0),
        intr.matrix(),
        np.eye(4),
        0.0,
        labels,
        str(rgb_path),
    )


# ----------------------------------------------------------------------------- loading


def list_frames(path: str | Path) -> list[str]:
    """Every frame a path holds: a .pcd, a folder of .pcd files, an RGB-D folder or frame."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file or folder")
    if p.is_file():
        return [str(p)]
    if (p / "rgb").is_dir():
        frames = sorted(str(f) for f in (p / "rgb").glob("*.png"))
    else:
        frames = sorted((str(f) for f in p.glob("*.pcd")), key=_natural)
    if not frames:
        raise InputError(f"{p}: holds no .pcd files and no rgb/*.png frames")
    return frames


def _natural(name: str) -> tuple[object, ...]:
    import re

    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name))


def load_frame(path: str | Path, intrinsics: Intrinsics | None = None) -> RgbdFrame:
    """Load one recorded frame: a ``.pcd`` file, or an RGB-D frame given by its rgb png.

    An RGB-D folder is accepted too when it holds exactly one frame.
    """
    p = Path(path)
    if p.is_dir():
        frames = list_frames(p)
        if len(frames) != 1:
            raise InputError(f"{p}: holds {len(frames)} frames; name one")
        p = Path(frames[0])
    if not p.is_file():
        raise InputError(f"{p}: no such file")
    if p.suffix.lower() == ".pcd":
        return frame_from_pcd(read_pcd(p), intrinsics)
    if p.suffix.lower() == ".png" and p.parent.name in ("rgb", "depth", "label"):
        return frame_from_rgbd(p.parent.parent / "rgb" / p.name, intrinsics)
    raise InputError(f"{p}: not a .pcd file or an RGB-D frame (rgb/<name>.png)")


class ReplayHead:
    """A :class:`hw.interfaces.Head` that serves recorded frames in turn (looping)."""

    def __init__(
        self,
        paths: Sequence[str | Path],
        intrinsics: Intrinsics | None = None,
        loop: bool = True,
    ) -> None:
        self.frames: list[str] = [f for p in paths for f in list_frames(p)]
        if not self.frames:
            raise InputError("replay head needs at least one frame")
        self.intrinsics = intrinsics
        self.loop = loop
        self._next = 0
        self._lock = threading.Lock()
        self._cache: dict[str, RgbdFrame] = {}

    def capture(self) -> RgbdFrame:
        """The next recorded frame, stamped now."""
        with self._lock:
            if self._next >= len(self.frames):
                if not self.loop:
                    raise InputError("replay head: no more frames")
                self._next = 0
            path = self.frames[self._next]
            self._next += 1
            frame = self._cache.get(path)
            if frame is None:
                frame = load_frame(path, self.intrinsics)
                if len(self._cache) < 8:
                    self._cache[path] = frame
        return RgbdFrame(
            frame.rgb,
            frame.depth,
            frame.K,
            frame.T_world_cam,
            time.time(),
            frame.labels,
            frame.frame_id,
        )

    def look_at(self, target_world: np.ndarray) -> None:
        """A recording cannot be re-aimed; the target is checked, logged and ignored."""
        log.info("replay head ignores look_at(%s)", look_at_target(target_world).round(3).tolist())

    def __enter__(self) -> ReplayHead:
        return self

    def __exit__(self, *exc: object) -> None:
        self._cache.clear()
