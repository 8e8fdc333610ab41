"""The Panda driver's translation to panda-python, against a fake of that library's API.

The fake models the subset of ``panda_py`` the driver uses, with the real names and shapes:
``Panda(hostname)``, ``get_state()`` (``q`` 7 values, ``O_F_ext_hat_K`` 6 values, ``O_T_EE`` 16
column-major), ``get_position()``, ``get_orientation()`` (xyzw), ``get_pose()``,
``move_to_pose(positions, orientations, speed_factor=…)``, ``move_to_start()``,
``start_controller`` / ``stop_controller``, ``create_context(frequency, max_runtime)``,
``recover()``, ``get_robot().stop()`` and ``controllers.CartesianImpedance.set_control``.
Its physics is a table surface at ``surface_z`` (base frame): below it the external force grows
like a stiff spring, and the impedance controller settles between its reference and the table.
"""

from __future__ import annotations

import os
import sys
import threading
import types
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bus.errors import DeviceError
from bus.messages import MAX_FORCE_LIMIT_N, CartesianMove, MoveStatus, Wrench
from hw.interfaces import Arm
from hw.panda import (
    DOWN_XYZW,
    PandaArm,
    PandaConfig,
    open_panda,
    slerp,
)

START_POS = np.array([0.307, 0.0, 0.487])
START_Q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


class FakeRobotState:
    def __init__(self, q: list[float], O_T_EE: list[float], O_F_ext_hat_K: list[float]) -> None:
        self.q = q
        self.O_T_EE = O_T_EE
        self.O_F_ext_hat_K = O_F_ext_hat_K


class FakeRobot:
    def __init__(self, panda: FakePanda) -> None:
        self._panda = panda
        self.stops = 0

    def stop(self) -> None:
        self.stops += 1
        self._panda.release.set()
        if self._panda.controller is not None:  # libfranka preempts a running control loop
            self._panda.error = "libfranka: Control command aborted: preempted by Robot::stop"


class FakeContext:
    def __init__(self, panda: FakePanda, frequency: float, max_runtime: float) -> None:
        self._panda = panda
        self._max_ticks = int(max_runtime * frequency) if max_runtime > 0 else None
        self.num_ticks = 0

    def __enter__(self) -> FakeContext:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def ok(self) -> bool:
        self._panda.raise_error()
        self.num_ticks += 1
        return self._max_ticks is None or self.num_ticks <= self._max_ticks


class CartesianImpedance:
    """Fake ``panda_py.controllers.CartesianImpedance``."""

    def __init__(
        self,
        impedance: np.ndarray | None = None,
        damping_ratio: float = 1.0,
        nullspace_stiffness: float = 0.5,
        filter_coeff: float = 1.0,
    ) -> None:
        default = np.diag([200.0, 200.0, 200.0, 10.0, 10.0, 10.0])
        self.impedance = default if impedance is None else np.asarray(impedance, float)
        assert self.impedance.shape == (6, 6)
        self.panda: FakePanda | None = None
        self.references: list[np.ndarray] = []

    def set_control(self, position: np.ndarray, orientation: np.ndarray, *args: Any) -> None:
        self.references.append(np.asarray(position, float).copy())
        if self.panda is not None and self.panda.controller is self:
            self.panda.follow(np.asarray(position, float), np.asarray(orientation, float))


