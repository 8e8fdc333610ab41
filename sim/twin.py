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
import tempfile
import threading
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils import bullet_client

from bus.errors import DeviceError, InputError
from bus.messages import (
    GroundTruth,
    MoveOutcome,
    MoveStatus,
    ObjectPose,
)
from sim.arm import TwinArm, TwinForceTorque
from sim.bodies import load_object, texture_table
from sim.head import TwinHead
from sim.panda import (
    ARM_BASE_XY,
    ARM_JOINTS,
    ARM_MAX_TORQUE_NM,
    EE_LINK,
    FINGER_JOINTS,
    FT_JOINT,
    HOME_Q,
    Kinematics,
    Motion,
    pose_matrix,
)
from sim.scene import TABLE_TOP_XY_M, Scene, c_stdout_silenced
from sim.scene_file import validate_scene
from sim.twin_config import DepthSource, Renderer, TwinConfig

log = logging.getLogger(__name__)


class Twin:
    """The pybullet twin of the robot and its table; a context manager.

    Args:
        scene: what to put on the table.
        gui: open pybullet's GUI instead of running headless.
        config: simulation settings.

    Raises:
        ConfigError: a field of the scene is out of bounds (:func:`sim.scene_file.validate_scene`),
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
        self._kin = Kinematics(
            (ARM_BASE_XY[0], ARM_BASE_XY[1], self.config.table_top_z_m), self.config.ik_finish
        )
        self._thread: threading.Thread | None = None
        self._stop_thread = threading.Event()
        self._wake = threading.Event()
        self._sim_time_s = 0.0
        self._fast_until_s = 0.0
        self._motion: Motion | None = None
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

    def step(self, n: int = 1) -> None:
        """Advance the world ``n`` physics steps now, in the calling thread, as the physics
        thread advances it (the arm's controller, the world, the wrench, the clock); with the
        pybullet lock held (taken here, so a caller may hold :meth:`locked` already)."""
        with self.locked():
            for _ in range(n):
                self._step_locked()

    def reset(self, scene: Scene | None = None) -> None:
        """Reload the scene (``scene`` replaces it when given); the arm goes home.

        A new scene is checked first (:func:`sim.scene_file.validate_scene`): one out of bounds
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
            texture_table(c, self.table, scene.seed, Path(self._tmp.name))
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
            body = load_object(c, cfg, scene, i, spec, self.objects)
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
        return pose_matrix(st[4], st[5])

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

    def _control(self, motion: Motion) -> None:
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

    def _guard(self, motion: Motion) -> None:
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
                objects.append(ObjectPose(i + 1, self.object_names[i], pose_matrix(pos, quat)))
            return GroundTruth(objects=objects, labels=labels, stamp_s=self._sim_time_s)

    def object_pose(self, label: int) -> np.ndarray:
        """(4, 4) float64 world pose of the object with instance label ``label`` (1…n)."""
        if not 1 <= label <= len(self.objects):
            raise InputError(f"no object with label {label} (have 1..{len(self.objects)})")
        with self.locked() as c:
            pos, quat = c.getBasePositionAndOrientation(self.objects[label - 1])
        return pose_matrix(pos, quat)
