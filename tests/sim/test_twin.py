"""The pybullet twin: camera geometry, labels, pushes, guarded moves, F/T, reset, stereo."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from bus.errors import ConfigError
from bus.messages import CartesianMove, MoveStatus
from hw.interfaces import Arm, ForceTorque, Head
from sim.panda import ARM_BASE_XY, DOWN_XYZW, HOME_Q, Kinematics
from sim.scene import TABLE_TOP_Z_M, ObjectSpec, Scene, default_scene_path
from sim.scene_file import load_scene
from sim.twin import Twin
from sim.twin_config import DepthSource, TwinConfig

pytestmark = pytest.mark.sim

TOP = TABLE_TOP_Z_M


@pytest.fixture(scope="module")
def module_twin() -> Iterator[Twin]:
    """A lockstep twin: time only passes during moves and run_for, so results replay."""
    config = TwinConfig(idle_speed_factor=0.0)
    with Twin(load_scene(default_scene_path()), config=config) as twin:
        yield twin


@pytest.fixture
def twin(module_twin: Twin) -> Twin:
    """The default scene, freshly reset (red and blue 6 cm boxes touching along x)."""
    module_twin.reset(load_scene(default_scene_path()))
    return module_twin


def _move(twin: Twin, *pts: tuple[float, float, float], **kw: object) -> MoveStatus:
    out = twin.arm.move(CartesianMove(np.array(pts, dtype=np.float64), **kw))  # type: ignore[arg-type]
    return out.status


@pytest.mark.slow
def test_devices_implement_the_hw_protocols(twin: Twin) -> None:
    assert isinstance(twin.head, Head)
    assert isinstance(twin.arm, Arm)
    assert isinstance(twin.ft, ForceTorque)


@pytest.mark.slow
def test_capture_shapes_dtypes_and_labels_match_the_objects(twin: Twin) -> None:
    frame = twin.head.capture()
    assert frame.rgb.shape == (480, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (480, 640) and frame.depth.dtype == np.float32
    assert frame.labels is not None and frame.labels.dtype == np.int32
    gt = twin.ground_truth()
    assert [o.label for o in gt.objects] == [1, 2, 3, 4]
    assert set(np.unique(frame.labels)) == {0, 1, 2, 3, 4}
    # every object's pixels back-project (through K, depth and T_world_cam) onto that object
    v, u = np.nonzero(frame.labels > 0)
    z = frame.depth[v, u].astype(np.float64)
    rays = np.linalg.inv(frame.K) @ np.vstack([u, v, np.ones_like(u)])
    pts_world = (frame.T_world_cam[:3, :3] @ (rays * z) + frame.T_world_cam[:3, 3:4]).T
    for obj in gt.objects:
        mine = pts_world[frame.labels[v, u] == obj.label]
        assert len(mine) > 300
        dist = np.linalg.norm(mine - obj.T_world_obj[:3, 3], axis=1)
        assert np.percentile(dist, 99) < 0.06, obj  # within a 7 cm box's half-diagonal
    # the object's colour is what the scene asked for (red box = label 1)
    red = frame.rgb[frame.labels == 1].astype(float).mean(axis=0)
    assert red[0] > 1.5 * red[1] and red[0] > 1.5 * red[2]


@pytest.mark.slow
def test_depth_matches_the_table_plane(twin: Twin) -> None:
    frame = twin.head.capture()
    assert frame.labels is not None
    K, T = frame.K, frame.T_world_cam
    vv, uu = np.mgrid[0:480:8, 0:640:8]
    rays_cam = np.linalg.inv(K) @ np.vstack([uu.ravel(), vv.ravel(), np.ones(uu.size)])
    rays_world = T[:3, :3] @ rays_cam
    t = (TOP - T[2, 3]) / rays_world[2]  # ray parameter = depth along the optical axis
    hit = T[:3, 3:4] + rays_world * t
    on_table = (t > 0) & (hit[0] > -0.2) & (hit[0] < 1.05) & (np.abs(hit[1]) < 0.65)
    free = frame.labels[vv.ravel(), uu.ravel()] == 0
    sel = on_table & free
    assert sel.sum() > 1500
    measured = frame.depth[vv.ravel()[sel], uu.ravel()[sel]]
    np.testing.assert_allclose(measured, t[sel], atol=0.004)


@pytest.mark.slow
def test_a_cartesian_push_slides_an_object_10cm_without_toppling_it(twin: Twin) -> None:
    before = twin.ground_truth().objects
    assert _move(twin, (0.5, 0.09, TOP + 0.15), (0.5, 0.09, TOP + 0.035), speed_mps=0.3) is (
        MoveStatus.REACHED
    )
    out = twin.arm.move(CartesianMove(np.array([[0.5, -0.1, TOP + 0.035]]), speed_mps=0.1))
    assert out.status is MoveStatus.REACHED, out.reason
    assert out.peak_force_N > 0.2  # it did touch something
    assert twin.arm.home().status is MoveStatus.REACHED
    twin.run_for(0.3)
    after = twin.ground_truth().objects
    red0, red1 = before[0].T_world_obj, after[0].T_world_obj
    moved = red1[:3, 3] - red0[:3, 3]
    assert moved[1] < -0.10 and abs(moved[0]) < 0.03  # slid along the push
    assert abs(moved[2]) < 0.005 and red1[2, 2] > 0.98  # on its base, upright
    blue_moved = after[1].T_world_obj[:3, 3] - before[1].T_world_obj[:3, 3]
    assert np.linalg.norm(blue_moved) < 0.02  # its neighbour stayed


@pytest.mark.slow
def test_a_guarded_move_onto_an_obstacle_stops_on_contact(twin: Twin) -> None:
    blue = twin.ground_truth().objects[1].T_world_obj[:3, 3]
    assert _move(twin, (blue[0], blue[1], TOP + 0.2), speed_mps=0.3) is MoveStatus.REACHED
    limit = 12.0
    out = twin.arm.move(
        CartesianMove(
            np.array([[blue[0], blue[1], TOP + 0.01]]),
            speed_mps=0.05,
            guarded=True,
            force_limit_N=limit,
        )
    )
    assert out.status is MoveStatus.CONTACT, out.reason
    assert out.wrench is not None and out.waypoints_done == 0
    assert limit < out.peak_force_N < 1.5 * limit
    # it stopped on the box top (6 cm) with the finger tips, not inside it
    tip_z = out.T_world_ee[2, 3] - 0.011
    assert TOP + 0.055 < tip_z < TOP + 0.07
    # and backed off: the arm is not left pressing with more than the limit
    twin.run_for(0.2)
    now = twin.ft.read().force_N
    assert np.linalg.norm(now - out.wrench.force_N) < 2 * limit


@pytest.mark.slow
def test_an_unguarded_move_through_free_space_reaches_every_waypoint(twin: Twin) -> None:
    # (a repeated waypoint included: it must neither stall nor fail the move)
    pts = np.array([[0.4, -0.25, TOP + 0.3], [0.4, -0.25, TOP + 0.3], [0.45, 0.25, TOP + 0.25]])
    out = twin.arm.move(CartesianMove(pts, speed_mps=0.4))
    assert out.status is MoveStatus.REACHED and out.waypoints_done == 3
    np.testing.assert_allclose(out.T_world_ee[:3, 3], pts[-1], atol=0.005)
    assert out.T_world_ee[2, 2] < -0.99  # pointing down


@pytest.mark.slow
def test_a_move_from_home_reaches_a_pose_where_pybullet_ik_stalls(twin: Twin) -> None:
    # pybullet's null-space IK stops 1.2 cm short of this reachable pose pointing down (seed 90's
    # approach failed on it even from home); ik_finish (on) finishes it by damped least squares
    point = (0.281, -0.367, TOP + 0.206)
    kin = Kinematics((ARM_BASE_XY[0], ARM_BASE_XY[1], twin.config.table_top_z_m), finish=True)
    try:
        _, pos_err, rot_err = kin.ik(np.array(point), np.array(DOWN_XYZW), np.array(HOME_Q))
    finally:
        kin.close()
    assert pos_err < 5e-4 and rot_err < 5e-3
    assert twin.arm.home().status is MoveStatus.REACHED
    out = twin.arm.move(CartesianMove(np.array([point]), speed_mps=0.2))
    assert out.status is MoveStatus.REACHED, out.reason
    np.testing.assert_allclose(out.T_world_ee[:3, 3], point, atol=0.005)
    config = TwinConfig(idle_speed_factor=0.0, ik_finish=False)
    with Twin(load_scene(default_scene_path()), config=config) as stalling:
        assert stalling.arm.home().status is MoveStatus.REACHED
        out = stalling.arm.move(CartesianMove(np.array([point]), speed_mps=0.2))
        assert out.status is MoveStatus.FAILED and "IK misses" in out.reason


@pytest.mark.slow
@pytest.mark.parametrize(
    ("point", "why"),
    [((1.3, 0.0, TOP + 0.2), "out of reach"), ((0.5, 0.0, TOP - 0.1), "below the workspace")],
)
def test_unreachable_waypoints_fail_before_moving(
    twin: Twin, point: tuple[float, float, float], why: str
) -> None:
    q0 = twin.arm.state().q
    out = twin.arm.move(CartesianMove(np.array([[0.5, 0.0, TOP + 0.2], point])))
    assert out.status is MoveStatus.FAILED and why in out.reason and "waypoint 1" in out.reason
    np.testing.assert_allclose(twin.arm.state().q, q0, atol=1e-3)


@pytest.mark.slow
def test_home_leaves_the_camera_view(twin: Twin) -> None:
    empty = twin.head.capture().depth
    assert _move(twin, (0.45, -0.25, TOP + 0.2), speed_mps=0.4) is MoveStatus.REACHED
    in_view = twin.head.capture().depth
    assert np.mean(np.abs(in_view - empty) > 0.01) > 0.01  # the arm shows
    assert twin.arm.home().status is MoveStatus.REACHED
    back = twin.head.capture().depth
    assert np.mean(np.abs(back - empty) > 0.01) < 0.001  # (object edges may shift a pixel)


def test_force_torque_bias_and_rate(twin: Twin) -> None:
    twin.ft.bias()
    w0 = twin.ft.read()
    assert w0.force_magnitude_N < 0.05
    twin.run_for(0.1)
    w1 = twin.ft.read()
    assert w1.stamp_s - w0.stamp_s >= 0.1 - 1e-9  # a new reading every 1/240 s
    assert w1.force_magnitude_N < 0.5  # the arm at rest


@pytest.mark.slow
def test_stop_ends_a_move(twin: Twin) -> None:
    import threading

    outcomes = []
    # ~80 s simulated: still moving when the stop comes, however late a loaded machine
    # schedules this thread
    slow = CartesianMove(np.array([[0.45, 0.3, TOP + 0.3]]), speed_mps=0.005)
    mover = threading.Thread(target=lambda: outcomes.append(twin.arm.move(slow)))
    mover.start()
    while not twin.arm.state().moving and mover.is_alive():
        twin.run_for(0.01)
    twin.arm.stop()
    mover.join()
    (out,) = outcomes
    assert out.status is MoveStatus.STOPPED and out.reason == "stopped"
    assert not twin.arm.state().moving


@pytest.mark.slow
def test_reset_loads_a_new_scene_and_keeps_the_old_on_error(twin: Twin, tmp_path: Path) -> None:
    one = Scene((ObjectSpec("pybullet_data:cube_small.urdf", (0.6, 0.0), scale=1.4),), name="one")
    twin.reset(one)
    assert [o.label for o in twin.ground_truth().objects] == [1]
    labels = twin.head.capture().labels
    assert labels is not None and set(np.unique(labels)) == {0, 1}
    bad_urdf = tmp_path / "broken.urdf"
    bad_urdf.write_text("<robot><link name='x'><visual><geometry><mesh filename='no.obj'/>")
    bad = Scene((ObjectSpec(str(bad_urdf), (0.5, 0.0)),), source="bad.yaml")
    with pytest.raises(ConfigError, match=r"bad.yaml: objects\[0\].urdf: .*failed to load"):
        twin.reset(bad)
    assert twin.scene.name == "one" and len(twin.ground_truth().objects) == 1


@pytest.mark.slow
def test_a_tilted_object_is_laid_on_the_table_as_tilted(twin: Twin) -> None:
    from scipy.spatial.transform import Rotation

    tilt = tuple(Rotation.from_euler("x", 90, degrees=True).as_quat())
    box = ObjectSpec("pybullet_data:cube_small.urdf", (0.6, 0.0), 30.0, scale=1.4)
    lying = ObjectSpec(
        "pybullet_data:cube_small.urdf",
        (0.6, 0.2),
        30.0,
        scale=1.4,
        tilt_xyzw=tilt,  # type: ignore[arg-type]
    )
    twin.reset(Scene((box, lying), name="tilt"))
    twin.run_for(0.3)
    want = Rotation.from_euler("z", 30, degrees=True) * Rotation.from_quat(tilt)
    got = Rotation.from_matrix(twin.object_pose(2)[:3, :3])
    assert (want.inv() * got).magnitude() < np.radians(3)
    upright = Rotation.from_matrix(twin.object_pose(1)[:3, :3])
    assert (Rotation.from_euler("z", 30, degrees=True).inv() * upright).magnitude() < np.radians(3)
    # both rest on the table: a cube's centre at half its size whichever face is down
    assert twin.object_pose(2)[2, 3] == pytest.approx(twin.object_pose(1)[2, 3], abs=0.003)


@pytest.mark.slow
def test_ycb_models_get_real_masses_and_colours(data_root: Path) -> None:
    scene = Scene(
        (
            ObjectSpec("ycb:004_sugar_box", (0.55, 0.0)),
            ObjectSpec("ycb:077_rubiks_cube", (0.55, 0.15)),
        )
    )
    with (
        Twin(scene, config=TwinConfig(models_dir=str(data_root / "ycb"))) as twin,
        twin.locked() as c,
    ):
        assert c.getDynamicsInfo(twin.objects[0], -1)[0] == pytest.approx(0.51)
        assert c.getDynamicsInfo(twin.objects[1], -1)[0] == pytest.approx(0.09)
        colour = c.getVisualShapeData(twin.objects[0])[0][7]
        assert colour[:3] != (1.0, 1.0, 1.0)  # untextured: recoloured


@pytest.mark.slow
def test_stereo_pair_depth_from_sgbm() -> None:
    cfg = TwinConfig(depth_source=DepthSource.STEREO)
    with Twin(load_scene(default_scene_path()), config=cfg) as twin:
        pair = twin.head.capture_stereo()
        frame = twin.head.capture()
    assert pair.left_rgb.shape == pair.right_rgb.shape == (480, 640, 3)
    assert not np.array_equal(pair.left_rgb, pair.right_rgb)
    valid = (frame.depth > 0) & (pair.depth_true > 0)
    assert valid.mean() > 0.4
    rel = np.abs(frame.depth[valid] - pair.depth_true[valid]) / pair.depth_true[valid]
    assert np.median(rel) < 0.02


@pytest.mark.slow
def test_the_same_scene_and_moves_give_the_same_result(twin: Twin) -> None:
    def episode() -> np.ndarray:
        twin.reset()
        _move(twin, (0.5, 0.09, TOP + 0.15), (0.5, 0.09, TOP + 0.035), speed_mps=0.3)
        _move(twin, (0.5, -0.05, TOP + 0.035), speed_mps=0.1)
        return twin.object_pose(1)

    np.testing.assert_allclose(episode(), episode(), atol=1e-6)


def test_run_for_counts_from_the_end_of_the_step_in_progress(twin: Twin) -> None:
    """A move ends inside the step that reached its target, before the step advances the
    world: a run_for called at once must not count that step's advance as its own."""
    import threading
    import time

    n = 24  # run for 24.5 steps: 25 (half a step: rounding cannot decide)
    t0 = twin.sim_time_s
    inside = threading.Event()

    def step_in_progress() -> None:
        with twin.locked():  # as the physics thread holds the lock while it steps
            inside.set()
            time.sleep(0.2)
            twin.step()

    th = threading.Thread(target=step_in_progress)
    th.start()
    inside.wait()
    twin.run_for((n + 0.5) * twin.dt_s)
    th.join()
    assert round((twin.sim_time_s - t0) / twin.dt_s) == 1 + (n + 1)  # that step, then 25


