"""The Franka Panda of the twin: its joints and limits, the home pose, IK/FK on a private
copy of the robot, and the trapezoidal profile of a Cartesian move."""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils import bullet_client
from scipy.spatial.transform import Rotation

from bus.messages import (
    MoveOutcome,
)
from sim.scene import c_stdout_silenced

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


def pose_matrix(pos: Any, xyzw: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(np.asarray(xyzw, float)).as_matrix()
    T[:3, 3] = np.asarray(pos, float)
    return T


# The longest one move may take, seconds: a push stage takes a few; longer holds the arm.
MAX_MOVE_S = 120.0


def trapezoid_times(cum: np.ndarray, speed: float, accel: float) -> np.ndarray:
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
class Motion:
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


class Kinematics:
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
        return pose_matrix(st[4], st[5])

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
            pos_err, rot_err = pose_errors(T, pos, target)
            if pos_err + 0.1 * rot_err < best[1] + 0.1 * best[2]:
                best = (q, pos_err, rot_err)
            if pos_err < 5e-4 and rot_err < 5e-3:
                break
        return best

    def _errors(self, q: np.ndarray, pos: np.ndarray, target: Rotation) -> tuple[float, float]:
        """Position (m) and angle (rad) errors of joints ``q`` (7,) against a pose."""
        return pose_errors(self.fk(q), pos, target)


def pose_errors(T: np.ndarray, pos: np.ndarray, target: Rotation) -> tuple[float, float]:
    """Position (m) and angle (rad) errors of pose ``T`` (4, 4) against a position and turn."""
    rot_err = float((Rotation.from_matrix(T[:3, :3]).inv() * target).magnitude())
    return float(np.linalg.norm(T[:3, 3] - pos)), rot_err
