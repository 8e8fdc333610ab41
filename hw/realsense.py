"""Intel RealSense head: colour and depth aligned to colour, through ``pyrealsense2``.

Install the optional extra: ``pip install 'interseg[realsense]'``. The SDK is imported only when
a head is opened, so the rest of interseg works without it. Frames carry the colour camera's
pinhole intrinsics; its (small) lens distortion is not applied.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from types import ModuleType, TracebackType
from typing import Any

import numpy as np

from bus.errors import ConfigError, DeviceError
from bus.messages import RgbdFrame
from hw.interfaces import look_at_target

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RealSenseConfig:
    """Stream settings of a RealSense head.

    Attributes:
        serial: the camera's serial number; empty = the first camera found.
        width: colour and depth width, pixels.
        height: colour and depth height, pixels.
        fps: frame rate, Hz.
        timeout_s: longest wait for a frame, seconds.
        max_depth_m: depths beyond this are marked invalid (0), metres.
        T_world_cam: (4, 4) float64 pose of the colour camera in the world.
    """

    serial: str = ""
    width: int = 640
    height: int = 480
    fps: int = 30
    timeout_s: float = 5.0
    max_depth_m: float = 4.0
    T_world_cam: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0 or self.fps <= 0:
            raise ConfigError(
                f"realsense: width, height and fps must be > 0, got {self.width}x{self.height}"
                f"@{self.fps}"
            )
        if not self.timeout_s > 0:
            raise ConfigError(f"realsense: timeout_s must be > 0, got {self.timeout_s}")
        if np.asarray(self.T_world_cam).shape != (4, 4):
            raise ConfigError("realsense: T_world_cam must be (4, 4)")


class RealSenseHead:
    """A RealSense camera as a fixed :class:`hw.interfaces.Head`.

    Args:
        rs: the ``pyrealsense2`` module (or a stand-in with the same API).
        config: stream settings.
    """

    def __init__(self, rs: ModuleType | Any, config: RealSenseConfig) -> None:
        self._rs = rs
        self.config = config
        self.name = f"realsense[{config.serial or 'first'}]"
        self._pipeline: Any = None
        self._align: Any = None
        self._depth_scale = 0.001

    def open(self) -> RealSenseHead:
        """Find the camera and start colour + depth streaming.

        Raises:
            bus.errors.DeviceError: no camera, the wrong serial, or the streams cannot start.
        """
        if self._pipeline is not None:
            return self
        rs, cfg = self._rs, self.config
        devices = list(rs.context().query_devices())
        if not devices:
            raise DeviceError(f"{self.name}: no RealSense camera connected")
        serials = [str(d.get_info(rs.camera_info.serial_number)) for d in devices]
        if cfg.serial and cfg.serial not in serials:
            raise DeviceError(
                f"{self.name}: no camera with serial {cfg.serial}; connected: {', '.join(serials)}"
            )
        pipeline = rs.pipeline()
        rs_cfg = rs.config()
        if cfg.serial:
            rs_cfg.enable_device(cfg.serial)
        rs_cfg.enable_stream(rs.stream.depth, cfg.width, cfg.height, rs.format.z16, cfg.fps)
        rs_cfg.enable_stream(rs.stream.color, cfg.width, cfg.height, rs.format.bgr8, cfg.fps)
        try:
            profile = pipeline.start(rs_cfg)
            self._depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        except RuntimeError as exc:
            raise DeviceError(
                f"{self.name}: cannot start {cfg.width}x{cfg.height}@{cfg.fps} colour + depth "
                f"({exc})"
            ) from exc
        self._pipeline = pipeline
        self._align = rs.align(rs.stream.color)
        log.info("%s: streaming, depth scale %g m", self.name, self._depth_scale)
        return self

    def __enter__(self) -> RealSenseHead:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Stop streaming."""
        if self._pipeline is not None:
            try:
                self._pipeline.stop()
            except RuntimeError as exc:
                log.warning("%s: stop: %s", self.name, exc)
            self._pipeline = None

    def capture(self) -> RgbdFrame:
        """One colour frame with depth aligned to it.

        Returns:
            rgb (H, W, 3) uint8, depth (H, W) float32 metres (0 invalid), K of the colour camera.

        Raises:
            bus.errors.DeviceError: not open, or no frame within ``timeout_s``.
        """
        if self._pipeline is None:
            raise DeviceError(f"{self.name}: not open")
        try:
            frames = self._pipeline.wait_for_frames(int(self.config.timeout_s * 1000))
        except RuntimeError as exc:
            raise DeviceError(
                f"{self.name}: no frame within {self.config.timeout_s:g} s ({exc})"
            ) from exc
        aligned = self._align.process(frames)
        color = aligned.get_color_frame()
        depth = aligned.get_depth_frame()
        if not color or not depth:
            raise DeviceError(f"{self.name}: incomplete frame set (colour or depth missing)")
        intr = color.profile.as_video_stream_profile().get_intrinsics()
        K = np.array([[intr.fx, 0.0, intr.ppx], [0.0, intr.fy, intr.ppy], [0.0, 0.0, 1.0]])
        bgr = np.asanyarray(color.get_data())
        rgb = np.ascontiguousarray(bgr[..., ::-1], dtype=np.uint8)
        depth_m = np.asanyarray(depth.get_data()).astype(np.float32) * np.float32(self._depth_scale)
        depth_m[depth_m > self.config.max_depth_m] = 0.0
        stamp_ms = float(color.get_timestamp())
        return RgbdFrame(
            rgb=rgb,
            depth=depth_m,
            K=K,
            T_world_cam=np.asarray(self.config.T_world_cam, dtype=np.float64).copy(),
            stamp_s=stamp_ms / 1000.0 if stamp_ms > 0 else time.time(),
            frame_id=self.name,
        )

    def look_at(self, target_world: np.ndarray) -> None:
        """A RealSense head is fixed: the view does not change (the target is checked, then
        logged)."""
        target = look_at_target(target_world)
        log.debug("%s: fixed head, look_at(%s) ignored", self.name, target.tolist())


def open_realsense(
    serial: str = "",
    *,
    width: int = 640,
    height: int = 480,
    fps: int = 30,
    timeout_s: float = 5.0,
    T_world_cam: np.ndarray | None = None,
) -> RealSenseHead:
    """Open a RealSense camera (the ``serve head --driver realsense`` factory).

    Raises:
        bus.errors.DeviceError: pyrealsense2 is not installed, or no usable camera.
    """
    cfg = RealSenseConfig(
        serial=serial,
        width=width,
        height=height,
        fps=fps,
        timeout_s=timeout_s,
        T_world_cam=np.eye(4) if T_world_cam is None else T_world_cam,
    )
    try:
        import pyrealsense2 as rs
    except ImportError as exc:
        raise DeviceError(
            "realsense: the pyrealsense2 package is not installed "
            "(pip install 'interseg[realsense]')"
        ) from exc
    return RealSenseHead(rs, cfg).open()