class FakePanda:
    """Fake ``panda_py.Panda``."""

    k_table = 20000.0  # N/m, the table

    def __init__(self, hostname: str, name: str = "panda") -> None:
        if hostname == "unreachable":
            raise RuntimeError("libfranka: Connection timeout")
        self.hostname = hostname
        self.position = START_POS.copy()
        self.orientation = DOWN_XYZW.copy()
        self.q = START_Q.copy()
        self.surface_z = -1.0
        self.force_offset = np.zeros(6)
        self.controller: CartesianImpedance | None = None
        self.last_controller: CartesianImpedance | None = None
        self.peak_true_force = 0.0
        self.moves: list[dict[str, Any]] = []
        self.starts = 0
        self.recovers = 0
        self.block_moves = False
        self.moving = threading.Event()
        self.release = threading.Event()
        self.robot = FakeRobot(self)
        self.error: str = ""

    # physics
    def true_force(self) -> np.ndarray:
        f = np.zeros(6)
        f[2] = self.k_table * max(0.0, self.surface_z - self.position[2])
        return f

    def follow(self, ref: np.ndarray, orientation: np.ndarray) -> None:
        pos = ref.copy()
        if ref[2] < self.surface_z:
            assert self.controller is not None
            # The controller's spring (its z stiffness) against the table's.
            kc, kt = float(self.controller.impedance[2, 2]), self.k_table
            pos[2] = (kc * ref[2] + kt * self.surface_z) / (kc + kt)
        self.position = pos
        self.orientation = orientation / np.linalg.norm(orientation)
        self.peak_true_force = max(self.peak_true_force, float(self.true_force()[2]))

    # panda_py API
    def get_state(self) -> FakeRobotState:
        return FakeRobotState(
            q=self.q.tolist(),
            O_T_EE=self.get_pose().T.ravel().tolist(),  # column-major, as libfranka
            O_F_ext_hat_K=(self.true_force() + self.force_offset).tolist(),
        )

    def get_position(self) -> np.ndarray:
        return self.position.copy()

    def get_orientation(self, scalar_first: bool = False) -> np.ndarray:
        q = self.orientation.copy()
        return np.r_[q[3], q[:3]] if scalar_first else q

    def get_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(self.orientation)
        T[:3, 3] = self.position
        return T

    def get_robot(self) -> FakeRobot:
        return self.robot

    def move_to_pose(
        self,
        positions: list[np.ndarray],
        orientations: list[np.ndarray],
        speed_factor: float = 0.2,
        **kwargs: Any,
    ) -> bool:
        self.moves.append(
            {
                "positions": [np.array(p) for p in positions],
                "orientations": [np.array(o) for o in orientations],
                "speed_factor": speed_factor,
            }
        )
        if self.block_moves:
            self.moving.set()
            self.release.wait(10.0)
            raise RuntimeError("libfranka: Move command aborted: User stopped")
        for p, o in zip(positions, orientations, strict=True):
            if p[2] < self.surface_z - 0.002:
                self.position = np.array([p[0], p[1], self.surface_z - 0.002])
                raise RuntimeError(
                    "libfranka: Move command aborted: motion aborted by reflex! "
                    '["cartesian_reflex"]'
                )
            self.position = np.array(p, float)
            self.orientation = np.array(o, float)
        return True

    def move_to_start(self, speed_factor: float = 0.2, **kwargs: Any) -> bool:
        self.moves.append({"start": True, "speed_factor": speed_factor})
        self.position = START_POS.copy()
        self.orientation = DOWN_XYZW.copy()
        self.q = START_Q.copy()
        return True

    def start_controller(self, controller: CartesianImpedance) -> None:
        self.starts += 1
        controller.panda = self
        self.controller = controller
        self.last_controller = controller

    def stop_controller(self) -> None:
        self.controller = None

    def create_context(
        self, frequency: float, max_runtime: float = 0.0, max_iter: int = 0
    ) -> FakeContext:
        return FakeContext(self, frequency, max_runtime)

    def raise_error(self) -> None:
        if self.error:
            raise RuntimeError(self.error)

    def recover(self) -> None:
        self.recovers += 1
        self.error = ""


def fake_panda_py() -> tuple[types.ModuleType, types.ModuleType]:
    """A ``panda_py`` module and its ``controllers`` submodule backed by the fakes."""
    mod = types.ModuleType("panda_py")
    ctrl = types.ModuleType("panda_py.controllers")
    ctrl.CartesianImpedance = CartesianImpedance  # type: ignore[attr-defined]
    mod.Panda = FakePanda  # type: ignore[attr-defined]
    mod.controllers = ctrl  # type: ignore[attr-defined]
    return mod, ctrl


def make_fake_panda_arm(**config: Any) -> tuple[PandaArm, FakePanda]:
    """A PandaArm on a fake robot, for this module and the platform's contract tests."""
    _mod, ctrl = fake_panda_py()
    robot = FakePanda("fake")
    return PandaArm(robot, ctrl, PandaConfig(host="fake", **config)), robot


