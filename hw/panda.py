"""Franka Panda arm through panda-python (``panda_py``), imported lazily.

Install the optional extra: ``pip install 'interseg[panda]'`` (and libfranka's realtime setup
on the control PC). The translation to ``panda_py``:

- plain Cartesian moves go to ``Panda.move_to_pose(positions, orientations, speed_factor)``, a
  time-optimal trajectory through every waypoint;
- guarded moves run a ``controllers.CartesianImpedance`` controller whose reference advances
  along the waypoints at the requested speed in a ``create_context`` loop; every tick the
  contact force is checked — the robot's own external-wrench estimate
  (``get_state().O_F_ext_hat_K``, bias measured before the move) or a
  :class:`hw.interfaces.ForceTorque` sensor — and the reference freezes where |F| exceeds the
  limit;
- :meth:`PandaArm.stop` ends a guarded loop at its next tick and stops a running trajectory
  with libfranka's ``Robot.stop()``; :meth:`PandaArm.home` is ``move_to_start``.

Waypoints arrive in the world frame and are converted with ``T_world_base``; a waypoint outside
the workspace box fails the move before the arm moves.

Over 500 lines because one driver's translation of every arm call to ``panda_py`` — moves,
the guarded move with its wrench watch, stops and state — is read and changed together when
the robot's library changes.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass, field
from types import ModuleType, TracebackType
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from bus.errors import ConfigError, DeviceError
from bus.messages import ArmState, CartesianMove, MoveOutcome, MoveStatus, Wrench
from hw.interfaces import ForceTorque

log = logging.getLogger(__name__)

#: Gripper pointing down in the Panda base frame (rotation of pi about x), quaternion xyzw.
DOWN_XYZW = np.array([1.0, 0.0, 0.0, 0.0])


def slerp(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions (xyzw), ``t`` in [0, 1], along the
    shorter arc (scipy's ``Slerp``), signed to stay on ``q0``'s side for a smooth reference."""
    a = np.asarray(q0, dtype=np.float64) / np.linalg.norm(q0)
    key = Rotation.from_quat(np.stack([a, np.asarray(q1, dtype=np.float64)]))
    out: np.ndarray = Slerp([0.0, 1.0], key)([float(t)]).as_quat()[0]
    return -out if float(out @ a) < 0 else out


@dataclass(frozen=True)
class PandaConfig:
    """Settings of a Panda arm.

    Attributes:
        host: the robot's (control box's) address.
        arm_id: the arm's name on the bus.
        T_world_base: (4, 4) float64 pose of the robot base in the world.
        workspace_min_base: (3,) lower corner of the allowed box, base frame, metres.
        workspace_max_base: (3,) upper corner of the allowed box, base frame, metres.
        max_speed_mps: the Cartesian speed that maps to ``speed_factor`` 1, m/s.
        guard_rate_hz: rate of the guarded-move loop, Hz.
        stiffness_N_per_m: translational stiffness of the guarded moves' impedance
            controller, N/m (stiffer tracks the reference closer, softer is gentler on contact).
        stiffness_Nm_per_rad: its rotational stiffness, N·m/rad.
        force_bias_samples: readings averaged for the force bias before a guarded move.
        position_tolerance_m: a guarded waypoint counts as reached within this distance.
        settle_s: time allowed after the reference arrives for the arm to reach it, s.
        move_timeout_s: upper bound on one guarded move, seconds.
    """

    host: str
    arm_id: str = "arm0"
    T_world_base: np.ndarray = field(default_factory=lambda: np.eye(4))
    workspace_min_base: np.ndarray = field(default_factory=lambda: np.array([0.15, -0.7, -0.05]))
    workspace_max_base: np.ndarray = field(default_factory=lambda: np.array([0.85, 0.7, 0.9]))
    max_speed_mps: float = 0.5
    guard_rate_hz: float = 100.0
    stiffness_N_per_m: float = 600.0
    stiffness_Nm_per_rad: float = 30.0
    force_bias_samples: int = 20
    position_tolerance_m: float = 0.01
    settle_s: float = 2.0
    move_timeout_s: float = 60.0

    def __post_init__(self) -> None:
        T = np.asarray(self.T_world_base, dtype=np.float64)
        if T.shape != (4, 4) or not np.allclose(T[3], [0, 0, 0, 1]):
            raise ConfigError(f"panda: T_world_base must be a (4, 4) pose, got {T.tolist()}")
        lo = np.asarray(self.workspace_min_base, dtype=np.float64)
        hi = np.asarray(self.workspace_max_base, dtype=np.float64)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(lo < hi):
            raise ConfigError(
                f"panda: workspace box must be (3,) corners with min < max, got {lo}, {hi}"
            )
        for name in (
            "max_speed_mps",
            "guard_rate_hz",
            "stiffness_N_per_m",
            "stiffness_Nm_per_rad",
            "position_tolerance_m",
            "settle_s",
            "move_timeout_s",
        ):
            if not getattr(self, name) > 0:
                raise ConfigError(f"panda: {name} must be > 0, got {getattr(self, name)}")
        if self.force_bias_samples < 1:
            raise ConfigError("panda: force_bias_samples must be >= 1")


