"""A stereo camera head on OpenCV: capture, rectification and SGBM depth.

The head reads two streams (two cameras, or one side-by-side stream) through
``cv2.VideoCapture``, which opens camera indices, video files, URLs and image sequences
(``left_%04d.png``) alike, so recorded pairs run through the same code path as a device. Each
frame is rectified with the calibration (:mod:`hw.calibration`), matched with semi-global
block matching, and returned as an :class:`bus.messages.RgbdFrame` of the rectified left camera.

Nothing blocks forever: every open and read runs on a worker thread with a timeout, and a
device that stops answering raises :class:`bus.errors.DeviceError` naming it.

Over 500 lines because it is one device read from capture to depth: its settings, the
rectifier and the SGBM matcher, the capture source with its timeouts, and the head that joins
them, each used only here. The rendered recording its tests open is
:mod:`hw.stereo_synthetic`.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Protocol, TypeVar

import cv2
import numpy as np

from bus.errors import ConfigError, DeviceError, InputError
from bus.messages import RgbdFrame
from hw.calibration import StereoCalibration, load_stereo_calibration
from hw.interfaces import look_at_target

log = logging.getLogger(__name__)

_T = TypeVar("_T")


@dataclass(frozen=True)
class StereoConfig:
    """Matching and capture settings of a stereo head.

    Attributes:
        num_disparities: disparity search range, pixels (a positive multiple of 16).
        min_disparity: smallest disparity searched, pixels.
        block_size: SGBM matching block side, pixels (odd, 1…11 typical).
        uniqueness_ratio: SGBM uniqueness margin, percent.
        speckle_window_size: largest speckle region removed, pixels (0 disables).
        speckle_range: disparity variation allowed within a speckle region, pixels.
        disp12_max_diff: left-right consistency tolerance, pixels (< 0 disables).
        mode: ``"sgbm"`` (5 directions), ``"hh"`` (8 directions, more memory) or ``"3way"``.
        min_texture: pixels whose grey-level standard deviation over the matching block is
            below this are marked invalid: SGBM fills texture-free areas with guesses (0 keeps
            them), grey levels.
        min_depth_m: depths below this are marked invalid (0), metres.
        max_depth_m: depths above this are marked invalid (0), metres.
        read_timeout_s: how long one open or frame read may take before the device counts as
            not answering, seconds.
        loop: restart recorded files at their end instead of raising (files only).
    """

    num_disparities: int = 128
    min_disparity: int = 0
    block_size: int = 5
    uniqueness_ratio: int = 10
    speckle_window_size: int = 100
    speckle_range: int = 2
    disp12_max_diff: int = 1
    mode: str = "sgbm"
    min_texture: float = 2.0
    min_depth_m: float = 0.1
    max_depth_m: float = 10.0
    read_timeout_s: float = 5.0
    loop: bool = False

    def __post_init__(self) -> None:
        if self.num_disparities <= 0 or self.num_disparities % 16:
            raise ConfigError(
                f"stereo: num_disparities must be a positive multiple of 16, got "
                f"{self.num_disparities}"
            )
        if self.block_size < 1 or self.block_size % 2 == 0:
            raise ConfigError(f"stereo: block_size must be odd and >= 1, got {self.block_size}")
        if self.mode not in _SGBM_MODES:
            raise ConfigError(
                f"stereo: mode must be one of {sorted(_SGBM_MODES)}, got {self.mode!r}"
            )
        if not 0 < self.min_depth_m < self.max_depth_m:
            raise ConfigError(
                f"stereo: need 0 < min_depth_m < max_depth_m, got {self.min_depth_m}, "
                f"{self.max_depth_m}"
            )
        if self.min_texture < 0:
            raise ConfigError(f"stereo: min_texture must be >= 0, got {self.min_texture}")
        if not self.read_timeout_s > 0:
            raise ConfigError(f"stereo: read_timeout_s must be > 0, got {self.read_timeout_s}")


_SGBM_MODES = {
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,
    "hh": cv2.STEREO_SGBM_MODE_HH,
    "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
}


class Rectifier:
    """Rectification maps and the rectified left camera of a calibrated pair.

    Attributes:
        calibration: the calibration it was built from.
        R1, R2: (3, 3) rectifying rotations of the left and right cameras.
        P1, P2: (3, 4) projections of the rectified left and right cameras.
        K: (3, 3) float64 intrinsics of the rectified left camera.
        baseline_m: baseline of the rectified pair, metres.
        T_world_cam: (4, 4) float64 pose of the rectified left camera in the world.
    """

    def __init__(self, calibration: StereoCalibration) -> None:
        self.calibration = calibration
        size = calibration.image_size
        where = calibration.source or "<stereo calibration>"
        try:
            R1, R2, P1, P2, _Q, _roi1, _roi2 = cv2.stereoRectify(
                calibration.K1,
                calibration.D1,
                calibration.K2,
                calibration.D2,
                size,
                calibration.R,
                calibration.T.reshape(3, 1),
                flags=cv2.CALIB_ZERO_DISPARITY,
                alpha=0,
            )
        except cv2.error as exc:
            raise ConfigError(f"{where}: stereoRectify failed ({exc.err.strip()})") from exc
        tx, ty = float(P2[0, 3]), float(P2[1, 3])
        if abs(ty) > abs(tx):
            raise ConfigError(
                f"{where}: the cameras are stacked vertically (T = {calibration.T.tolist()}); "
                "only side-by-side (horizontal) stereo is supported"
            )
        if tx >= 0:
            raise ConfigError(
                f"{where}: the right camera lies left of the left camera (T = "
                f"{calibration.T.tolist()}, expected T[0] < 0): left and right swapped?"
            )
        self.R1, self.R2, self.P1, self.P2 = R1, R2, P1, P2
        self.K = np.ascontiguousarray(P1[:3, :3], dtype=np.float64)
        self.baseline_m = -tx / float(P2[0, 0])
        self._maps_left = cv2.initUndistortRectifyMap(
            calibration.K1, calibration.D1, R1, P1, size, cv2.CV_32FC1
        )
        self._maps_right = cv2.initUndistortRectifyMap(
            calibration.K2, calibration.D2, R2, P2, size, cv2.CV_32FC1
        )
        T_left_rect = np.eye(4)
        T_left_rect[:3, :3] = R1.T  # x_rect = R1 x_left
        self.T_world_cam = calibration.T_world_cam @ T_left_rect

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Undistort and rectify a pair of images of the calibrated size.

        Args:
            left: (H, W[, C]) left image.
            right: (H, W[, C]) right image.

        Returns:
            The rectified images, same shapes and dtypes.

        Raises:
            bus.errors.ConfigError: the images are not of the calibrated size.
        """
        w, h = self.calibration.image_size
        for name, img in (("left", left), ("right", right)):
            if img.shape[:2] != (h, w):
                raise ConfigError(
                    f"{self.calibration.source or 'stereo calibration'}: the calibration is for "
                    f"{w}x{h} images, the {name} image is {img.shape[1]}x{img.shape[0]} "
                    "(wrong calibration file for this camera?)"
                )
        left_r = cv2.remap(left, *self._maps_left, interpolation=cv2.INTER_LINEAR)
        right_r = cv2.remap(right, *self._maps_right, interpolation=cv2.INTER_LINEAR)
        return left_r, right_r


