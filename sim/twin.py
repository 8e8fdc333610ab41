"""The pybullet twin: a table, objects from a scene, a Franka Panda and a head camera.

World frame: z up, metres, origin on the floor. The table top is at
``TwinConfig.table_top_z_m`` (0.62 m), spanning x ∈ [-0.25, 1.1], y ∈ [-0.7, 0.7]; the Panda
stands on it at its near edge, base at ``ARM_BASE_XY`` = (-0.05, 0), facing +x, below the
default head camera (0, -0.1, 1.25), so that, folded at ``HOME_Q``, no part of it is in
view. The head camera (scene ``camera``) sits above and behind the arm, looking down at the
table.

The twin owns one ``BulletClient(p.DIRECT)`` (``p.GUI`` behind ``gui=True``) and steps it at
240 Hz in its own thread; every pybullet call holds one lock. Sub-devices implement the
:mod:`hw.interfaces` protocols: ``twin.head`` (:class:`~hw.interfaces.Head`), ``twin.arm``
(:class:`~hw.interfaces.Arm`) and ``twin.ft`` (:class:`~hw.interfaces.ForceTorque`).

Pacing: while the arm moves, physics runs as fast as it can (``speed_factor=None``) or at a
multiple of real time; while the arm is idle it runs at ``idle_speed_factor`` × real time
(1× by default, so an idle twin does not burn a core). :meth:`Twin.run_for` advances the
simulation unthrottled, e.g. to let objects come to rest.
"""

from __future__ import annotations

import logging
import math
import tempfile
import threading
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils import bullet_client
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation, Slerp

from bus.errors import ConfigError, DeviceError, InputError
from bus.messages import (
    ArmState,
    CartesianMove,
    GroundTruth,
    MoveOutcome,
    MoveStatus,
    ObjectPose,
    RgbdFrame,
    Wrench,
)
from hw.interfaces import look_at_target
from sim.scene import (
    PALETTE,
    TABLE_TOP_XY_M,
    TABLE_TOP_Z_M,
    CameraSpec,
    ObjectSpec,
    Scene,
    c_stdout_silenced,
    check_camera,
    default_models_dir,
    look_at_problem,
    validate_scene,
)
from sim.stereo import SgbmConfig, sgbm_depth

log = logging.getLogger(__name__)

#: Approximate real masses of the YCB models, kg (from the YCB set).
YCB_MASSES_KG: dict[str, float] = {
    "003_cracker_box": 0.41,
    "004_sugar_box": 0.51,
    "005_tomato_soup_can": 0.35,
    "006_mustard_bottle": 0.60,
    "010_potted_meat_can": 0.37,
    "011_banana": 0.07,
    "013_apple": 0.07,
    "014_lemon": 0.03,
    "017_orange": 0.05,
    "024_bowl": 0.15,
    "025_mug": 0.12,
    "026_sponge": 0.006,
    "036_wood_block": 0.73,
    "037_scissors": 0.08,
    "056_tennis_ball": 0.06,
    "061_foam_brick": 0.03,
    "062_dice": 0.005,
    "077_rubiks_cube": 0.09,
}

# Panda model (pybullet_data franka_panda/panda.urdf).
ARM_JOINTS = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS = (9, 10)
FT_JOINT = 7  # panda_joint8: the fixed joint between link 7 and the flange/hand
EE_LINK = 11  # panda_grasptarget: between the finger tips
ARM_MAX_TORQUE_NM = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
ARM_MAX_SPEED_RADPS = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
#: Home joint angles: arm folded up behind its base, out of the head camera's view.
HOME_Q = (0.0, -1.4, 0.0, -2.4, 0.0, 1.5, 0.785)
#: Where the Panda stands on the table top (x, y), metres: right below the default camera.
ARM_BASE_XY = (-0.05, 0.0)
#: How far the closed finger tips reach below the end-effector point, metres.
FINGER_TIP_BELOW_EE_M = 0.011
#: Height of the hand's underside above the end-effector point, metres (pointing down).
PALM_ABOVE_EE_M = 0.035
#: A Cartesian move's samples must be reached by IK within this (metres, radians).
IK_TOLERANCE = (0.005, 0.05)
#: Gripper pointing down (tool z along world -z), quaternion x, y, z, w.
DOWN_XYZW = tuple(float(v) for v in Rotation.from_euler("xyz", [math.pi, 0.0, 0.0]).as_quat())


class Renderer(str, Enum):
    """Which pybullet renderer draws the head's images."""

    TINY = "tiny"  # pybullet's CPU rasteriser: works everywhere, same images everywhere
    EGL = "egl"  # OpenGL through EGL (a GPU or Mesa llvmpipe); faster on big meshes


class DepthSource(str, Enum):
    """Where the head's depth comes from."""

    RENDER = "render"  # the renderer's z-buffer, exact
    STEREO = "stereo"  # OpenCV SGBM on a rendered stereo pair, like a real stereo head