class _Stopped(Exception):
    pass


@dataclass
class _GuardState:
    """A guarded move under way: the impedance reference, the waypoints reached, the peak
    and the last wrench."""

    wrench: Wrench
    p_ref: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q_ref: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    done: int = 0
    peak: float = 0.0


class PandaArm:
    """A Franka Panda as a :class:`hw.interfaces.Arm`.

    Args:
        panda: a connected ``panda_py.Panda``.
        controllers: the ``panda_py.controllers`` module (its ``CartesianImpedance``).
        config: frames, workspace and loop settings.
        force_torque: a wrist sensor guarding the moves; ``None`` uses the robot's own
            external-wrench estimate.
    """

    def __init__(
        self,
        panda: Any,
        controllers: ModuleType | Any,
        config: PandaConfig,
        force_torque: ForceTorque | None = None,
    ) -> None:
        self._panda = panda
        self._controllers = controllers
        self.config = config
        self._ft = force_torque
        self._T_world_base = np.asarray(config.T_world_base, dtype=np.float64)
        self._T_base_world = np.linalg.inv(self._T_world_base)
        self._stop = threading.Event()
        self._stops = 0  # counts stop() calls: a move planned across one does not start
        self._stop_lock = threading.Lock()
        self._move_lock = threading.Lock()
        self._moving = False
        self._force_bias = np.zeros(6)

    # context manager -------------------------------------------------------------------------
    def __enter__(self) -> PandaArm:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Stop any controller the driver started."""
        self.stop()
        try:
            self._panda.stop_controller()
        except RuntimeError as exc:
            log.warning("panda %s: stop_controller on close: %s", self.config.host, exc)

    # Arm -------------------------------------------------------------------------------------
    @property
    def arm_id(self) -> str:
        """The arm's name on the bus."""
        return self.config.arm_id

    def state(self) -> ArmState:
        """Joint positions and the end-effector pose in the world.

        Raises:
            bus.errors.DeviceError: the robot does not answer.
        """
        try:
            q = np.asarray(self._panda.get_state().q, dtype=np.float64).ravel()
            pose = np.asarray(self._panda.get_pose(), dtype=np.float64).reshape(4, 4)
        except RuntimeError as exc:
            raise DeviceError(f"panda {self.config.host}: cannot read the state ({exc})") from exc
        return ArmState(
            q=q,
            T_world_ee=self._T_world_base @ pose,
            moving=self._moving,
            arm_id=self.arm_id,
            stamp_s=time.time(),
        )

    def move(self, request: CartesianMove) -> MoveOutcome:
        """Execute a Cartesian move; a guarded move stops where |F| > ``force_limit_N``."""
        stops = self._stops
        plan = self._plan(request)
        if isinstance(plan, MoveOutcome):
            return plan
        positions, orientations = plan
        with self._move_lock:
            if not self._start(stops):
                return self._failed("stopped while being planned", stopped=True)
            self._moving = True
            try:
                if request.guarded:
                    return self._guarded(positions, orientations, request)
                return self._trajectory(positions, orientations, request.speed_mps)
            finally:
                self._moving = False

    def _start(self, stops: int) -> bool:
        """Clear the stop flag for a new motion unless a stop came after ``stops`` was read."""
        with self._stop_lock:
            if self._stops != stops:
                return False
            self._stop.clear()
            return True

    def stop(self) -> None:
        """Stop any motion now (safe from another thread); a move being planned never starts."""
        with self._stop_lock:
            self._stops += 1
            self._stop.set()
        if self._moving:
            try:
                self._panda.get_robot().stop()
            except RuntimeError as exc:
                log.warning("panda %s: Robot.stop(): %s", self.config.host, exc)

    def home(self) -> MoveOutcome:
        """``move_to_start``: the arm's start pose, out of the camera's view."""
        stops = self._stops
        with self._move_lock:
            if not self._start(stops):
                return self._failed("stopped", stopped=True)
            self._moving = True
            try:
                ok = bool(self._panda.move_to_start())
            except RuntimeError as exc:
                if self._stop.is_set():  # Robot.stop() preempts the motion with an error
                    return self._failed("stopped", recover=True, stopped=True)
                return self._failed(f"robot error while homing: {exc}", recover=True)
            finally:
                self._moving = False
        if self._stop.is_set():
            return self._failed("stopped", stopped=True)
        if not ok:
            return self._failed("move_to_start did not reach the start pose")
        return self._outcome(MoveStatus.REACHED, "", waypoints_done=1)

    # planning --------------------------------------------------------------------------------
    def _plan(
        self, request: CartesianMove
    ) -> tuple[list[np.ndarray], list[np.ndarray]] | MoveOutcome:
        pts_world = request.waypoints_world
        pts_h = np.c_[pts_world, np.ones(len(pts_world))]
        pts_base = (self._T_base_world @ pts_h.T).T[:, :3]
        lo = np.asarray(self.config.workspace_min_base, dtype=np.float64)
        hi = np.asarray(self.config.workspace_max_base, dtype=np.float64)
        for i, p in enumerate(pts_base):
            if np.any(p < lo) or np.any(p > hi):
                return self._failed(
                    f"waypoint {i} {np.round(pts_world[i], 3).tolist()} (world) is outside the "
                    f"workspace {lo.tolist()}…{hi.tolist()} (base frame)"
                )
        R_base_world = self._T_base_world[:3, :3]
        orientations = []
        for i in range(len(pts_base)):
            if request.orientations_xyzw is None:
                orientations.append(DOWN_XYZW.copy())
                continue
            q = request.orientations_xyzw[i]
            if not np.linalg.norm(q) > 1e-9:
                return self._failed(f"orientation {i} is not a unit quaternion: {q.tolist()}")
            R_base = R_base_world @ Rotation.from_quat(q).as_matrix()
            q_base = Rotation.from_matrix(R_base).as_quat()
            orientations.append(q_base if q_base[3] >= 0.0 else -q_base)  # w >= 0
        return [p.copy() for p in pts_base], orientations

    def _speed_factor(self, speed_mps: float) -> float:
        return float(min(1.0, max(0.01, speed_mps / self.config.max_speed_mps)))

    # execution -------------------------------------------------------------------------------
    def _trajectory(
        self, positions: list[np.ndarray], orientations: list[np.ndarray], speed_mps: float
    ) -> MoveOutcome:
        try:
            ok = bool(
                self._panda.move_to_pose(
                    positions, orientations, speed_factor=self._speed_factor(speed_mps)
                )
            )
        except RuntimeError as exc:
            if self._stop.is_set():
                return self._failed("stopped", recover=True, stopped=True)
            return self._failed(f"robot error during the move: {exc}", recover=True)
        if self._stop.is_set():
            return self._failed("stopped", stopped=True)
        if not ok:
            return self._failed("move_to_pose did not reach the last waypoint")
        return self._outcome(MoveStatus.REACHED, "", waypoints_done=len(positions))

    def _contact_wrench(self) -> Wrench:
        if self._ft is not None:
            return self._ft.read()
        raw = np.asarray(self._panda.get_state().O_F_ext_hat_K, dtype=np.float64)
        w = raw - self._force_bias
        return Wrench(force_N=w[:3], torque_Nm=w[3:], stamp_s=time.time())

    def _bias_force(self) -> None:
        if self._ft is not None:
            self._ft.bias()
            return
        samples = [
            np.asarray(self._panda.get_state().O_F_ext_hat_K, dtype=np.float64)
            for _ in range(self.config.force_bias_samples)
        ]
        self._force_bias = np.mean(samples, axis=0)

    def _guarded(
        self, positions: list[np.ndarray], orientations: list[np.ndarray], request: CartesianMove
    ) -> MoveOutcome:
        cfg = self.config
        g = _GuardState(wrench=Wrench.zero())
        try:
            self._bias_force()
            impedance = np.diag([cfg.stiffness_N_per_m] * 3 + [cfg.stiffness_Nm_per_rad] * 3)
            controller = self._controllers.CartesianImpedance(impedance=impedance)
            g.p_ref = np.asarray(self._panda.get_position(), dtype=np.float64).ravel()
            g.q_ref = np.asarray(self._panda.get_orientation(), dtype=np.float64).ravel()
            controller.set_control(g.p_ref, g.q_ref)
            self._panda.start_controller(controller)
            with self._panda.create_context(
                frequency=cfg.guard_rate_hz, max_runtime=cfg.move_timeout_s
            ) as ctx:
                for target, q_target in zip(positions, orientations, strict=True):
                    ended = self._guarded_segment(ctx, controller, target, q_target, request, g)
                    if ended is not None:
                        return ended
                    g.done += 1
        except _Stopped:
            return self._failed(
                "stopped", waypoints_done=g.done, peak=g.peak, wrench=g.wrench, stopped=True
            )
        except RuntimeError as exc:
            stopped = self._stop.is_set()  # Robot.stop() preempts the control loop with an error
            return self._failed(
                "stopped" if stopped else f"robot error during the guarded move: {exc}",
                recover=True,
                waypoints_done=g.done,
                peak=g.peak,
                wrench=g.wrench,
                stopped=stopped,
            )
        finally:
            try:
                self._panda.stop_controller()
            except RuntimeError as exc:
                log.warning("panda %s: stop_controller: %s", cfg.host, exc)
        return self._outcome(
            MoveStatus.REACHED, "", wrench=g.wrench, waypoints_done=g.done, peak=g.peak
        )

    def _guarded_segment(
        self,
        ctx: Any,
        controller: Any,
        target: np.ndarray,
        q_target: np.ndarray,
        request: CartesianMove,
        g: _GuardState,
    ) -> MoveOutcome | None:
        """Drive the impedance reference from where it is to waypoint ``target`` at the
        request's speed, watching the wrench; ``None`` when the waypoint is reached, else the
        outcome that ends the move (time-out, contact, not reached). Raises :class:`_Stopped`
        on a stop."""
        cfg = self.config
        step_m = request.speed_mps / cfg.guard_rate_hz
        settle_ticks = max(1, round(cfg.settle_s * cfg.guard_rate_hz))
        start, q_start = g.p_ref.copy(), g.q_ref.copy()
        n_steps = max(1, math.ceil(float(np.linalg.norm(target - start)) / step_m))
        tick = 0
        while True:
            if not ctx.ok():
                return self._failed(
                    f"guarded move timed out after {cfg.move_timeout_s:g} s",
                    waypoints_done=g.done,
                    peak=g.peak,
                    wrench=g.wrench,
                )
            if self._stop.is_set():
                raise _Stopped
            g.wrench = self._contact_wrench()
            g.peak = max(g.peak, g.wrench.force_magnitude_N)
            if g.wrench.force_magnitude_N > request.force_limit_N:
                here = np.asarray(self._panda.get_position(), dtype=np.float64).ravel()
                controller.set_control(here, g.q_ref)  # hold where the contact is
                return self._outcome(
                    MoveStatus.CONTACT,
                    f"|F| = {g.wrench.force_magnitude_N:.1f} N > {request.force_limit_N:g} N",
                    wrench=g.wrench,
                    waypoints_done=g.done,
                    peak=g.peak,
                )
            tick += 1
            s = min(1.0, tick / n_steps)
            g.p_ref = start + s * (target - start)
            g.q_ref = slerp(q_start, q_target, s)
            controller.set_control(g.p_ref, g.q_ref)
            if tick >= n_steps:
                pos = np.asarray(self._panda.get_position(), dtype=np.float64).ravel()
                if np.linalg.norm(pos - target) <= cfg.position_tolerance_m:
                    return None
                if tick >= n_steps + settle_ticks:
                    return self._failed(
                        f"waypoint {g.done} not reached: "
                        f"{np.linalg.norm(pos - target) * 1e3:.1f} mm away after "
                        f"{cfg.settle_s:g} s",
                        waypoints_done=g.done,
                        peak=g.peak,
                        wrench=g.wrench,
                    )

    # outcomes --------------------------------------------------------------------------------
    def _pose_world(self) -> np.ndarray:
        try:
            pose = np.asarray(self._panda.get_pose(), dtype=np.float64).reshape(4, 4)
        except RuntimeError:
            return np.eye(4)
        out: np.ndarray = self._T_world_base @ pose
        return out

    def _outcome(
        self,
        status: MoveStatus,
        reason: str,
        *,
        wrench: Wrench | None = None,
        waypoints_done: int = 0,
        peak: float = 0.0,
    ) -> MoveOutcome:
        return MoveOutcome(
            status=status,
            reason=reason,
            wrench=wrench,
            T_world_ee=self._pose_world(),
            waypoints_done=waypoints_done,
            peak_force_N=peak,
        )

    def _failed(
        self,
        reason: str,
        *,
        recover: bool = False,
        waypoints_done: int = 0,
        peak: float = 0.0,
        wrench: Wrench | None = None,
        stopped: bool = False,
    ) -> MoveOutcome:
        log.warning("panda %s: move failed: %s", self.config.host, reason)
        if recover:
            try:
                self._panda.recover()
            except RuntimeError as exc:
                reason = f"{reason}; automatic recovery failed: {exc}"
        return self._outcome(
            MoveStatus.STOPPED if stopped else MoveStatus.FAILED,
            reason,
            wrench=wrench,
            waypoints_done=waypoints_done,
            peak=peak,
        )