class StereoMatcher:
    """SGBM disparity and depth of a rectified pair."""

    def __init__(self, config: StereoConfig) -> None:
        self.config = config
        channels = 1
        block = config.block_size
        self._sgbm = cv2.StereoSGBM.create(
            minDisparity=config.min_disparity,
            numDisparities=config.num_disparities,
            blockSize=block,
            P1=8 * channels * block * block,
            P2=32 * channels * block * block,
            disp12MaxDiff=config.disp12_max_diff,
            uniquenessRatio=config.uniqueness_ratio,
            speckleWindowSize=config.speckle_window_size,
            speckleRange=config.speckle_range,
            mode=_SGBM_MODES[config.mode],
        )

    def disparity(self, left_rect: np.ndarray, right_rect: np.ndarray) -> np.ndarray:
        """(H, W) float32 disparity, pixels; NaN where no match was found or no texture."""
        gl = _to_gray(left_rect)
        gr = _to_gray(right_rect)
        raw = self._sgbm.compute(gl, gr)
        disp = raw.astype(np.float32) / 16.0
        disp[raw < self.config.min_disparity * 16] = np.nan
        if self.config.min_texture > 0:
            disp[self.texture(gl) < self.config.min_texture] = np.nan
        return disp

    def texture(self, gray: np.ndarray) -> np.ndarray:
        """(H, W) float32 grey-level standard deviation over the matching block."""
        g = gray.astype(np.float32)
        win = (self.config.block_size, self.config.block_size)
        mean = cv2.boxFilter(g, -1, win)
        mean_sq = cv2.boxFilter(g * g, -1, win)
        sd: np.ndarray = np.sqrt(np.maximum(mean_sq - mean * mean, 0.0))
        return sd

    def depth(
        self, left_rect: np.ndarray, right_rect: np.ndarray, fx: float, baseline_m: float
    ) -> np.ndarray:
        """(H, W) float32 depth along the optical axis, metres; 0 where invalid."""
        disp = self.disparity(left_rect, right_rect)
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = (fx * baseline_m) / disp
        bad = ~np.isfinite(depth) | (depth < self.config.min_depth_m)
        bad |= depth > self.config.max_depth_m
        depth[bad] = 0.0
        return np.asarray(depth, dtype=np.float32)


