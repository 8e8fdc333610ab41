"""The twin's Panda as a device (:class:`TwinArm`: Cartesian and joint moves, guarded by the
wrist force-torque sensor, :class:`TwinForceTorque`)."""

from __future__ import annotations

import logging
import math
import threading
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from bus.messages import (
    ArmState,
    CartesianMove,
    MoveOutcome,
    MoveStatus,
    Wrench,
)
from sim.panda import (
    ARM_BASE_XY,
    ARM_MAX_SPEED_RADPS,
    DOWN_XYZW,
    HOME_Q,
    IK_TOLERANCE,
    MAX_MOVE_S,
    Motion,
    trapezoid_times,
)

if TYPE_CHECKING:
    from sim.twin import Twin

log = logging.getLogger(__name__)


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

    def plan(
        self, request: CartesianMove, q0: np.ndarray, T0: np.ndarray
    ) -> tuple[np.ndarray, list[int]] | str:
        """What :meth:`move` would run from joints ``q0`` (7,) rad and end-effector pose
        ``T0`` (4, 4): per-physics-step joint targets (M, 7) rad and each waypoint's step
        index, or why the move is refused (nothing moves; not thread-safe: :meth:`move`
        plans under a lock)."""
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
        t_path = trapezoid_times(cum_arr, speed, cfg.acceleration_mps2)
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
            plan = self.plan(request, q0, T0)
        if isinstance(plan, str):
            return self._fail(plan, T0)
        targets, wp_steps = plan
        motion = Motion(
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

    def _wait(self, motion: Motion) -> MoveOutcome:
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
            motion = Motion(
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