@dataclass(frozen=True)
class TwinConfig:
    """Settings of the twin (the scene says what is on the table, this how it is simulated).

    Attributes:
        physics_hz: physics steps per simulated second.
        speed_factor: real-time multiple while the arm moves; ``None`` = as fast as possible.
        idle_speed_factor: real-time multiple while the arm is idle; ``None`` = as fast as
            possible (burns a core); 0 = paused (lockstep: simulated time only passes
            during moves and :meth:`Twin.run_for`, so episodes replay exactly).
        table_top_z_m: height of the table top, metres.
        table_friction: lateral friction of the table top.
        object_friction: lateral friction of the objects.
        default_density_kg_m3: density for models without a known mass, kg/m³.
        settle_s: simulated time objects get to come to rest after loading, seconds.
        depth_source: rendered depth or stereo (SGBM) depth for ``head.capture()``.
        renderer: the tiny CPU renderer, or EGL (falls back to tiny, with a warning, when
            the EGL plugin does not load). The GUI always renders with OpenGL.
        stereo_baseline_m: baseline of the stereo pair, metres.
        near_m: near clipping plane of the camera, metres.
        far_m: far clipping plane of the camera, metres.
        max_speed_mps: Cartesian speed limit of the arm, m/s.
        acceleration_mps2: Cartesian acceleration of the speed profile, m/s².
        models_dir: YCB models folder for ``ycb:`` references (``None``: default).
        pad_stiffness_N_per_m: contact stiffness of the hand and finger pads, N/m (a stiff
            contact makes the force jump by tens of newtons per step; real pads and a
            compliant controller give a few N/mm).
        pad_damping_Ns_per_m: contact damping of the hand and finger pads, N·s/m.
        ik_finish: when pybullet's IK stalls outside ``IK_TOLERANCE`` of a reachable pose,
            finish it by damped least squares (off: such a move fails, 'IK misses … by 0.6 cm');
            a move whose every sample pybullet reaches follows the same joint path either way.
    """

    physics_hz: float = 240.0
    speed_factor: float | None = None
    idle_speed_factor: float | None = 1.0
    table_top_z_m: float = TABLE_TOP_Z_M
    table_friction: float = 0.4
    object_friction: float = 0.4
    default_density_kg_m3: float = 400.0
    settle_s: float = 0.4
    depth_source: DepthSource = DepthSource.RENDER
    renderer: Renderer = Renderer.TINY
    stereo_baseline_m: float = 0.075
    near_m: float = 0.05
    far_m: float = 5.0
    max_speed_mps: float = 0.5
    acceleration_mps2: float = 0.5
    models_dir: str | None = None
    pad_stiffness_N_per_m: float = 4000.0
    pad_damping_Ns_per_m: float = 80.0
    ik_finish: bool = True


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


def _pose_matrix(pos: Any, xyzw: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.asarray(xyzw, float)).as_matrix()
    T[:3, 3] = np.asarray(pos, float)
    return T


def _mesh_volume_m3(path: Path, scale: np.ndarray) -> float:
    """Sum of the convex-hull volumes of the parts (``o`` groups) of an OBJ mesh."""
    vertices: list[list[float]] = []
    parts: list[set[int]] = [set()]
    with path.open(encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith("v "):
                vertices.append([float(v) for v in line.split()[1:4]])
            elif line.startswith("o ") and parts[-1]:
                parts.append(set())
            elif line.startswith("f "):
                for tok in line.split()[1:]:
                    idx = int(tok.split("/")[0])
                    parts[-1].add(idx - 1 if idx > 0 else len(vertices) + idx)
    pts = np.asarray(vertices) * scale
    total = 0.0
    for part in parts:
        if len(part) >= 4:
            try:
                total += float(ConvexHull(pts[sorted(part)]).volume)
            except Exception:
                continue
    return total


def _has_placeholder_inertial(urdf: Path) -> bool:
    """True when the URDF's first link has the 1 kg / unit-inertia placeholder of exporters."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError):
        return False
    inertial = root.find("link/inertial")
    if inertial is None:
        return False
    mass, inertia = inertial.find("mass"), inertial.find("inertia")
    try:
        m = float(mass.get("value", "nan")) if mass is not None else math.nan
        ixx = float(inertia.get("ixx", "nan")) if inertia is not None else math.nan
    except ValueError:
        return False
    return m == 1.0 and ixx == 1.0


def _is_untextured(urdf: Path) -> bool:
    """True when the model's visual mesh names a texture image that does not exist."""
    try:
        text = urdf.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    import re

    for mesh in re.findall(r'<mesh\s+filename="([^"]+\.obj)"', text):
        mtl = (urdf.parent / mesh).with_suffix(".mtl")
        if not mtl.is_file():
            continue
        for line in mtl.read_text(encoding="utf-8", errors="replace").splitlines():
            parts = line.split()
            if parts and parts[0] == "map_Kd" and len(parts) > 1:
                return not (mtl.parent / parts[-1]).is_file()
    return False


# The longest one move may take, seconds: a push stage takes a few; longer holds the arm.
MAX_MOVE_S = 120.0


def _trapezoid_times(cum: np.ndarray, speed: float, accel: float) -> np.ndarray:
    """Time (s) at which a trapezoidal profile (speed m/s, accel m/s^2) reaches each arc length."""
    length = float(cum[-1])
    t_acc = speed / accel
    if speed * t_acc >= length:  # triangular: never reaches the cruise speed
        t_acc = math.sqrt(length / accel)
        v_peak = accel * t_acc
        total = 2 * t_acc
    else:
        v_peak = speed
        total = 2 * t_acc + (length - speed * t_acc) / speed
    s_acc = 0.5 * v_peak * t_acc
    s = np.clip(cum, 0.0, length)
    t: np.ndarray = np.where(
        s < s_acc,
        np.sqrt(2.0 * s * t_acc / v_peak),
        np.where(
            s > length - s_acc,
            total - np.sqrt(np.maximum(2.0 * (length - s) * t_acc / v_peak, 0.0)),
            t_acc + (s - s_acc) / v_peak,
        ),
    )
    return t


@dataclass
class _Motion:
    """An arm move being executed by the physics thread."""

    q_targets: np.ndarray  # (M, 7) joint targets, one per physics step
    waypoint_steps: list[int]  # step index at which each waypoint is reached
    guarded: bool
    force_limit_N: float
    baseline_N: np.ndarray
    step: int = 0
    settle_steps: int = 0
    peak_force_N: float = 0.0
    done: threading.Event = field(default_factory=threading.Event)
    outcome: MoveOutcome | None = None
    stop_requested: bool = False


class _Kinematics:
    """IK and FK on a private copy of the Panda in its own DIRECT client (never rendered).

    IK is pybullet's null-space IK, finished by damped least squares when that stalls outside
    ``IK_TOLERANCE`` and ``finish`` is set."""

    def __init__(self, base_pos: tuple[float, float, float], finish: bool = False) -> None:
        self.finish = finish
        with c_stdout_silenced():
            self.client = bullet_client.BulletClient(p.DIRECT)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.robot = self.client.loadURDF("franka_panda/panda.urdf", base_pos, useFixedBase=True)
        n = self.client.getNumJoints(self.robot)
        self.movable = [
            j for j in range(n) if self.client.getJointInfo(self.robot, j)[2] != p.JOINT_FIXED
        ]
        info = [self.client.getJointInfo(self.robot, j) for j in self.movable]
        self.lower = [float(i[8]) for i in info]
        self.upper = [float(i[9]) for i in info]
        self.ranges = [u - lo for lo, u in zip(self.lower, self.upper, strict=True)]

    def close(self) -> None:
        self.client.disconnect()

    def _set(self, q: np.ndarray) -> None:
        for j, v in zip(ARM_JOINTS, q, strict=True):
            self.client.resetJointState(self.robot, j, float(v))
        for j in FINGER_JOINTS:
            self.client.resetJointState(self.robot, j, 0.0)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """(4, 4) world pose of the end-effector point for arm joints ``q`` (7,)."""
        self._set(q)
        st = self.client.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True)
        return _pose_matrix(st[4], st[5])

    def ik(
        self, pos: np.ndarray, xyzw: np.ndarray, seed_q: np.ndarray
    ) -> tuple[np.ndarray, float, float]:
        """Joint angles (7,) reaching ``pos``/``xyzw``; position (m) and angle (rad) errors."""
        q = np.asarray(seed_q, float)
        rest = [*list(q), 0.0, 0.0]
        target = Rotation.from_quat(xyzw)
        pos_l, quat_l = [float(v) for v in pos], [float(v) for v in xyzw]
        pos_err = rot_err = math.inf
        for _ in range(4):  # pybullet's IK starts from the current state: refine from the last
            self._set(q)
            sol = self.client.calculateInverseKinematics(
                self.robot,
                EE_LINK,
                pos_l,
                quat_l,
                lowerLimits=self.lower,
                upperLimits=self.upper,
                jointRanges=self.ranges,
                restPoses=rest,
                maxNumIterations=50,
                residualThreshold=1e-5,
            )
            q = np.clip(np.asarray(sol[:7], float), self.lower[:7], self.upper[:7])
            pos_err, rot_err = self._errors(q, pos, target)
            if pos_err < 5e-4 and rot_err < 5e-3:
                break
        if not self.finish or (pos_err <= IK_TOLERANCE[0] and rot_err <= IK_TOLERANCE[1]):
            return q, pos_err, rot_err
        # pybullet's null-space IK can stall short of a reachable pose (0.5-1 cm off): finish
        # with damped least squares (only then, so that every move that passed before follows
        # the same joint path).
        best = (q, pos_err, rot_err)
        T = self.fk(q)
        for _ in range(30):
            e = np.r_[pos - T[:3, 3], (target * Rotation.from_matrix(T[:3, :3]).inv()).as_rotvec()]
            zeros = [0.0] * len(self.movable)
            full = [*(float(v) for v in q), 0.0, 0.0]
            lin, ang = self.client.calculateJacobian(
                self.robot, EE_LINK, [0, 0, 0], full, zeros, zeros
            )
            J = np.vstack([np.asarray(lin)[:, :7], np.asarray(ang)[:, :7]])
            step = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), e)
            q = np.clip(q + step, self.lower[:7], self.upper[:7])
            T = self.fk(q)
            pos_err, rot_err = _pose_errors(T, pos, target)
            if pos_err + 0.1 * rot_err < best[1] + 0.1 * best[2]:
                best = (q, pos_err, rot_err)
            if pos_err < 5e-4 and rot_err < 5e-3:
                break
        return best

    def _errors(self, q: np.ndarray, pos: np.ndarray, target: Rotation) -> tuple[float, float]:
        """Position (m) and angle (rad) errors of joints ``q`` (7,) against a pose."""
        return _pose_errors(self.fk(q), pos, target)


