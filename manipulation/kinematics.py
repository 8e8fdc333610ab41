"""Franka Panda kinematics in numpy: forward kinematics, Jacobian, damped-least-squares IK.

The chain uses the Panda's published modified (Craig) Denavit–Hartenberg parameters; the tool
centre point (TCP) sits ``tool_offset_m`` beyond the flange along its z axis (0.105 m matches
``panda_grasptarget`` of pybullet_data's ``franka_panda/panda.urdf``, 0.1034 m Franka's hand).

Pushing only needs the gripper to point down; its yaw about the vertical is free. The IK
therefore solves for the TCP position and the direction of the tool z axis (5 constraints on a
7-joint arm), which leaves the redundancy to a null-space pull towards the middle of the joint
ranges. Everything is pure numpy; frames are named ``T_<to>_<from>`` and lengths are metres.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from bus.errors import InputError

logger = logging.getLogger(__name__)

# Modified DH rows (a_{i-1} m, d_i m, alpha_{i-1} rad) of joints 1…7, then the flange.
_PANDA_MDH: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.316, np.pi / 2),
    (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (0.088, 0.0, np.pi / 2),
)
_FLANGE_D_M = 0.107

PANDA_Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
PANDA_Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
#: A comfortable configuration with the gripper pointing down in front of the base.
PANDA_Q_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, np.pi / 4])

DOWN = np.array([0.0, 0.0, -1.0])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (``np.cross`` is slow for small arrays)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def _mdh(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """RotX(alpha) · TransX(a) · RotZ(theta) · TransZ(d) as a (4, 4) float64 matrix."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -d * sa],
            [st * sa, ct * sa, ca, d * ca],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


@dataclass(frozen=True)
class IkConfig:
    """Settings of the damped-least-squares IK.

    Attributes:
        damping: λ of (J Jᵀ + λ² I)⁻¹.
        max_iterations: per seed.
        position_tolerance_m: accepted TCP position error.
        axis_tolerance_rad: accepted angle between the tool z axis and the target axis.
        max_step_rad: largest joint change per iteration.
        null_gain: weight of the pull towards mid-range joints.
        restarts: extra seeds (deterministic) tried after the given seed fails.
        stall_iterations: a seed is given up when its error has not dropped by 1 % for this
            many iterations.
    """

    damping: float = 0.05
    max_iterations: int = 150
    position_tolerance_m: float = 1e-3
    axis_tolerance_rad: float = 0.02
    max_step_rad: float = 0.3
    null_gain: float = 0.05
    restarts: int = 4
    stall_iterations: int = 15


@dataclass(frozen=True)
class IkResult:
    """The outcome of one IK query.

    Attributes:
        success: whether both tolerances were met within the joint limits.
        q: (7,) float64 joint positions, rad (the best found, even on failure).
        position_error_m: remaining TCP position error.
        axis_error_rad: remaining tool-axis angle.
        limit_margin: smallest distance to a joint limit as a fraction of that joint's range
            (0 at a limit, 0.5 mid-range) — a reachability score.
        iterations: iterations spent over all seeds.
    """

    success: bool
    q: np.ndarray
    position_error_m: float
    axis_error_rad: float
    limit_margin: float
    iterations: int


