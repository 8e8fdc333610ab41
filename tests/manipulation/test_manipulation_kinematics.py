"""Panda kinematics: FK against pybullet's Panda, DLS IK round trips and refusals."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from manipulation.kinematics import (
    PANDA_Q_MAX,
    PANDA_Q_MIN,
    PANDA_Q_READY,
    ArmModel,
    PandaKinematics,
)

KIN = PandaKinematics()


def test_fk_matches_pybullet_panda_grasptarget() -> None:
    p = pytest.importorskip("pybullet")
    pybullet_data = pytest.importorskip("pybullet_data")
    from pybullet_utils.bullet_client import BulletClient

    client = BulletClient(connection_mode=p.DIRECT)
    try:
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        robot = client.loadURDF("franka_panda/panda.urdf", useFixedBase=True)
        rng = np.random.default_rng(0)
        for _ in range(20):
            q = rng.uniform(PANDA_Q_MIN, PANDA_Q_MAX)
            for j in range(7):
                client.resetJointState(robot, j, q[j])
            link = client.getLinkState(robot, 11, computeForwardKinematics=True)
            R = np.array(client.getMatrixFromQuaternion(link[5])).reshape(3, 3)
            T = KIN.fk(q)
            np.testing.assert_allclose(T[:3, 3], link[4], atol=1e-6)
            np.testing.assert_allclose(T[:3, :3], R, atol=1e-6)
    finally:
        client.disconnect()


def test_jacobian_matches_finite_differences() -> None:
    q = PANDA_Q_READY + 0.1
    J, T = KIN.jacobian(q)
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        T2 = KIN.fk(q + dq)
        np.testing.assert_allclose((T2[:3, 3] - T[:3, 3]) / eps, J[:3, i], atol=1e-5)
        # angular part: d(z axis)/dq_i = w_i × z
        dz = (T2[:3, 2] - T[:3, 2]) / eps
        np.testing.assert_allclose(dz, np.cross(J[3:, i], T[:3, 2]), atol=1e-5)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    r=st.floats(0.3, 0.65),
    angle=st.floats(-np.pi / 3, np.pi / 3),
    z=st.floats(0.03, 0.45),
)
def test_ik_round_trip_pointing_down(r: float, angle: float, z: float) -> None:
    x = np.array([r * np.cos(angle), r * np.sin(angle), z])
    res = KIN.ik(x)
    assert res.success, res
    T = KIN.fk(res.q)
    np.testing.assert_allclose(T[:3, 3], x, atol=1e-3)
    assert T[2, 2] < -0.999  # tool z axis points down
    assert np.all(res.q >= PANDA_Q_MIN - 1e-12) and np.all(res.q <= PANDA_Q_MAX + 1e-12)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.lists(st.floats(0.15, 0.85), min_size=7, max_size=7))
def test_ik_recovers_poses_of_random_configurations(fractions: list[float]) -> None:
    q_true = PANDA_Q_MIN + np.asarray(fractions) * (PANDA_Q_MAX - PANDA_Q_MIN)
    T_true = KIN.fk(q_true)
    res = KIN.ik(T_true[:3, 3], T_true[:3, 2])
    assert res.success, res
    T = KIN.fk(res.q)
    np.testing.assert_allclose(T[:3, 3], T_true[:3, 3], atol=1e-3)
    assert float(np.dot(T[:3, 2], T_true[:3, 2])) > np.cos(0.02)


@pytest.mark.parametrize(
    "x",
    [(1.3, 0.0, 0.1), (0.0, 0.0, 1.6), (0.5, 0.0, -0.6), (-1.0, 0.8, 0.2)],
)
def test_ik_rejects_far_targets(x: tuple[float, float, float]) -> None:
    arm = ArmModel("arm0", np.eye(4))
    res = arm.ik_world(np.array(x))
    assert not res.success
    assert res.position_error_m > 0.05


def test_base_pose_is_recovered_from_reported_state() -> None:
    T_world_base = np.eye(4)
    c, s = np.cos(0.7), np.sin(0.7)
    T_world_base[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T_world_base[:3, 3] = [-0.4, 0.3, 0.62]
    q = PANDA_Q_READY + np.array([0.2, -0.1, 0.1, 0.3, 0.0, -0.2, 0.1])
    T_world_ee = T_world_base @ KIN.fk(q)
    arm = ArmModel.from_state("arm0", q, T_world_ee)
    np.testing.assert_allclose(arm.T_world_base, T_world_base, atol=1e-9)
    # the recovered arm reaches a world point in front of it
    target = T_world_base[:3, :3] @ np.array([0.5, 0.1, 0.05]) + T_world_base[:3, 3]
    res = arm.ik_world(target)
    assert res.success
    np.testing.assert_allclose(arm.fk_world(res.q)[:3, 3], target, atol=1e-3)


@pytest.mark.slow
@settings(max_examples=20, deadline=None, derandomize=True)
@given(st.lists(st.floats(0.2, 0.8), min_size=7, max_size=7))
def test_full_orientation_ik_recovers_random_poses(fractions: list[float]) -> None:
    q_true = PANDA_Q_MIN + np.asarray(fractions) * (PANDA_Q_MAX - PANDA_Q_MIN)
    T_true = KIN.fk(q_true)
    res = KIN.ik(T_true[:3, 3], R_base=T_true[:3, :3])
    assert res.success, res
    T = KIN.fk(res.q)
    np.testing.assert_allclose(T[:3, 3], T_true[:3, 3], atol=1e-3)
    np.testing.assert_allclose(T[:3, :3], T_true[:3, :3], atol=0.03)


def test_full_orientation_ik_rejects_a_pose_the_wrist_cannot_turn_to() -> None:
    # the tool pointing straight up, 20 cm below the base plane: out of reach
    res = KIN.ik(np.array([0.1, 0.0, -0.2]), R_base=np.eye(3))
    assert not res.success