def _to_gray(img: np.ndarray) -> np.ndarray:
    if img.ndim == 2:
        return img
    gray: np.ndarray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    return gray


def _to_bgr(img: np.ndarray, name: str) -> np.ndarray:
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    if img.ndim != 3 or img.shape[2] != 3:
        raise InputError(f"{name}: expected a colour or grey image, got shape {img.shape}")
    if img.dtype != np.uint8:
        raise InputError(f"{name}: expected 8-bit images, got {img.dtype}")
    return img


class FrameSource(Protocol):
    """Where stereo pairs come from (two captures, a side-by-side stream, a test double)."""

    name: str

    def open(self) -> None:
        """Open the device(s); may block (the head calls it with a timeout)."""
        ...

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """Read one (left, right) pair of BGR uint8 images; may block.

        Raises:
            bus.errors.DeviceError: the stream ended or the device failed.
        """
        ...

    def close(self) -> None:
        """Release the device(s)."""
        ...


def parse_device(spec: str | int) -> str | int:
    """A camera index for an all-digit spec (``"0"`` → 0), else the path / URL / pattern."""
    if isinstance(spec, int):
        return spec
    return int(spec) if spec.strip().isdigit() else spec


def _is_file_like(spec: str | int) -> bool:
    # Not a camera index, a URL or a GStreamer pipeline ("v4l2src ! … ! appsink").
    return isinstance(spec, str) and "://" not in spec and " ! " not in spec