@pytest.fixture
def fake_modules(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    mod, ctrl = fake_panda_py()
    monkeypatch.setitem(sys.modules, "panda_py", mod)
    monkeypatch.setitem(sys.modules, "panda_py.controllers", ctrl)
    yield


def T_world_base_rotated() -> np.ndarray:
    """The robot base 1 m along world x, turned 90 degrees about z."""
    T = np.eye(4)
    T[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = [1.0, 0.0, 0.0]
    return T


def to_world(T: np.ndarray, p_base: np.ndarray) -> np.ndarray:
    out: np.ndarray = T[:3, :3] @ p_base + T[:3, 3]
    return out


def quat_to_matrix(q_xyzw: np.ndarray) -> np.ndarray:
    return np.asarray(Rotation.from_quat(q_xyzw).as_matrix())


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    q = np.asarray(Rotation.from_matrix(R).as_quat())
    return q if q[3] >= 0 else -q


def test_slerp_and_the_gripper_pointing_down() -> None:
    a, b = np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0, 0.0])
    mid = slerp(a, b, 0.5)
    np.testing.assert_allclose(mid, [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(DOWN_XYZW) @ [0, 0, 1], [0, 0, -1], atol=1e-12)


def test_state_is_in_the_world_frame() -> None:
    arm, _robot = make_fake_panda_arm(T_world_base=T_world_base_rotated())
    assert isinstance(arm, Arm)
    state = arm.state()
    np.testing.assert_allclose(state.q, START_Q)
    np.testing.assert_allclose(state.T_world_ee[:3, 3], to_world(T_world_base_rotated(), START_POS))
    assert not state.moving and state.arm_id == "arm0"


def test_plain_move_translates_frames_speed_and_default_orientation() -> None:
    T = T_world_base_rotated()
    arm, robot = make_fake_panda_arm(T_world_base=T, max_speed_mps=0.5)
    targets_base = np.array([[0.4, 0.1, 0.3], [0.5, -0.1, 0.25]])
    waypoints = np.array([to_world(T, p) for p in targets_base])
    out = arm.move(CartesianMove(waypoints_world=waypoints, speed_mps=0.1))
    assert out.status is MoveStatus.REACHED and out.waypoints_done == 2
    (call,) = robot.moves
    np.testing.assert_allclose(np.array(call["positions"]), targets_base, atol=1e-12)
    for q in call["orientations"]:
        np.testing.assert_allclose(q, DOWN_XYZW, atol=1e-12)
    assert call["speed_factor"] == pytest.approx(0.2)
    np.testing.assert_allclose(out.T_world_ee[:3, 3], waypoints[-1], atol=1e-12)


def test_world_orientations_are_turned_into_the_base_frame() -> None:
    T = T_world_base_rotated()
    arm, robot = make_fake_panda_arm(T_world_base=T)
    # Gripper down, yawed so that it is the base's "down" once the base's 90 degrees are undone.
    q_world = matrix_to_quat(T[:3, :3] @ quat_to_matrix(DOWN_XYZW))
    wp = np.array([to_world(T, np.array([0.4, 0.0, 0.3]))])
    out = arm.move(CartesianMove(waypoints_world=wp, orientations_xyzw=q_world[None]))
    assert out.status is MoveStatus.REACHED
    q_sent = robot.moves[0]["orientations"][0]
    assert min(np.linalg.norm(q_sent - DOWN_XYZW), np.linalg.norm(q_sent + DOWN_XYZW)) < 1e-9
    np.testing.assert_allclose(out.T_world_ee[:3, :3], quat_to_matrix(q_world), atol=1e-9)


def test_waypoints_outside_the_workspace_fail_before_moving() -> None:
    arm, robot = make_fake_panda_arm()
    out = arm.move(CartesianMove(waypoints_world=np.array([[0.4, 0.0, 0.3], [2.0, 0.0, 0.3]])))
    assert out.status is MoveStatus.FAILED
    assert "waypoint 1" in out.reason and "outside the workspace" in out.reason
    assert robot.moves == [] and robot.starts == 0


def test_guarded_move_stops_on_contact_with_bias_removed() -> None:
    arm, robot = make_fake_panda_arm()
    robot.surface_z = 0.20
    robot.force_offset = np.array([0.0, 0.0, 4.0, 0.0, 0.0, 0.0])  # the estimate's bias
    move = CartesianMove(
        waypoints_world=np.array([[0.307, 0.0, 0.10]]),
        speed_mps=0.05,
        force_limit_N=10.0,
        guarded=True,
    )
    out = arm.move(move)
    assert out.status is MoveStatus.CONTACT, out.reason
    assert out.wrench is not None and out.wrench.force_magnitude_N > 10.0
    # The bias was removed: the table really pushed with more than the limit, not limit - 4 N.
    assert 10.0 < robot.peak_true_force < 12.0
    assert out.peak_force_N == pytest.approx(out.wrench.force_magnitude_N)
    # It stopped at the table, not at the target 10 cm below it.
    assert 0.195 < out.T_world_ee[2, 3] < 0.2
    assert robot.controller is None  # controller stopped
    assert out.waypoints_done == 0
    # The reference advanced at the requested speed: 5 cm/s at 100 Hz is 0.5 mm per tick.
    assert robot.last_controller is not None
    refs = np.array(robot.last_controller.references)
    np.testing.assert_allclose(np.diff(refs[1:6, 2]), -0.0005, atol=1e-9)


def test_guarded_move_in_free_space_reaches_every_waypoint() -> None:
    arm, robot = make_fake_panda_arm()
    wps = np.array([[0.35, 0.05, 0.40], [0.40, 0.05, 0.35]])
    out = arm.move(CartesianMove(waypoints_world=wps, speed_mps=0.2, guarded=True))
    assert out.status is MoveStatus.REACHED and out.waypoints_done == 2
    np.testing.assert_allclose(out.T_world_ee[:3, 3], wps[-1], atol=1e-9)
    assert out.peak_force_N < 1e-9
    assert robot.last_controller is not None
    np.testing.assert_allclose(np.diag(robot.last_controller.impedance), [600.0] * 3 + [30.0] * 3)


class LinkedFT:
    """A wrist sensor that feels the fake robot's contact force (plus an offset)."""

    def __init__(
        self, robot: FakePanda, stop_after: int | None = None, arm: PandaArm | None = None
    ) -> None:
        self.robot = robot
        self.offset = np.array([0.0, 0.0, -2.0, 0.0, 0.0, 0.0])
        self.zero = np.zeros(6)
        self.biased = 0
        self.reads = 0
        self.stop_after = stop_after
        self.arm = arm

    def _raw(self) -> np.ndarray:
        raw: np.ndarray = self.robot.true_force() + self.offset
        return raw

    def read(self) -> Wrench:
        self.reads += 1
        if self.stop_after is not None and self.reads == self.stop_after and self.arm is not None:
            self.arm.stop()
        w = self._raw() - self.zero
        return Wrench(force_N=w[:3], torque_Nm=w[3:])

    def bias(self) -> None:
        self.biased += 1
        self.zero = self._raw()


def test_guarded_move_with_a_force_torque_sensor() -> None:
    _mod, ctrl = fake_panda_py()
    robot = FakePanda("fake")
    robot.surface_z = 0.3
    ft = LinkedFT(robot)
    arm = PandaArm(robot, ctrl, PandaConfig(host="fake"), force_torque=ft)
    out = arm.move(
        CartesianMove(
            waypoints_world=np.array([[0.307, 0.0, 0.2]]), force_limit_N=5.0, guarded=True
        )
    )
    assert out.status is MoveStatus.CONTACT
    assert ft.biased == 1 and ft.reads > 10
    assert 5.0 < robot.peak_true_force < 7.0


def test_stop_ends_a_guarded_move() -> None:
    _mod, ctrl = fake_panda_py()
    robot = FakePanda("fake")
    ft = LinkedFT(robot)
    arm = PandaArm(robot, ctrl, PandaConfig(host="fake"), force_torque=ft)
    ft.arm, ft.stop_after = arm, 20
    out = arm.move(
        CartesianMove(waypoints_world=np.array([[0.307, 0.0, 0.2]]), speed_mps=0.01, guarded=True)
    )
    assert out.status is MoveStatus.STOPPED and out.reason == "stopped"
    assert ft.reads == 20 and robot.controller is None
    assert robot.robot.stops == 1 and robot.recovers == 1


def test_stop_from_another_thread_ends_a_trajectory() -> None:
    arm, robot = make_fake_panda_arm()
    robot.block_moves = True
    result: list[Any] = []
    t = threading.Thread(
        target=lambda: result.append(
            arm.move(CartesianMove(waypoints_world=np.array([[0.4, 0.0, 0.3]])))
        )
    )
    t.start()
    assert robot.moving.wait(10.0)
    assert arm.state().moving
    arm.stop()
    t.join(10.0)
    (out,) = result
    assert out.status is MoveStatus.STOPPED and out.reason == "stopped"
    assert robot.robot.stops == 1 and robot.recovers == 1


def test_reflex_during_a_move_fails_and_recovers() -> None:
    arm, robot = make_fake_panda_arm()
    robot.surface_z = 0.25
    out = arm.move(CartesianMove(waypoints_world=np.array([[0.4, 0.0, 0.1]])))
    assert out.status is MoveStatus.FAILED and "reflex" in out.reason
    assert robot.recovers == 1


def test_guarded_move_that_cannot_reach_fails_after_settling() -> None:
    arm, robot = make_fake_panda_arm(settle_s=0.5)
    robot.surface_z = 0.3
    out = arm.move(
        CartesianMove(
            waypoints_world=np.array([[0.307, 0.0, 0.27]]),
            force_limit_N=MAX_FORCE_LIMIT_N,  # its press on the table stays below this
            guarded=True,
        )
    )
    assert (
        out.status is MoveStatus.FAILED and "not reached" in out.reason and "mm away" in out.reason
    )


def test_robot_error_in_a_guarded_move_is_a_failure() -> None:
    arm, robot = make_fake_panda_arm()
    robot.error = "libfranka: communication_constraints_violation"
    out = arm.move(CartesianMove(waypoints_world=np.array([[0.307, 0.0, 0.4]]), guarded=True))
    assert out.status is MoveStatus.FAILED and "communication_constraints_violation" in out.reason
    assert robot.recovers == 1


def test_home_is_move_to_start() -> None:
    arm, robot = make_fake_panda_arm()
    robot.position = np.array([0.5, 0.2, 0.2])
    out = arm.home()
    assert out.status is MoveStatus.REACHED
    assert robot.moves[-1].get("start") is True
    np.testing.assert_allclose(out.T_world_ee[:3, 3], START_POS)


def test_open_panda_uses_the_library_lazily(fake_modules: None) -> None:
    with open_panda("fake", arm_id="left") as arm:
        assert arm.arm_id == "left"
        assert arm.state().q.shape == (7,)
    with pytest.raises(DeviceError, match="panda unreachable: cannot connect"):
        open_panda("unreachable")


def test_missing_library_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "panda_py", None)
    with pytest.raises(DeviceError, match="panda-python package is not installed"):
        open_panda("172.16.0.2")