@pytest.mark.slow
def test_look_at_turns_the_camera(twin: Twin) -> None:
    target = np.array([0.7, 0.2, TOP])
    twin.head.look_at(target)
    try:
        frame = twin.head.capture()
        T = frame.T_world_cam
        forward = (target - T[:3, 3]) / np.linalg.norm(target - T[:3, 3])
        np.testing.assert_allclose(T[:3, 2], forward, atol=1e-9)
        assert T[2, 1] < 0  # image y (down) points down in the world
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    finally:
        twin.head.look_at(np.array(twin.scene.camera.target, dtype=np.float64))


@pytest.mark.slow
def test_a_move_with_a_given_orientation_ends_in_it(twin: Twin) -> None:
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_euler("xyz", [np.pi, 0.0, 0.6]).as_quat()
    move = CartesianMove(
        np.array([[0.45, 0.1, TOP + 0.25]]), orientations_xyzw=quat[None, :], speed_mps=0.3
    )
    out = twin.arm.move(move)
    assert out.status is MoveStatus.REACHED, out.reason
    err = Rotation.from_matrix(out.T_world_ee[:3, :3]).inv() * Rotation.from_quat(quat)
    assert err.magnitude() < 0.02


def test_mesh_volume_of_convex_parts(tmp_path: Path) -> None:
    from sim.bodies import mesh_volume_m3

    def cube(offset: float) -> str:
        corners = [(x + offset, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
        return "\n".join(f"v {x} {y} {z}" for x, y, z in corners)

    faces = "f {0} {1} {2}\nf {3} {4} {5}\nf {6} {7} {0}\nf {1} {3} {5}"
    text = "o a\n" + cube(0.0) + "\n" + faces.format(*range(1, 9)) + "\n"
    text += "o b\n" + cube(3.0) + "\n" + faces.format(*range(9, 17)) + "\n"
    (tmp_path / "m.obj").write_text(text)
    vol = mesh_volume_m3(tmp_path / "m.obj", np.array([0.1, 0.1, 0.1]))
    assert vol == pytest.approx(2 * 0.001)  # two 10 cm cubes, not their 40 cm-long hull


@pytest.mark.slow
def test_unknown_masses_come_from_volume_and_density(tmp_path: Path) -> None:
    # a 10 cm box URDF with an exporter's 1 kg / unit-inertia placeholder
    (tmp_path / "box.urdf").write_text(
        "<robot name='box'><link name='b'><inertial><mass value='1.0'/>"
        "<inertia ixx='1.0' ixy='0' ixz='0' iyy='1.0' iyz='0' izz='1.0'/></inertial>"
        "<visual><geometry><box size='0.1 0.1 0.1'/></geometry></visual>"
        "<collision><geometry><box size='0.1 0.1 0.1'/></geometry></collision></link></robot>"
    )
    scene = Scene(
        (
            ObjectSpec("box.urdf", (0.55, 0.0)),
            ObjectSpec("pybullet_data:cube_small.urdf", (0.55, 0.2), scale=2.0),
        ),
        base_dir=str(tmp_path),
    )
    config = TwinConfig(default_density_kg_m3=300.0, idle_speed_factor=0.0)
    with Twin(scene, config=config) as twin, twin.locked() as c:
        assert c.getDynamicsInfo(twin.objects[0], -1)[0] == pytest.approx(0.3)  # 1e-3 m³
        # a real URDF mass scales with the volume: 0.1 kg × 2³
        assert c.getDynamicsInfo(twin.objects[1], -1)[0] == pytest.approx(0.8)
        inertia = c.getDynamicsInfo(twin.objects[0], -1)[2]
        np.testing.assert_allclose(inertia, [0.3 * 0.02 / 12] * 3, rtol=0.05)


@pytest.mark.slow
def test_an_empty_table(tmp_path: Path) -> None:
    with Twin(Scene(()), config=TwinConfig(idle_speed_factor=0.0)) as twin:
        frame = twin.head.capture()
        assert frame.labels is not None and not frame.labels.any()
        assert twin.ground_truth().objects == []


@pytest.mark.slow
def test_a_scene_with_a_missing_model_fails_cleanly_and_close_is_idempotent() -> None:
    with pytest.raises(ConfigError, match=r"objects\[0\].urdf: model 'pybullet_data:nope.urdf'"):
        Twin(Scene((ObjectSpec("pybullet_data:nope.urdf", (0.5, 0.0)),)))
    twin = Twin(Scene(()))
    twin.close()
    twin.close()