@dataclass(frozen=True)
class PandaKinematics:
    """The Panda chain from its base (``panda_link0``) to the TCP.

    Attributes:
        tool_offset_m: TCP distance beyond the flange along the flange z axis.
        hand_yaw_rad: rotation of the hand (and TCP) about the flange z axis.
        q_min: (7,) lower joint limits, rad.
        q_max: (7,) upper joint limits, rad.
        q_ready: (7,) default IK seed, rad.
        ik_config: IK settings.
    """

    tool_offset_m: float = 0.105
    hand_yaw_rad: float = -np.pi / 4
    q_min: np.ndarray = field(default_factory=lambda: PANDA_Q_MIN.copy())
    q_max: np.ndarray = field(default_factory=lambda: PANDA_Q_MAX.copy())
    q_ready: np.ndarray = field(default_factory=lambda: PANDA_Q_READY.copy())
    ik_config: IkConfig = field(default_factory=IkConfig)

    @property
    def dof(self) -> int:
        """Number of joints (7)."""
        return len(_PANDA_MDH)

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.dof,):
            raise InputError(f"joint vector must have shape ({self.dof},), got {q.shape}")
        return q

    def frames(self, q: np.ndarray) -> list[np.ndarray]:
        """Poses of joint frames 1…7 and of the TCP in the base frame.

        Args:
            q: (7,) joint positions, rad.

        Returns:
            8 (4, 4) float64 transforms ``T_base_i``; the last is the TCP.
        """
        q = self._check_q(q)
        T = np.eye(4)
        out: list[np.ndarray] = []
        for (a, d, alpha), theta in zip(_PANDA_MDH, q, strict=True):
            T = T @ _mdh(a, d, alpha, float(theta))
            out.append(T)
        c, s = np.cos(self.hand_yaw_rad), np.sin(self.hand_yaw_rad)
        tcp = np.array(
            [
                [c, -s, 0.0, 0.0],
                [s, c, 0.0, 0.0],
                [0.0, 0.0, 1.0, _FLANGE_D_M + self.tool_offset_m],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        out.append(T @ tcp)
        return out

    def fk(self, q: np.ndarray) -> np.ndarray:
        """TCP pose ``T_base_tcp`` (4, 4) float64 for joints ``q`` (7,) rad."""
        return self.frames(q)[-1]

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Geometric Jacobian of the TCP and its pose.

        Returns:
            ``(J, T_base_tcp)``: J is (6, 7) float64, rows 0–2 linear (m/rad), rows 3–5
            angular (rad/rad), both in the base frame.
        """
        frames = self.frames(q)
        p_tcp = frames[-1][:3, 3]
        stack = np.stack(frames[: self.dof])
        z = stack[:, :3, 2]
        J = np.empty((6, self.dof))
        J[:3] = _cross(z, p_tcp[None, :] - stack[:, :3, 3]).T
        J[3:] = z.T
        return J, frames[-1]

    def limit_margin(self, q: np.ndarray) -> float:
        """Smallest normalised distance of ``q`` to a joint limit (0 … 0.5)."""
        span = self.q_max - self.q_min
        return float(np.min(np.minimum(q - self.q_min, self.q_max - q) / span))

    def ik(
        self,
        position_base: np.ndarray,
        axis_base: np.ndarray | None = None,
        q_seed: np.ndarray | None = None,
        R_base: np.ndarray | None = None,
        restarts: int | None = None,
    ) -> IkResult:
        """Joints putting the TCP at ``position_base`` with its z axis along ``axis_base``
        (rotation about it free) or, when ``R_base`` is given, with that full orientation.

        Damped least squares with joint limits (steps are clipped to the limits) and a
        null-space pull towards mid-range; when the seed fails, deterministic extra seeds are
        tried.

        Args:
            position_base: (3,) target TCP position, metres, base frame.
            axis_base: (3,) target direction of the tool z axis in the base frame; ``None`` =
                pointing down (−z of the base).
            q_seed: (7,) initial joints; ``None`` = :attr:`q_ready`.
            R_base: optional (3, 3) full target orientation of the TCP in the base frame
                (then ``axis_base`` is ignored and ``axis_error_rad`` is the rotation angle
                left).
            restarts: extra seeds after ``q_seed`` fails; ``None`` = ``ik_config.restarts``.

        Returns:
            The best :class:`IkResult` over the seeds tried.
        """
        target = np.asarray(position_base, dtype=np.float64)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise InputError(f"IK target must be a finite (3,) position, got {target!r}")
        axis = DOWN.copy() if axis_base is None else np.asarray(axis_base, dtype=np.float64)
        norm = float(np.linalg.norm(axis))
        if axis.shape != (3,) or not norm > 0:
            raise InputError(f"IK axis must be a non-zero (3,) vector, got {axis!r}")
        axis = axis / norm
        R_target: np.ndarray | None = None
        if R_base is not None:
            R_target = np.asarray(R_base, dtype=np.float64)
            if R_target.shape != (3, 3) or not np.allclose(
                R_target @ R_target.T, np.eye(3), atol=1e-6
            ):
                raise InputError(f"IK orientation must be a (3, 3) rotation, got {R_target!r}")
        seeds = [self.q_ready if q_seed is None else self._check_q(q_seed)]
        rng = np.random.default_rng(7)
        for _ in range(self.ik_config.restarts if restarts is None else restarts):
            seeds.append(rng.uniform(self.q_min + 0.1, self.q_max - 0.1))
        best: IkResult | None = None
        total = 0
        for seed in seeds:
            res = self._solve(target, axis, np.clip(seed, self.q_min, self.q_max), R_target)
            total += res.iterations
            if (
                best is None
                or (res.success and not best.success)
                or (res.success == best.success and res.position_error_m < best.position_error_m)
            ):
                best = res
            if res.success:
                break
        assert best is not None
        return IkResult(
            best.success,
            best.q,
            best.position_error_m,
            best.axis_error_rad,
            best.limit_margin,
            total,
        )

    def _solve(
        self,
        target: np.ndarray,
        axis: np.ndarray,
        q0: np.ndarray,
        R_target: np.ndarray | None = None,
    ) -> IkResult:
        cfg = self.ik_config
        q = q0.copy()
        mid = 0.5 * (self.q_min + self.q_max)
        span = self.q_max - self.q_min
        lam2 = cfg.damping**2
        pos_err = ang_err = np.inf
        best_cost, best_it = np.inf, 0
        it = 0
        for it in range(1, cfg.max_iterations + 1):
            J, T = self.jacobian(q)
            z = T[:3, 2]
            e_pos = target - T[:3, 3]
            pos_err = float(np.linalg.norm(e_pos))
            if R_target is None:
                e_rot = _cross(z, axis)
                ang_err = float(np.arctan2(np.linalg.norm(e_rot), float(np.dot(z, axis))))
            else:
                R = T[:3, :3]
                e_rot = 0.5 * _cross(R.T, R_target.T).sum(axis=0)
                cos_a = 0.5 * (float(np.trace(R.T @ R_target)) - 1.0)
                ang_err = float(np.arccos(np.clip(cos_a, -1.0, 1.0)))
            if pos_err < cfg.position_tolerance_m and ang_err < cfg.axis_tolerance_rad:
                break
            # Stalled (at a joint limit or out of reach): give up on this seed.
            cost = pos_err + 0.1 * ang_err
            if cost < best_cost * 0.99:
                best_cost, best_it = cost, it
            elif it - best_it > cfg.stall_iterations:
                break
            # Rotation about the tool axis is free: project the angular rows on its normal plane.
            if R_target is None:
                P = np.eye(3) - np.outer(z, z)
                A = np.vstack([J[:3], P @ J[3:]])
                e = np.concatenate([e_pos, P @ e_rot])
            else:
                A = J
                e = np.concatenate([e_pos, e_rot])
            # Less damping (and null-space pull, which leaks through a damped inverse) near
            # the goal, so the last millimetres converge quickly.
            near = min(1.0, pos_err / 0.05 + ang_err / 0.2)
            JJt = A @ A.T + (lam2 * near + 1e-6) * np.eye(6)
            A_pinv = A.T @ np.linalg.solve(JJt, np.eye(6))
            null = np.eye(self.dof) - A_pinv @ A
            dq = A_pinv @ e + cfg.null_gain * near * null @ ((mid - q) / span)
            step = float(np.max(np.abs(dq)))
            if step > cfg.max_step_rad:
                dq *= cfg.max_step_rad / step
            q = np.clip(q + dq, self.q_min, self.q_max)
        ok = pos_err < cfg.position_tolerance_m and ang_err < cfg.axis_tolerance_rad
        return IkResult(ok, q, pos_err, ang_err, self.limit_margin(q), it)


def _invert(T: np.ndarray) -> np.ndarray:
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


@dataclass(frozen=True)
class ArmModel:
    """One arm placed in the world: its name, base pose and kinematics (its reach model).

    Attributes:
        arm_id: the arm's name on the bus (``CartesianMove.arm_id``).
        T_world_base: (4, 4) float64 pose of the arm base in the world.
        kinematics: the chain.
        q_seed: (7,) IK seed, rad; ``None`` = the chain's ready pose.
        tcp_reach_m: the TCP stays within this of the shoulder (0.333 m above the base): the
            Panda's rated reach, which its controller (and the twin) enforces.
    """

    arm_id: str
    T_world_base: np.ndarray
    kinematics: PandaKinematics = field(default_factory=PandaKinematics)
    q_seed: np.ndarray | None = None
    tcp_reach_m: float = 0.845

    def __post_init__(self) -> None:
        T = np.asarray(self.T_world_base, dtype=np.float64)
        if T.shape != (4, 4) or not np.allclose(T[3], [0, 0, 0, 1]):
            raise InputError(f"T_world_base of {self.arm_id} must be a (4, 4) pose, got {T!r}")
        object.__setattr__(self, "T_world_base", T)

    @staticmethod
    def from_state(
        arm_id: str,
        q: np.ndarray,
        T_world_ee: np.ndarray,
        kinematics: PandaKinematics | None = None,
    ) -> ArmModel:
        """Recover the base pose from a reported state: ``T_world_base = T_world_ee · FK(q)⁻¹``.

        Args:
            arm_id: the arm's name.
            q: (7,) reported joint positions, rad.
            T_world_ee: (4, 4) reported TCP pose in the world (same TCP as ``kinematics``).
            kinematics: the chain; default :class:`PandaKinematics`.
        """
        kin = kinematics or PandaKinematics()
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (kin.dof,):
            raise InputError(
                f"arm {arm_id} reported q of shape {q.shape}; a Panda has {kin.dof} joints"
            )
        T_base_ee = kin.fk(q)
        T_world_base = np.asarray(T_world_ee, dtype=np.float64) @ _invert(T_base_ee)
        return ArmModel(arm_id, T_world_base, kin, q_seed=q.copy())

    @property
    def base_world(self) -> np.ndarray:
        """(3,) base position, world frame."""
        return np.asarray(self.T_world_base[:3, 3])

    def to_base(self, p_world: np.ndarray) -> np.ndarray:
        """World point (3,) → base frame."""
        R = self.T_world_base[:3, :3]
        return np.asarray(R.T @ (np.asarray(p_world, dtype=np.float64) - self.base_world))

    def fk_world(self, q: np.ndarray) -> np.ndarray:
        """TCP pose ``T_world_tcp`` (4, 4) for joints ``q`` (7,)."""
        return np.asarray(self.T_world_base @ self.kinematics.fk(q))

    def ik_world(
        self,
        position_world: np.ndarray,
        axis_world: np.ndarray | None = None,
        q_seed: np.ndarray | None = None,
        R_world: np.ndarray | None = None,
        restarts: int | None = None,
    ) -> IkResult:
        """IK for a TCP position (3,) in the world, tool axis ``axis_world`` (default down) or
        full orientation ``R_world`` (3, 3); ``restarts`` as in :meth:`PandaKinematics.ik`."""
        R = self.T_world_base[:3, :3]
        axis = R.T @ (DOWN if axis_world is None else np.asarray(axis_world, dtype=np.float64))
        seed = q_seed if q_seed is not None else self.q_seed
        R_base = None if R_world is None else R.T @ np.asarray(R_world, dtype=np.float64)
        return self.kinematics.ik(self.to_base(position_world), axis, seed, R_base, restarts)

    def roughly_reachable(self, position_world: np.ndarray) -> bool:
        """A cheap sphere test before IK: the TCP within ``tcp_reach_m`` and the wrist centre
        within the arm's span of the shoulder.

        The wrist centre for a down-pointing tool lies above the TCP by the flange + tool length;
        its distance to the shoulder (0.333 m above the base) must not exceed the sum of the
        upper-arm and forearm lengths.
        """
        return self.reach_excess_m(position_world) <= 0.0

    def reach_excess_m(self, position_world: np.ndarray) -> float:
        """How far (metres) a TCP position (3,) lies beyond the sphere test of
        :meth:`roughly_reachable`; zero or less when it passes (less: inside by that much)."""
        p = self.to_base(position_world)
        wrist = p + np.array([0.0, 0.0, _FLANGE_D_M + self.kinematics.tool_offset_m])
        shoulder = np.array([0.0, 0.0, 0.333])
        reach = np.hypot(0.316, 0.0825) + np.hypot(0.384, 0.0825) + 0.088
        return float(
            max(
                np.linalg.norm(p - shoulder) - self.tcp_reach_m,
                np.linalg.norm(wrist - shoulder) - reach,
            )
        )
