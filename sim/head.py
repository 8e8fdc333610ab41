"""The twin's head camera (:class:`TwinHead`): intrinsics from the field of view, the camera
pose, rendered RGB-D frames with instance labels and stereo pairs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p
from pybullet_utils import bullet_client

from bus.errors import InputError
from bus.messages import (
    RgbdFrame,
)
from hw.interfaces import look_at_target
from sim.scene import CameraSpec
from sim.scene_file import check_camera, look_at_problem
from sim.stereo import SgbmConfig, sgbm_depth
from sim.twin_config import DepthSource

if TYPE_CHECKING:
    from sim.twin import Twin


@dataclass(frozen=True)
class StereoCapture:
    """One rectified stereo pair from the twin's head.

    Attributes:
        left_rgb: (H, W, 3) uint8 left (reference) image.
        right_rgb: (H, W, 3) uint8 right image, camera at +baseline along left camera x.
        K: (3, 3) float64 intrinsics of both cameras.
        baseline_m: distance between the optical centres, metres.
        T_world_left: (4, 4) float64 pose of the left camera (x right, y down, z forward).
        depth_true: (H, W) float32 rendered depth of the left camera, metres (ground truth).
        labels: (H, W) int32 instance labels of the left camera.
        stamp_s: simulation time, seconds.
    """

    left_rgb: np.ndarray
    right_rgb: np.ndarray
    K: np.ndarray
    baseline_m: float
    T_world_left: np.ndarray
    depth_true: np.ndarray
    labels: np.ndarray
    stamp_s: float


def intrinsics_from_fov(width: int, height: int, fov_deg: float) -> np.ndarray:
    """Pinhole intrinsics of an OpenGL camera with vertical field of view ``fov_deg``.

    Pixel centres are at integer coordinates, so ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2``.

    Returns:
        (3, 3) float64 K.
    """
    f = (height / 2.0) / math.tan(math.radians(fov_deg) / 2.0)
    return np.array(
        [[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]],
        dtype=np.float64,
    )


def camera_pose(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """T_world_cam of a camera at ``eye`` looking at ``target`` with world z up.

    Camera frame: x right, y down, z forward.

    Returns:
        (4, 4) float64 pose.
    """
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:  # looking straight down or up
        x = np.array([1.0, 0.0, 0.0]) if z[2] < 0 else np.array([-1.0, 0.0, 0.0])
        x = x - z * float(x @ z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


class TwinHead:
    """The head camera of the twin (a :class:`hw.interfaces.Head`)."""

    def __init__(self, twin: Twin) -> None:
        self._twin = twin
        self.spec = CameraSpec()
        self.eye = np.asarray(self.spec.position, float)
        self.target = np.asarray(self.spec.target, float)

    def set_camera(self, spec: CameraSpec) -> None:
        """Use the camera of a scene (position, target, field of view, size).

        Raises:
            ConfigError: the camera is out of bounds (:func:`sim.scene.check_camera`); the
                camera is unchanged.
        """
        check_camera(spec, "set_camera")
        self.spec = spec
        self.eye = np.asarray(spec.position, float)
        self.target = np.asarray(spec.target, float)

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float64 intrinsics."""
        return intrinsics_from_fov(self.spec.width, self.spec.height, self.spec.fov_deg)

    @property
    def T_world_cam(self) -> np.ndarray:
        """(4, 4) float64 camera pose (x right, y down, z forward)."""
        return camera_pose(self.eye, self.target)

    def look_at(self, target_world: np.ndarray) -> None:
        """Point the camera at ``target_world`` (3,) metres, world frame; it stays in place.

        Raises:
            InputError: the target is not finite, far from the table
                (:data:`sim.scene.CAMERA_MAX_DISTANCE_M`) or at the camera; the camera is
                unchanged.
        """
        t = look_at_target(target_world)
        problem = look_at_problem(self.eye, t)
        if problem:
            raise InputError(f"look_at target_world: {problem}")
        self.target = t

    def _render(
        self, c: bullet_client.BulletClient, T_world_cam: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cfg = self._twin.config
        w, h = self.spec.width, self.spec.height
        eye = T_world_cam[:3, 3]
        target = eye + T_world_cam[:3, 2]
        up = -T_world_cam[:3, 1]
        view = c.computeViewMatrix(eye.tolist(), target.tolist(), up.tolist())
        proj = c.computeProjectionMatrixFOV(self.spec.fov_deg, w / h, cfg.near_m, cfg.far_m)
        renderer = p.ER_BULLET_HARDWARE_OPENGL if self._twin.uses_opengl else p.ER_TINY_RENDERER
        _, _, rgba, zbuf, seg = c.getCameraImage(w, h, view, proj, renderer=renderer)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()
        z = np.asarray(zbuf, dtype=np.float64).reshape(h, w)
        near, far = cfg.near_m, cfg.far_m
        depth = (far * near / (far - (far - near) * z)).astype(np.float32)
        seg_ids = np.asarray(seg, dtype=np.int64).reshape(h, w)
        background = seg_ids < 0
        depth[background | (z >= 1.0)] = 0.0
        # body id -> instance label (1..n for scene objects, 0 for table, floor, robot)
        objects = self._twin.objects
        lut = np.zeros(max([*objects, 0]) + 2, dtype=np.int32)
        lut[np.asarray(objects, dtype=np.int64)] = np.arange(1, len(objects) + 1, dtype=np.int32)
        body_ids = np.where(background, -1, seg_ids & ((1 << 24) - 1))
        body_ids = np.where(body_ids < len(lut), body_ids, -1)
        labels = lut[body_ids]  # index -1 hits the trailing 0
        return rgb, depth, labels

    def capture(self) -> RgbdFrame:
        """One RGB-D frame with ground-truth instance labels.

        Returns:
            RgbdFrame: rgb (H, W, 3) uint8; depth (H, W) float32 metres along the optical
            axis (0 = nothing seen; SGBM depth when the twin's depth source is stereo);
            labels (H, W) int32, 1..n = scene objects, 0 elsewhere; ``T_world_cam`` camera to
            world; ``stamp_s`` simulation time.
        """
        twin = self._twin
        if twin.config.depth_source == DepthSource.STEREO:
            pair = self.capture_stereo()
            fx = float(pair.K[0, 0])
            depth = sgbm_depth(pair.left_rgb, pair.right_rgb, fx, pair.baseline_m, SgbmConfig())
            twin._last_labels = pair.labels
            return RgbdFrame(
                rgb=pair.left_rgb,
                depth=depth,
                K=pair.K,
                T_world_cam=pair.T_world_left,
                stamp_s=pair.stamp_s,
                labels=pair.labels,
                frame_id="twin/stereo",
            )
        T = self.T_world_cam
        with twin.locked() as c:
            stamp = twin.sim_time_s
            rgb, depth, labels = self._render(c, T)
        twin._last_labels = labels
        return RgbdFrame(
            rgb=rgb,
            depth=depth,
            K=self.K,
            T_world_cam=T,
            stamp_s=stamp,
            labels=labels,
            frame_id="twin",
        )

    def capture_stereo(self) -> StereoCapture:
        """A rectified stereo pair: left = the head camera, right = +baseline along its x."""
        twin = self._twin
        T_left = self.T_world_cam
        T_right = T_left.copy()
        T_right[:3, 3] = T_left[:3, 3] + twin.config.stereo_baseline_m * T_left[:3, 0]
        with twin.locked() as c:
            stamp = twin.sim_time_s
            left, depth, labels = self._render(c, T_left)
            right, _, _ = self._render(c, T_right)
        return StereoCapture(
            left_rgb=left,
            right_rgb=right,
            K=self.K,
            baseline_m=twin.config.stereo_baseline_m,
            T_world_left=T_left,
            depth_true=depth,
            labels=labels,
            stamp_s=stamp,
        )