@pytest.mark.hardware
def test_real_panda_state_and_home() -> None:
    """Needs INTERSEG_PANDA_HOST and a clear workspace: the arm moves to its start pose."""
    host = os.environ.get("INTERSEG_PANDA_HOST")
    if not host:
        pytest.skip("set INTERSEG_PANDA_HOST")
    with open_panda(host) as arm:
        assert arm.home().status is MoveStatus.REACHED
        assert arm.state().q.shape == (7,)


def test_a_stop_during_home_is_stopped_and_a_robot_error_is_failed() -> None:
    arm, robot = make_fake_panda_arm()

    def stopped_on_the_way(speed_factor: float = 0.2, **kwargs: Any) -> bool:
        arm.stop()  # arm/stop while the arm homes: Robot.stop() preempts the motion
        raise RuntimeError("libfranka: Move command aborted: User stopped")

    robot.move_to_start = stopped_on_the_way  # type: ignore[method-assign]
    assert arm.home().status is MoveStatus.STOPPED

    def reflex(speed_factor: float = 0.2, **kwargs: Any) -> bool:
        raise RuntimeError("libfranka: motion aborted by reflex")

    robot.move_to_start = reflex  # type: ignore[method-assign]
    out = arm.home()
    assert out.status is MoveStatus.FAILED and "reflex" in out.reason