def open_panda(
    host: str,
    *,
    arm_id: str = "arm0",
    T_world_base: np.ndarray | None = None,
    force_torque: ForceTorque | None = None,
    config: PandaConfig | None = None,
) -> PandaArm:
    """Connect to a Panda (the ``serve arm --driver panda`` factory).

    Args:
        host: the robot's address.
        arm_id: its name on the bus.
        T_world_base: (4, 4) pose of the robot base in the world (identity if omitted).
        force_torque: a wrist sensor for guarded moves (else the robot's estimate).
        config: full settings (overrides ``arm_id`` and ``T_world_base``).

    Raises:
        bus.errors.DeviceError: panda-python is not installed, or the robot cannot be reached.
    """
    cfg = config or PandaConfig(
        host=host, arm_id=arm_id, T_world_base=np.eye(4) if T_world_base is None else T_world_base
    )
    try:
        import panda_py
        from panda_py import controllers
    except ImportError as exc:
        raise DeviceError(
            "panda: the panda-python package is not installed "
            "(pip install 'interseg[panda]'; it needs a libfranka matching the robot)"
        ) from exc
    try:
        panda = panda_py.Panda(host)
    except RuntimeError as exc:
        raise DeviceError(f"panda {host}: cannot connect ({exc})") from exc
    log.info("panda %s: connected as %s", host, cfg.arm_id)
    return PandaArm(panda, controllers, cfg, force_torque)