def _pose_errors(T: np.ndarray, pos: np.ndarray, target: Rotation) -> tuple[float, float]:
    """Position (m) and angle (rad) errors of pose ``T`` (4, 4) against a position and turn."""
    rot_err = float((Rotation.from_matrix(T[:3, :3]).inv() * target).magnitude())
    return float(np.linalg.norm(T[:3, 3] - pos)), rot_err


class Twin:
    """The pybullet twin of the robot and its table; a context manager.

    Args:
        scene: what to put on the table.
        gui: open pybullet's GUI instead of running headless.
        config: simulation settings.

    Raises:
        ConfigError: a field of the scene is out of bounds (:func:`sim.scene.validate_scene`),
            or a model cannot be found or loaded.
    """

    def __init__(self, scene: Scene, gui: bool = False, config: TwinConfig | None = None) -> None:
        validate_scene(scene)
        self.config = config or TwinConfig()
        self.scene = scene
        self.gui = gui
        self.dt_s = 1.0 / self.config.physics_hz
        self._lock = threading.RLock()
        self._waiters = 0
        self._waiters_lock = threading.Lock()
        self._tick = threading.Condition()
        with c_stdout_silenced():  # pybullet prints its argv on connecting
            self._client = bullet_client.BulletClient(p.GUI if gui else p.DIRECT)
        self._egl_plugin = -1
        if self.config.renderer == Renderer.EGL and not gui:
            self._egl_plugin = self._load_egl()
        self._tmp = tempfile.TemporaryDirectory(prefix="interseg-twin-")
        self._kin = _Kinematics(
            (ARM_BASE_XY[0], ARM_BASE_XY[1], self.config.table_top_z_m), self.config.ik_finish
        )
        self._thread: threading.Thread | None = None
        self._stop_thread = threading.Event()
        self._wake = threading.Event()
        self._sim_time_s = 0.0
        self._fast_until_s = 0.0
        self._motion: _Motion | None = None
        self._ft_raw: deque[np.ndarray] = deque(maxlen=4)
        self._ft_bias = np.zeros(6)
        self._last_labels: np.ndarray | None = None
        self._error: BaseException | None = None
        self.objects: list[int] = []
        self.object_names: list[str] = []
        self.robot = -1
        self.table = -1
        self.head = TwinHead(self)
        self.arm = TwinArm(self)
        self.ft = TwinForceTorque(self)
        self._closed = False
        try:
            with self.locked():
                self._build(scene)
        except BaseException:
            self.close()
            raise

    # ---------------------------------------------------------------- lifecycle

    def __enter__(self) -> Twin:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def start(self) -> None:
        """Start the physics thread (idempotent)."""
        if self._closed:
            raise DeviceError("the twin is closed")
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop_thread.clear()
        self._thread = threading.Thread(target=self._run, name="twin-physics", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the physics thread and disconnect pybullet (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop_thread.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        with self.locked():
            self._finish_motion(MoveStatus.FAILED, "twin closed")
            if self._client is not None:
                try:
                    if self._egl_plugin >= 0:
                        self._client.unloadPlugin(self._egl_plugin)
                    self._client.disconnect()
                except Exception:
                    log.debug("disconnect failed", exc_info=True)
        self._kin.close()
        self._tmp.cleanup()

    def _load_egl(self) -> int:
        import pkgutil

        loader = pkgutil.get_loader("eglRenderer")
        plugin = -1
        if loader is not None:
            with c_stdout_silenced():
                plugin = int(
                    self._client.loadPlugin(loader.get_filename(), "_eglRendererPlugin")  # type: ignore[attr-defined]
                )
        if plugin < 0:
            log.warning("EGL renderer plugin did not load; using the tiny renderer")
        return plugin

    @property
    def uses_opengl(self) -> bool:
        """Whether images come from OpenGL (GUI or EGL) rather than the tiny renderer."""
        return self.gui or self._egl_plugin >= 0

    @contextmanager
    def locked(self) -> Iterator[bullet_client.BulletClient]:
        """Hold the pybullet lock; the physics thread yields to waiting callers."""
        with self._waiters_lock:
            self._waiters += 1
        self._lock.acquire()
        with self._waiters_lock:
            self._waiters -= 1
        try:
            yield self._client
        finally:
            self._lock.release()

    @property
    def sim_time_s(self) -> float:
        """Simulated time since the last reset, seconds."""
        return self._sim_time_s

    @property
    def running(self) -> bool:
        """Whether the physics thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def check_alive(self) -> None:
        """Raise :class:`DeviceError` if the physics thread has died."""
        if self._error is not None:
            raise DeviceError(f"twin physics thread failed: {self._error!r}") from self._error
        if not self.running:
            raise DeviceError(
                "twin physics thread is not running (use the twin as `with Twin(...)`)"
            )

    def run_for(self, duration_s: float, timeout_s: float = 60.0) -> None:
        """Block until ``duration_s`` of simulated time has passed, running unthrottled.

        The time is counted from the end of the physics step in progress: a move ends during
        the step that reached its last target, before that step has advanced the world, so
        a caller returning from the move could otherwise read the clock either side of that
        step's advance and, on a loaded machine, wait one step less (paired lockstep runs
        then drift apart; counted this way they agree to the bit)."""
        self.check_alive()
        with self.locked():
            target = self._sim_time_s + duration_s
            self._fast_until_s = max(self._fast_until_s, target)
        self._wake.set()
        deadline = time.monotonic() + timeout_s
        with self._tick:
            while self._sim_time_s < target - 1e-9:
                self.check_alive()
                if time.monotonic() > deadline:
                    raise DeviceError(f"twin did not advance {duration_s} s in {timeout_s} s")
                self._tick.wait(0.05)

    def reset(self, scene: Scene | None = None) -> None:
        """Reload the scene (``scene`` replaces it when given); the arm goes home.

        A new scene is checked first (:func:`sim.scene.validate_scene`): one out of bounds
        changes nothing, not even a move in progress.

        Raises:
            ConfigError: the new scene is out of bounds (nothing changed) or a model of it
                cannot be loaded (the old scene is rebuilt, as after any failure to build).
        """
        if scene is not None:
            validate_scene(scene)
        with self.locked():
            self._finish_motion(MoveStatus.FAILED, "twin reset")
            old = self.scene
            try:
                self._build(scene or self.scene)
            except Exception:
                self._build(old)
                raise

    # ---------------------------------------------------------------- world building

    def _build(self, scene: Scene) -> None:
        c = self._client
        cfg = self.config
        c.resetSimulation()
        c.setAdditionalSearchPath(pybullet_data.getDataPath())
        c.setGravity(0.0, 0.0, -9.81)
        c.setPhysicsEngineParameter(fixedTimeStep=self.dt_s, numSolverIterations=50)
        if self.gui:
            c.configureDebugVisualizer(p.COV_ENABLE_GUI, 0)
        c.loadURDF("plane.urdf")
        top = cfg.table_top_z_m
        x0, x1, y0, y1 = TABLE_TOP_XY_M  # the top scene objects are checked to stand on
        half = ((x1 - x0) / 2.0, (y1 - y0) / 2.0, 0.02)
        centre = ((x0 + x1) / 2.0, (y0 + y1) / 2.0, top - half[2])
        col = c.createCollisionShape(p.GEOM_BOX, halfExtents=half)
        vis = c.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=(0.72, 0.62, 0.5, 1))
        self.table = c.createMultiBody(0.0, col, vis, centre)
        c.changeDynamics(self.table, -1, lateralFriction=cfg.table_friction, restitution=0.0)
        if cfg.depth_source == DepthSource.STEREO:
            self._texture_table(scene.seed)
        self.robot = c.loadURDF(
            "franka_panda/panda.urdf", (ARM_BASE_XY[0], ARM_BASE_XY[1], top), useFixedBase=True
        )
        for j, q in zip(ARM_JOINTS, HOME_Q, strict=True):
            c.resetJointState(self.robot, j, q)
        for j in FINGER_JOINTS:
            c.resetJointState(self.robot, j, 0.0)
        for link in (8, *FINGER_JOINTS):  # hand and finger pads: compliant, like rubber pads
            c.changeDynamics(
                self.robot,
                link,
                lateralFriction=0.5,
                contactStiffness=cfg.pad_stiffness_N_per_m,
                contactDamping=cfg.pad_damping_Ns_per_m,
            )
        c.enableJointForceTorqueSensor(self.robot, FT_JOINT, True)
        self._hold(np.asarray(HOME_Q))
        self.objects, self.object_names = [], []
        for i, spec in enumerate(scene.objects):
            body = self._load_object(scene, i, spec)
            self.objects.append(body)
            self.object_names.append(Path(spec.urdf.split(":")[-1]).stem)
        self.scene = scene
        self.head.set_camera(scene.camera)
        self._sim_time_s = 0.0
        self._fast_until_s = 0.0
        self._last_labels = None
        self._ft_raw.clear()
        for _ in range(int(cfg.settle_s * cfg.physics_hz)):
            self._step_locked()
        self._ft_bias = self._ft_filtered()

    def _texture_table(self, seed: int) -> None:
        """Give the table a fine random texture (stereo matching needs texture)."""
        import cv2

        rng = np.random.default_rng(seed)
        noise: np.ndarray = rng.normal(0.0, 1.0, (512, 512)).astype(np.float32)
        noise = cv2.GaussianBlur(noise, (0, 0), 1.2)
        noise = (noise - noise.min()) / (np.ptp(noise) + 1e-9)
        base = np.array([184, 158, 128], dtype=np.float32)
        img = np.clip(base[None, None, :] * (0.75 + 0.5 * noise[..., None]), 0, 255)
        path = Path(self._tmp.name) / f"table-{seed}.png"
        cv2.imwrite(str(path), cv2.cvtColor(img.astype(np.uint8), cv2.COLOR_RGB2BGR))
        tex = self._client.loadTexture(str(path))
        self._client.changeVisualShape(self.table, -1, textureUniqueId=tex, rgbaColor=(1, 1, 1, 1))

    def _load_object(self, scene: Scene, i: int, spec: ObjectSpec) -> int:
        c = self._client
        cfg = self.config
        models = Path(cfg.models_dir) if cfg.models_dir else default_models_dir()
        path = scene.resolve_urdf(i, models)
        try:
            with c_stdout_silenced():
                body = int(c.loadURDF(str(path), (0.0, 0.0, 2.0), globalScaling=spec.scale))
        except Exception as exc:  # pybullet raises its own bare `error`
            raise ConfigError(
                f"{scene.source}: objects[{i}].urdf: model {spec.urdf!r} ({path}) failed to "
                f"load in pybullet: {exc}"
            ) from exc
        lo, hi = (np.asarray(v) for v in c.getAABB(body))
        extents = hi - lo
        name = path.stem
        mass = spec.mass_kg
        if mass is None:
            mass = YCB_MASSES_KG.get(name)
        if mass is None:
            urdf_mass = float(c.getDynamicsInfo(body, -1)[0])
            if urdf_mass > 0 and not _has_placeholder_inertial(path):
                mass = urdf_mass * spec.scale**3
            else:
                mass = self._volume_m3(body, extents) * cfg.default_density_kg_m3
        mass = max(float(mass), 1e-3)
        a, b, h = (float(e) for e in extents)
        inertia = (
            mass * (b * b + h * h) / 12,
            mass * (a * a + h * h) / 12,
            mass * (a * a + b * b) / 12,
        )
        c.changeDynamics(
            body,
            -1,
            mass=mass,
            localInertiaDiagonal=inertia,
            lateralFriction=cfg.object_friction,
            spinningFriction=0.002,
            rollingFriction=0.0005,
            restitution=0.0,
        )
        rgba = spec.rgba
        if rgba is None and _is_untextured(path):
            rgba = PALETTE[i % len(PALETTE)]
        if rgba is None and spec.urdf.endswith("cube_small.urdf"):
            rgba = PALETTE[i % len(PALETTE)]
        if rgba is not None:
            for shape in c.getVisualShapeData(body):
                c.changeVisualShape(body, shape[1], rgbaColor=rgba)
        pos, _ = c.getBasePositionAndOrientation(body)
        yaw = Rotation.from_euler("z", math.radians(spec.yaw_deg))
        quat = (
            yaw if spec.tilt_xyzw is None else yaw * Rotation.from_quat(spec.tilt_xyzw)
        ).as_quat()
        # Drop it onto whatever is below: the table, or objects loaded before it (stacks).
        c.resetBasePositionAndOrientation(body, (spec.position[0], spec.position[1], 2.0), quat)
        lo2, hi2 = (np.asarray(v) for v in c.getAABB(body))
        support = cfg.table_top_z_m
        for other in self.objects:
            olo, ohi = (np.asarray(v) for v in c.getAABB(other))
            if np.all(olo[:2] < hi2[:2] - 0.003) and np.all(lo2[:2] + 0.003 < ohi[:2]):
                support = max(support, float(ohi[2]))
        # the lowest point as it lies (a tilt changes it; the yaw alone does not)
        bottom = (pos[2] - lo[2]) if spec.tilt_xyzw is None else (2.0 - lo2[2])
        z = support + bottom + 0.001
        c.resetBasePositionAndOrientation(body, (spec.position[0], spec.position[1], z), quat)
        log.debug("object %d %s mass %.3f kg extents %s", i + 1, name, mass, extents)
        return body

    def _volume_m3(self, body: int, extents: np.ndarray) -> float:
        total = 0.0
        for shape in self._client.getCollisionShapeData(body, -1):
            geom, dims, fname = shape[2], np.asarray(shape[3], float), shape[4]
            if geom == p.GEOM_BOX:
                total += float(np.prod(dims))
            elif geom == p.GEOM_SPHERE:
                total += 4.0 / 3.0 * math.pi * dims[0] ** 3
            elif geom == p.GEOM_MESH and fname:
                mesh = Path(fname.decode() if isinstance(fname, bytes) else fname)
                if mesh.is_file():
                    total += _mesh_volume_m3(mesh, dims)
        if total <= 0:
            total = float(np.prod(extents)) * 0.6
        return total

    # ---------------------------------------------------------------- physics thread

    def _run(self) -> None:
        next_wall = time.perf_counter()
        try:
            while not self._stop_thread.is_set():
                self._wake.clear()
                # (within a nanosecond, as run_for waits: the summed steps round)
                moving = self._motion is not None or (self._sim_time_s < self._fast_until_s - 1e-9)
                factor = self.config.speed_factor if moving else self.config.idle_speed_factor
                if factor == 0.0:  # paused while idle: wait for a move or run_for
                    self._wake.wait(0.05)
                    next_wall = time.perf_counter()
                    continue
                with self._lock:
                    self._step_locked()
                now = time.perf_counter()
                if factor is None:
                    next_wall = now
                else:
                    next_wall += self.dt_s / factor
                    delay = next_wall - now
                    if delay > 0:
                        time.sleep(delay)
                    elif delay < -0.25:  # fell behind (a long render): do not burst
                        next_wall = now
                while self._waiters > 0 and not self._stop_thread.is_set():
                    time.sleep(0.0002)
        except BaseException as exc:
            log.exception("twin physics thread failed")
            self._error = exc
            with self._lock:
                self._finish_motion(MoveStatus.FAILED, f"physics failed: {exc!r}")

    def _step_locked(self) -> None:
        """One physics step with the arm controller; caller holds the lock."""
        motion = self._motion
        if motion is not None:
            self._control(motion)
        self._client.stepSimulation()
        self._sim_time_s += self.dt_s
        self._ft_raw.append(np.asarray(self._client.getJointState(self.robot, FT_JOINT)[2], float))
        if motion is not None and self._motion is motion:
            self._guard(motion)
        with self._tick:
            self._tick.notify_all()

    def _ft_filtered(self) -> np.ndarray:
        """(6,) raw wrench averaged over the last few steps (force N, torque N·m)."""
        if not self._ft_raw:
            return np.zeros(6)
        return np.asarray(np.mean(np.stack(self._ft_raw), axis=0))

    def _q(self) -> np.ndarray:
        states = self._client.getJointStates(self.robot, ARM_JOINTS)
        return np.array([s[0] for s in states], dtype=np.float64)

    def _ee_pose(self) -> np.ndarray:
        st = self._client.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True)
        return _pose_matrix(st[4], st[5])

    def _hold(self, q: np.ndarray) -> None:
        c = self._client
        c.setJointMotorControlArray(
            self.robot,
            ARM_JOINTS,
            p.POSITION_CONTROL,
            targetPositions=[float(v) for v in q],
            forces=ARM_MAX_TORQUE_NM,
            positionGains=[0.3] * 7,
            velocityGains=[1.0] * 7,
        )
        c.setJointMotorControlArray(
            self.robot,
            FINGER_JOINTS,
            p.POSITION_CONTROL,
            targetPositions=[0.0, 0.0],
            forces=[40, 40],
        )

    def _control(self, motion: _Motion) -> None:
        if motion.stop_requested:
            self._hold(self._q())
            self._finish_motion(MoveStatus.STOPPED, "stopped")
            return
        if motion.step < len(motion.q_targets):
            self._hold(motion.q_targets[motion.step])
            motion.step += 1
            return
        # Past the last target: wait for the arm to converge.
        motion.settle_steps += 1
        vel = np.array([s[1] for s in self._client.getJointStates(self.robot, ARM_JOINTS)])
        err = float(np.max(np.abs(self._q() - motion.q_targets[-1])))
        if (err < 2e-3 and float(np.max(np.abs(vel))) < 0.02) or motion.settle_steps > 240:
            self._finish_motion(MoveStatus.REACHED, "")

    def _guard(self, motion: _Motion) -> None:
        force = self._ft_raw[-1][:3] - motion.baseline_N
        mag = float(np.linalg.norm(force))
        motion.peak_force_N = max(motion.peak_force_N, mag)
        # not (mag <= limit): a NaN reading trips the guard too
        if motion.guarded and not mag <= motion.force_limit_N:
            # Stop and back off along the path by ~30 ms of motion to release the contact.
            back = max(0, min(motion.step, len(motion.q_targets)) - 1 - 8)
            self._hold(motion.q_targets[back])
            self._finish_motion(
                MoveStatus.CONTACT, f"contact: |force| {mag:.1f} N > {motion.force_limit_N:.1f} N"
            )

    def _finish_motion(self, status: MoveStatus, reason: str) -> None:
        motion = self._motion
        if motion is None:
            return
        self._motion = None
        done = sum(1 for s in motion.waypoint_steps if motion.step >= s)
        if status == MoveStatus.REACHED:
            done = len(motion.waypoint_steps)
        try:
            T = self._ee_pose()
            wrench = self.ft._wrench_locked()
        except Exception:
            T, wrench = np.eye(4), None
        motion.outcome = MoveOutcome(
            status=status,
            reason=reason,
            wrench=wrench,
            T_world_ee=T,
            waypoints_done=done,
            peak_force_N=motion.peak_force_N,
        )
        motion.done.set()

    # ---------------------------------------------------------------- ground truth

    def ground_truth(self) -> GroundTruth:
        """Object poses (label i+1 = scene object i) and the latest label image."""
        labels = self._last_labels
        if labels is None:
            labels = self.head.capture().labels
        with self.locked() as c:
            objects = []
            for i, body in enumerate(self.objects):
                pos, quat = c.getBasePositionAndOrientation(body)
                objects.append(ObjectPose(i + 1, self.object_names[i], _pose_matrix(pos, quat)))
            return GroundTruth(objects=objects, labels=labels, stamp_s=self._sim_time_s)

    def object_pose(self, label: int) -> np.ndarray:
        """(4, 4) float64 world pose of the object with instance label ``label`` (1…n)."""
        if not 1 <= label <= len(self.objects):
            raise InputError(f"no object with label {label} (have 1..{len(self.objects)})")
        with self.locked() as c:
            pos, quat = c.getBasePositionAndOrientation(self.objects[label - 1])
        return _pose_matrix(pos, quat)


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


class TwinForceTorque:
    """The wrist force-torque sensor of the twin (a :class:`hw.interfaces.ForceTorque`).

    It measures the reaction in the fixed joint between the Panda's last link and its hand
    (pybullet's joint force-torque sensor), averaged over the last 4 physics steps (60 Hz
    bandwidth), in that joint's frame (z along the tool axis; pressing the tool into an
    obstacle reads a positive ``force_N[2]``). A new reading exists every physics step
    (240 Hz of simulated time). The hand's weight is part of the reading: :meth:`bias` zeroes
    it for the current orientation (the twin biases once after loading, arm at home), and
    guarded moves measure against the reading at their start, so keep the orientation fixed
    during a guarded move.
    """

    def __init__(self, twin: Twin) -> None:
        self._twin = twin

    def _wrench_locked(self) -> Wrench:
        twin = self._twin
        w = twin._ft_filtered() - twin._ft_bias
        return Wrench(force_N=w[:3].copy(), torque_Nm=w[3:].copy(), stamp_s=twin.sim_time_s)

    def read(self) -> Wrench:
        """The latest wrench, bias removed (force N, torque N·m, sensor frame)."""
        with self._twin.locked():
            return self._wrench_locked()

    def bias(self) -> None:
        """Take the current reading as zero."""
        with self._twin.locked():
            self._twin._ft_bias = self._twin._ft_filtered()


class TwinArm:
    """The Panda of the twin (a :class:`hw.interfaces.Arm`), fingers closed as a pusher.

    The end-effector point is ``panda_grasptarget``, between the closed finger tips. Pointing
    down, the finger pads span from ``FINGER_TIP_BELOW_EE_M`` (1.1 cm) below it to 5 cm above
    it (2.8 cm × 6 cm across, the 6 cm along the tool y axis); the hand's underside is
    ``PALM_ABOVE_EE_M`` (3.5 cm) above it and 21 cm wide along tool y — so to push an object
    of height h, keep the end-effector point above ``h - 0.035`` m from the table or the
    hand lands on the object. Moves follow straight Cartesian segments through the
    waypoints with a trapezoidal speed profile, via IK every 5 mm; guarded moves stop when
    the wrist force (relative to its value at the start of the move) exceeds the limit.

    Workspace: within 0.85 m of the shoulder, x ≥ -0.3 m, and the end-effector point at least
    1 cm above the table top (guarded moves may aim 3 cm into it, to find contact).
    """

    arm_id_value = "arm0"

    def __init__(self, twin: Twin) -> None:
        self._twin = twin
        self._plan_lock = threading.Lock()  # the kinematics client is not thread-safe
        self._stops = 0  # counts stop() calls: a move planned across one does not start

    @property
    def arm_id(self) -> str:
        """The arm's name on the bus."""
        return self.arm_id_value

    def state(self) -> ArmState:
        """Joint angles (7,) rad, end-effector pose, whether a move runs."""
        twin = self._twin
        with twin.locked():
            return ArmState(
                q=twin._q(),
                T_world_ee=twin._ee_pose(),
                moving=twin._motion is not None,
                arm_id=self.arm_id,
                stamp_s=twin.sim_time_s,
            )

    def _fail(self, reason: str, T: np.ndarray) -> MoveOutcome:
        log.info("move refused: %s", reason)
        return MoveOutcome(status=MoveStatus.FAILED, reason=reason, T_world_ee=T)

    def _check_workspace(self, i: int, pos: np.ndarray, guarded: bool) -> str:
        cfg = self._twin.config
        shoulder = np.array([ARM_BASE_XY[0], ARM_BASE_XY[1], cfg.table_top_z_m + 0.333])
        reach = float(np.linalg.norm(pos - shoulder))
        min_z = cfg.table_top_z_m + (-0.03 if guarded else 0.01)
        if reach > 0.85:
            return (
                f"waypoint {i} {np.round(pos, 3).tolist()} is out of reach ({reach:.2f} m > 0.85 m)"
            )
        if pos[2] < min_z:
            return (
                f"waypoint {i} {np.round(pos, 3).tolist()} is below the workspace "
                f"(z < {min_z:.3f} m)"
            )
        if pos[0] < -0.3 or abs(pos[1]) > 0.8 or pos[2] > cfg.table_top_z_m + 1.0:
            return f"waypoint {i} {np.round(pos, 3).tolist()} is outside the workspace box"
        return ""

    def _plan(
        self, request: CartesianMove, q0: np.ndarray, T0: np.ndarray
    ) -> tuple[np.ndarray, list[int]] | str:
        """Per-step joint targets (M, 7) and waypoint step indices, or a failure reason."""
        twin = self._twin
        cfg = twin.config
        speed = min(float(request.speed_mps), cfg.max_speed_mps)
        pts = np.vstack([T0[:3, 3], request.waypoints_world])
        if request.orientations_xyzw is not None:
            quats = np.asarray(request.orientations_xyzw, float)
            norms = np.linalg.norm(quats, axis=1, keepdims=True)
            if np.any(norms < 1e-6):
                return "orientations_xyzw holds a zero quaternion"
            quats = quats / norms
        else:
            quats = np.tile(np.asarray(DOWN_XYZW), (len(request.waypoints_world), 1))
        rots = Rotation.from_quat(np.vstack([Rotation.from_matrix(T0[:3, :3]).as_quat(), quats]))
        for i, pos in enumerate(request.waypoints_world):
            why = self._check_workspace(i, pos, request.guarded)
            if why:
                return why
        # Dense samples every <= 5 mm (and <= 3 deg) along each segment.
        seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        samples_pos, samples_rot, seg_of = [pts[0]], [rots[0].as_quat()], [0]
        cum = [0.0]
        for k in range(len(seg_len)):
            ang = float((rots[k].inv() * rots[k + 1]).magnitude())
            n = max(1, math.ceil(max(seg_len[k] / 0.005, ang / math.radians(3.0))))
            slerp = Slerp(
                [0.0, 1.0], Rotation.from_quat([rots[k].as_quat(), rots[k + 1].as_quat()])
            )
            for j in range(1, n + 1):
                u = j / n
                samples_pos.append(pts[k] + u * (pts[k + 1] - pts[k]))
                samples_rot.append(slerp([u]).as_quat()[0])
                seg_of.append(k)
                cum.append(cum[-1] + seg_len[k] / n + 0.02 * ang / n)
        q_samples = [q0]
        q = q0
        for s in range(1, len(samples_pos)):
            if cum[s] - cum[s - 1] < 1e-9:  # a repeated waypoint: stay
                q_samples.append(q)
                continue
            q_new, pos_err, rot_err = twin._kin.ik(samples_pos[s], samples_rot[s], q)
            if pos_err > IK_TOLERANCE[0] or rot_err > IK_TOLERANCE[1]:
                return (
                    f"waypoint {seg_of[s]} unreachable: IK misses "
                    f"{np.round(samples_pos[s], 3).tolist()} by {pos_err * 100:.1f} cm / "
                    f"{math.degrees(rot_err):.1f} deg"
                )
            if float(np.max(np.abs(q_new - q))) > 0.35:
                return f"waypoint {seg_of[s]}: IK jumps between configurations near it"
            q_samples.append(q_new)
            q = q_new
        qs = np.asarray(q_samples)
        cum_arr = np.asarray(cum)
        # Trapezoidal profile over the path length, slowed locally where a joint would pass
        # half its rated speed (a wrist turning over a short stretch slows that stretch only).
        length = float(cum_arr[-1])
        if length < 1e-6:
            return qs[-1:].copy(), [1] * len(request.waypoints_world)
        t_path = _trapezoid_times(cum_arr, speed, cfg.acceleration_mps2)
        dq_t = np.max(np.abs(np.diff(qs, axis=0)) / (0.5 * np.asarray(ARM_MAX_SPEED_RADPS)), axis=1)
        t_cum = np.concatenate([[0.0], np.cumsum(np.maximum(np.diff(t_path), dq_t))])
        total = float(t_cum[-1])
        if total > MAX_MOVE_S:
            return f"the move would take {total:.0f} s (over {MAX_MOVE_S:.0f} s): speed_mps too low"
        n_steps = max(1, math.ceil(total / twin.dt_s))
        t = np.arange(1, n_steps + 1) * (total / n_steps)
        s_path = np.clip(np.interp(t, t_cum, cum_arr), 0.0, length)
        targets = np.stack([np.interp(t, t_cum, qs[:, j]) for j in range(7)], axis=1)
        wp_len = [
            cum_arr[max(i for i, k in enumerate(seg_of) if k == w)] for w in range(len(seg_len))
        ]
        wp_steps = [int(np.searchsorted(s_path, L - 1e-9)) + 1 for L in wp_len]
        return targets, wp_steps

    def move(self, request: CartesianMove) -> MoveOutcome:
        """Execute a Cartesian move (blocking); see the class docstring for the rules."""
        twin = self._twin
        twin.check_alive()
        with twin.locked():
            busy = twin._motion is not None
            q0, T0 = twin._q(), twin._ee_pose()
            stops = self._stops
        if busy:
            return self._fail("another move is in progress", T0)
        with self._plan_lock:
            plan = self._plan(request, q0, T0)
        if isinstance(plan, str):
            return self._fail(plan, T0)
        targets, wp_steps = plan
        motion = _Motion(
            q_targets=targets,
            waypoint_steps=wp_steps,
            guarded=request.guarded,
            force_limit_N=float(request.force_limit_N),
            baseline_N=np.zeros(3),
        )
        with twin.locked():
            if self._stops != stops:  # stopped while it was being planned: never starts
                return MoveOutcome(
                    MoveStatus.STOPPED, "stopped while being planned", T_world_ee=twin._ee_pose()
                )
            if twin._motion is not None:
                return self._fail("another move is in progress", T0)
            motion.baseline_N = twin._ft_filtered()[:3]
            twin._motion = motion
            twin._wake.set()
        return self._wait(motion)

    def _wait(self, motion: _Motion) -> MoveOutcome:
        twin = self._twin
        while not motion.done.wait(0.1):
            if twin._error is not None or not twin.running:
                with twin.locked():
                    twin._finish_motion(MoveStatus.FAILED, "twin physics stopped")
        assert motion.outcome is not None
        return motion.outcome

    def move_joints(self, q_target: np.ndarray, max_speed_radps: float = 0.8) -> MoveOutcome:
        """Move in joint space to ``q_target`` (7,) rad, unguarded, with a speed limit."""
        with self._twin.locked():
            stops = self._stops
        return self._move_joints(q_target, max_speed_radps, stops)

    def _move_joints(self, q_target: np.ndarray, max_speed_radps: float, stops: int) -> MoveOutcome:
        """:meth:`move_joints`, not started when a stop came after ``stops`` was read."""
        twin = self._twin
        twin.check_alive()
        with twin.locked():
            if self._stops != stops:
                return MoveOutcome(MoveStatus.STOPPED, "stopped", T_world_ee=twin._ee_pose())
            if twin._motion is not None:
                return self._fail("another move is in progress", twin._ee_pose())
            q0 = twin._q()
            span = float(np.max(np.abs(np.asarray(q_target) - q0)))
            n = max(1, math.ceil(span / max_speed_radps / twin.dt_s))
            u = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, n + 1)[1:])
            targets = q0[None, :] + u[:, None] * (np.asarray(q_target) - q0)[None, :]
            motion = _Motion(
                q_targets=targets,
                waypoint_steps=[n],
                guarded=False,
                force_limit_N=1e9,
                baseline_N=twin._ft_filtered()[:3],
            )
            twin._motion = motion
            twin._wake.set()
        return self._wait(motion)

    def stop(self) -> None:
        """Stop the current move at the next physics step (it ends ``STOPPED``); a move being
        planned does not start."""
        twin = self._twin
        with twin.locked():
            self._stops += 1
            if twin._motion is not None:
                twin._motion.stop_requested = True

    def home(self) -> MoveOutcome:
        """Lift clear of the table if low, then fold the arm up behind its base (out of view)."""
        twin = self._twin
        with twin.locked():
            stops = self._stops
        T = self.state().T_world_ee
        if T[2, 3] < twin.config.table_top_z_m + 0.15:
            lift = T[:3, 3] + np.array([0.0, 0.0, twin.config.table_top_z_m + 0.2 - T[2, 3]])
            quat = Rotation.from_matrix(T[:3, :3]).as_quat()
            out = self.move(
                CartesianMove(lift[None, :], orientations_xyzw=quat[None, :], speed_mps=0.2)
            )
            if out.status is MoveStatus.STOPPED:
                return out
            if out.status != MoveStatus.REACHED:
                log.warning("home: lift failed (%s); moving in joint space", out.reason)
        return self._move_joints(np.asarray(HOME_Q), 0.8, stops)

    def down_pose(self) -> tuple[float, float, float, float]:
        """The default (pointing down) gripper orientation, quaternion x, y, z, w."""
        return DOWN_XYZW  # type: ignore[return-value]
