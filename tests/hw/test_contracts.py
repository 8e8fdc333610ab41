"""Contract tests: every implementation of a device interface behaves the same way.

Run over the fakes, the replay head and (when its module is importable) the pybullet twin;
real drivers add themselves through ``hw_contract_factories`` as they become runnable here.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bus.errors import InputError
from bus.messages import CartesianMove, MoveStatus, RgbdFrame
from hw.fakes import FakeArm, FakeForceTorque, FakeHead
from hw.interfaces import Arm, ForceTorque, Head
from hw.pcd import write_pcd

HAVE_TWIN = importlib.util.find_spec("sim.twin") is not None


@contextmanager
def _twin() -> Iterator[Any]:
    from sim.scene_file import load_scene
    from sim.twin import Twin

    scene_path = Path(__file__).resolve().parents[2] / "sim" / "scenes" / "default.yaml"
    with Twin(load_scene(scene_path)) as twin:
        yield twin


@contextmanager
def _fake_head(tmp: Path) -> Iterator[Head]:
    yield FakeHead()


@contextmanager
def _replay_head(tmp: Path) -> Iterator[Head]:
    from hw.replay import ReplayHead

    h, w = 6, 8
    v, u = np.mgrid[0:h, 0:w]
    z = np.full(h * w, 1.0, np.float32)
    write_pcd(
        tmp / "r.pcd",
        {
            "x": ((u.ravel() - 3.5) / 10).astype(np.float32),
            "y": ((v.ravel() - 2.5) / 10).astype(np.float32),
            "z": z,
            "rgb": np.full(h * w, 0x00FF0000, np.uint32),
        },
        width=w,
        height=h,
    )
    yield ReplayHead([tmp / "r.pcd"])


@contextmanager
def _twin_head(tmp: Path) -> Iterator[Head]:
    with _twin() as twin:
        yield twin.head


@contextmanager
def _stereo_head(tmp: Path) -> Iterator[Head]:
    from hw.stereo import open_stereo_head
    from hw.stereo_synthetic import write_synthetic_recording

    rec = write_synthetic_recording(tmp / "stereo")
    with open_stereo_head(rec.calibration_path, rec.left_pattern, rec.right_pattern) as head:
        yield head


HEADS: list[Any] = [_fake_head, _replay_head, _stereo_head]
if HAVE_TWIN:
    HEADS.append(pytest.param(_twin_head, marks=pytest.mark.sim))


@pytest.mark.slow
@pytest.mark.parametrize("make", HEADS)
def test_head_contract(
    make: Callable[[Path], AbstractContextManager[Head]], tmp_path: Path
) -> None:
    with make(tmp_path) as head:
        assert isinstance(head, Head)
        a = head.capture()
        b = head.capture()
        assert isinstance(a, RgbdFrame)
        h, w = a.shape
        assert a.depth.shape == (h, w) and a.depth.dtype == np.float32
        assert np.isfinite(a.depth).all() and (a.depth >= 0).all() and (a.depth > 0).any()
        assert a.K[2, 2] == 1.0 and a.K[0, 0] > 0
        np.testing.assert_allclose(
            a.T_world_cam[:3, :3] @ a.T_world_cam[:3, :3].T, np.eye(3), atol=1e-6
        )
        assert b.stamp_s >= a.stamp_s
        head.look_at(np.array([0.5, 0.0, 0.6]))
        # a target no head could aim at is refused by every head, fixed ones too
        for bad in ([1e308, 0.0, 0.6], [-1e308, -1e308, -1e308], [np.nan, 0.0, 0.6]):
            with pytest.raises(InputError, match="target_world"):
                head.look_at(np.array(bad))


@contextmanager
def _fake_arm(tmp: Path) -> Iterator[tuple[Arm, ForceTorque, float, tuple[float, float]]]:
    ft = FakeForceTorque()
    yield FakeArm(contact_z=0.05, ft=ft, workspace_min=(0.2, -0.5, 0.0)), ft, 0.05, (0.5, 0.1)


@contextmanager
def _twin_arm(tmp: Path) -> Iterator[tuple[Arm, ForceTorque, float, tuple[float, float]]]:
    from sim.panda import ARM_BASE_XY

    with _twin() as twin:
        probe = (ARM_BASE_XY[0] + 0.45, ARM_BASE_XY[1] + 0.25)
        yield twin.arm, twin.ft, float(twin.config.table_top_z_m), probe


@contextmanager
def _panda_arm(tmp: Path) -> Iterator[tuple[Arm, ForceTorque, float, tuple[float, float]]]:
    from test_panda import LinkedFT, make_fake_panda_arm  # the fake panda_py of its tests

    arm, robot = make_fake_panda_arm()
    robot.surface_z = 0.05
    yield arm, LinkedFT(robot), 0.05, (0.5, 0.1)


ARMS: list[Any] = [_fake_arm, _panda_arm]
if HAVE_TWIN:
    ARMS.append(pytest.param(_twin_arm, marks=pytest.mark.sim))


@pytest.mark.slow
@pytest.mark.parametrize("make", ARMS)
def test_arm_contract(
    make: Callable[
        [Path], AbstractContextManager[tuple[Arm, ForceTorque, float, tuple[float, float]]]
    ],
    tmp_path: Path,
) -> None:
    with make(tmp_path) as (arm, ft, surface_z, probe_xy):
        assert isinstance(arm, Arm) and isinstance(ft, ForceTorque)
        start = arm.state()
        assert start.T_world_ee.shape == (4, 4) and start.arm_id == arm.arm_id
        # a reachable free-space move is reached
        target = start.T_world_ee[:3, 3] + np.array([0.0, 0.05, 0.0])
        out = arm.move(CartesianMove(target[None, :], speed_mps=0.3))
        assert out.status is MoveStatus.REACHED, out.reason
        np.testing.assert_allclose(arm.state().T_world_ee[:3, 3], target, atol=0.01)
        # a waypoint far outside the workspace is refused before moving
        before = arm.state().T_world_ee[:3, 3]
        out = arm.move(CartesianMove(np.array([[5.0, 5.0, 5.0]])))
        assert out.status is MoveStatus.FAILED and out.reason
        np.testing.assert_allclose(arm.state().T_world_ee[:3, 3], before, atol=0.005)
        # a guarded move down onto the surface stops on contact, near its force limit
        ft.bias()
        above = np.array([probe_xy[0], probe_xy[1], surface_z + 0.10])
        assert arm.move(CartesianMove(above[None, :], speed_mps=0.3)).status is MoveStatus.REACHED
        down = np.array([[probe_xy[0], probe_xy[1], surface_z - 0.02]])
        out = arm.move(CartesianMove(down, speed_mps=0.05, force_limit_N=10.0, guarded=True))
        assert out.status is MoveStatus.CONTACT, out.reason
        assert out.wrench is not None and out.peak_force_N > 10.0
        assert out.peak_force_N < 60.0
        assert arm.state().T_world_ee[2, 3] > surface_z - 0.03
        # home is reached
        assert arm.home().status is MoveStatus.REACHED


@contextmanager
def _fake_ft() -> Iterator[ForceTorque]:
    ft = FakeForceTorque()
    ft.set_raw(np.array([0.5, -0.2, 3.0]))
    yield ft


@contextmanager
def _netft() -> Iterator[ForceTorque]:
    from hw.netft import loopback_netft

    with loopback_netft() as (sensor, _box):
        yield sensor


@contextmanager
def _twin_ft() -> Iterator[ForceTorque]:
    with _twin() as twin:
        yield twin.ft


FTS: list[Any] = [_fake_ft, _netft]
if HAVE_TWIN:
    FTS.append(pytest.param(_twin_ft, marks=pytest.mark.sim))


@pytest.mark.slow
@pytest.mark.parametrize("make", FTS)
def test_ft_contract(make: Callable[[], AbstractContextManager[ForceTorque]]) -> None:
    with make() as ft:
        assert isinstance(ft, ForceTorque)
        w = ft.read()
        assert w.force_N.shape == (3,) and w.torque_Nm.shape == (3,)
        assert np.isfinite(w.force_N).all() and np.isfinite(w.torque_Nm).all()
        ft.bias()
        np.testing.assert_allclose(ft.read().force_N, 0.0, atol=0.5)