class VideoCaptureSource:
    """Stereo pairs from ``cv2.VideoCapture``: two streams, or one side-by-side stream.

    Args:
        left: camera index, video file, URL or image-sequence pattern (``left_%04d.png``).
        right: the right stream; ``None`` with ``side_by_side=True``.
        side_by_side: ``left`` carries both images in one frame, left half first.
        loop: restart recorded files at their end.
    """

    def __init__(
        self,
        left: str | int,
        right: str | int | None = None,
        *,
        side_by_side: bool = False,
        loop: bool = False,
    ) -> None:
        if side_by_side and right is not None:
            raise ConfigError("stereo: give either two streams or one side-by-side stream")
        if not side_by_side and right is None:
            raise ConfigError("stereo: the right stream is missing (or use side_by_side)")
        self.left = parse_device(left)
        self.right = None if right is None else parse_device(right)
        self.side_by_side = side_by_side
        self.loop = loop
        self.name = f"stereo[{self.left}]" if side_by_side else f"stereo[{self.left}|{self.right}]"
        self._caps: list[cv2.VideoCapture] = []
        self._specs: list[str | int] = []

    def open(self) -> None:
        specs = [self.left] if self.right is None else [self.left, self.right]
        caps: list[cv2.VideoCapture] = []
        for spec in specs:
            if _is_file_like(spec) and "%" not in str(spec) and not Path(str(spec)).exists():
                for cap in caps:
                    cap.release()
                raise DeviceError(f"{self.name}: {spec}: no such file")
            cap = cv2.VideoCapture(spec)
            if not cap.isOpened():
                cap.release()
                for other in caps:
                    other.release()
                what = "camera" if isinstance(spec, int) else "stream"
                raise DeviceError(f"{self.name}: cannot open {what} {spec!r} (missing or busy)")
            caps.append(cap)
        self._caps = caps
        self._specs = specs
        log.info("%s: opened", self.name)

    def _rewind(self) -> bool:
        if not self.loop or not all(_is_file_like(s) for s in self._specs):
            return False
        for cap in self._caps:
            cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        return True

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._caps:
            raise DeviceError(f"{self.name}: not open")
        frames = self._grab_retrieve()
        if frames is None and self._rewind():
            frames = self._grab_retrieve()
        if frames is None:
            raise DeviceError(f"{self.name}: no frame (stream ended or device stopped)")
        if self.side_by_side:
            both = _to_bgr(frames[0], self.name)
            w = both.shape[1]
            if w % 2:
                raise InputError(f"{self.name}: side-by-side frame has odd width {w}")
            return both[:, : w // 2].copy(), both[:, w // 2 :].copy()
        return _to_bgr(frames[0], f"{self.name} left"), _to_bgr(frames[1], f"{self.name} right")

    def _grab_retrieve(self) -> list[np.ndarray] | None:
        # Grab every stream first, then decode: keeps two cameras' exposures close in time.
        if not all(cap.grab() for cap in self._caps):
            return None
        frames = []
        for cap in self._caps:
            ok, frame = cap.retrieve()
            if not ok or frame is None:
                return None
            frames.append(frame)
        return frames

    def close(self) -> None:
        for cap in self._caps:
            cap.release()
        self._caps = []


class DeviceTimeout(DeviceError):
    """A device call did not return within its timeout (the call is abandoned, still running)."""


def _call_with_timeout(fn: Callable[[], _T], timeout_s: float, what: str) -> _T:
    """Run ``fn`` on a daemon thread; raise DeviceError if it takes longer than ``timeout_s``."""
    box: queue.Queue[tuple[bool, object]] = queue.Queue(maxsize=1)

    def run() -> None:
        try:
            box.put((True, fn()))
        except BaseException as exc:
            box.put((False, exc))

    threading.Thread(target=run, name=f"stereo-io {what}", daemon=True).start()
    try:
        ok, value = box.get(timeout=timeout_s)
    except queue.Empty:
        raise DeviceTimeout(f"{what}: no answer within {timeout_s:g} s") from None
    if not ok:
        assert isinstance(value, BaseException)
        raise value
    return value  # type: ignore[return-value]


class StereoHead:
    """A fixed stereo head: a :class:`hw.interfaces.Head` on a rectified, SGBM-matched pair.

    Use as a context manager, or call :meth:`open` / :meth:`close`.

    Args:
        calibration: the pair's calibration.
        source: where the image pairs come from.
        config: matching and timeout settings.
    """

    def __init__(
        self,
        calibration: StereoCalibration,
        source: FrameSource,
        config: StereoConfig | None = None,
    ) -> None:
        self.config = config or StereoConfig()
        self.calibration = calibration
        self.rectifier = Rectifier(calibration)
        self.matcher = StereoMatcher(self.config)
        self.source = source
        self._opened = False
        self._broken = ""
        self._lock = threading.Lock()

    def open(self) -> StereoHead:
        """Open the source (with the read timeout).

        Raises:
            bus.errors.DeviceError: the device is missing or does not answer in time.
        """
        if self._broken:
            raise DeviceError(self._broken)
        if not self._opened:
            try:
                _call_with_timeout(self.source.open, self.config.read_timeout_s, self.source.name)
            except DeviceTimeout as exc:
                self._broken = f"{exc} (the device stopped answering; close and reopen the head)"
                raise
            self._opened = True
        return self

    def __enter__(self) -> StereoHead:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Release the device; a call still stuck in the driver is abandoned, not waited for.

        After a device stopped answering, ``close()`` then ``open()`` tries it afresh.
        """
        if self._opened and not self._broken:
            self.source.close()
        self._opened = False
        self._broken = ""

    def read_pair(self) -> tuple[np.ndarray, np.ndarray]:
        """One raw (left, right) BGR pair, read with the timeout.

        Raises:
            bus.errors.DeviceError: the device is missing, ended, or did not answer in time.
        """
        with self._lock:
            if self._broken:
                raise DeviceError(self._broken)
            self.open()
            try:
                return _call_with_timeout(
                    self.source.read, self.config.read_timeout_s, self.source.name
                )
            except DeviceTimeout as exc:
                # The read is stuck in the driver: never touch that capture again.
                self._broken = f"{exc} (the device stopped answering; close and reopen the head)"
                raise

    def frame_from_pair(
        self, left_bgr: np.ndarray, right_bgr: np.ndarray, stamp_s: float = 0.0
    ) -> RgbdFrame:
        """Rectify and match one raw pair.

        Args:
            left_bgr: (H, W, 3) uint8 left image, BGR, calibrated size.
            right_bgr: (H, W, 3) uint8 right image, BGR.
            stamp_s: capture time, seconds.

        Returns:
            The rectified left image (RGB), its depth (float32 m, 0 invalid) and intrinsics.
        """
        left_r, right_r = self.rectifier.rectify(left_bgr, right_bgr)
        depth = self.matcher.depth(
            left_r, right_r, float(self.rectifier.K[0, 0]), self.rectifier.baseline_m
        )
        rgb = np.ascontiguousarray(cv2.cvtColor(left_r, cv2.COLOR_BGR2RGB))
        return RgbdFrame(
            rgb=rgb,
            depth=depth,
            K=self.rectifier.K.copy(),
            T_world_cam=self.rectifier.T_world_cam.copy(),
            stamp_s=stamp_s,
            frame_id=self.source.name,
        )

    def capture(self) -> RgbdFrame:
        """Read, rectify and match one pair (see :meth:`frame_from_pair`).

        Raises:
            bus.errors.DeviceError: the device is missing, ended, or stopped answering.
            bus.errors.ConfigError: the images do not match the calibration's size.
        """
        left, right = self.read_pair()
        return self.frame_from_pair(left, right, stamp_s=time.time())

    def look_at(self, target_world: np.ndarray) -> None:
        """A stereo head is fixed: the view does not change (the target is checked, then
        logged)."""
        target = look_at_target(target_world)
        log.debug("%s: fixed head, look_at(%s) ignored", self.source.name, target.tolist())


def open_stereo_head(
    calibration_path: str | os.PathLike[str],
    left: str | int,
    right: str | int | None = None,
    *,
    side_by_side: bool = False,
    config: StereoConfig | None = None,
) -> StereoHead:
    """Build and open a stereo head (the ``serve head --driver stereo`` factory).

    Args:
        calibration_path: OpenCV stereo calibration YAML/XML (see :mod:`hw.calibration`).
        left: left camera index, video, URL or image-sequence pattern.
        right: right stream (``None`` with ``side_by_side``).
        side_by_side: ``left`` is one stream with both images side by side.
        config: matching and timeout settings.

    Raises:
        bus.errors.ConfigError: the calibration file is missing or wrong.
        bus.errors.DeviceError: a camera or file cannot be opened in time.
    """
    cfg = config or StereoConfig()
    calib = load_stereo_calibration(calibration_path)
    source = VideoCaptureSource(left, right, side_by_side=side_by_side, loop=cfg.loop)
    return StereoHead(calib, source, cfg).open()
