"""Push planning: workspace, view, distance, arm choice and refusals."""

from __future__ import annotations

import manip_scene
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from manipulation.planner import (
    PushConfig,
    PushRefusedError,
    PushTarget,
    Stage,
    plan_push,
)

WS = manip_scene.table()
CAM = manip_scene.camera()


def cube(x: float, y: float, size: float = 0.06, height: float = 0.08) -> PushTarget:
    return PushTarget.from_centroid(np.array([x, y, height / 2]), np.array([size, size, height]))


def test_push_heads_for_the_centre_and_follows_the_stages() -> None:
    target = cube(0.4, 0.25)
    plan = plan_push(target, [manip_scene.arm()], WS, CAM)
    assert [m.stage for m in plan.moves] == list(Stage)
    to_centre = WS.centre_world[:2] - target.centre_world[:2]
    d = plan.push_vector_world[:2] / np.linalg.norm(plan.push_vector_world[:2])
    assert float(d @ to_centre / np.linalg.norm(to_centre)) > 0.999
    assert np.linalg.norm(plan.push_vector_world) == pytest.approx(0.15)
    approach, lower, push, lift, retreat = (m.move for m in plan.moves)
    assert approach is not None and lower is not None and push is not None and lift is not None
    # well above the object, then down beside it (behind it along the push), guarded
    assert approach.waypoints_world[0, 2] >= target.max_world[2] + 0.09
    start = lower.waypoints_world[0]
    assert start[2] < target.max_world[2]
    behind = (target.centre_world[:2] - start[:2]) @ d
    assert behind > target.half_extent_m[0]
    assert lower.guarded and push.guarded
    assert lower.force_limit_N < push.force_limit_N
    # lift straight up at the end of the push; the retreat is out of the camera's view
    np.testing.assert_allclose(lift.waypoints_world[0, :2], push.waypoints_world[0, :2])
    assert lift.waypoints_world[0, 2] == pytest.approx(plan.safe_z_m)
    if retreat is not None:
        assert not CAM.in_view(retreat.waypoints_world).any()
    assert CAM.in_view(plan.predicted_end_world[None, :]).all()


def test_push_near_the_table_edge_keeps_the_object_on_the_table() -> None:
    # the central point lies beyond the edge: the planner must turn the push
    cfg = PushConfig(central_point_world=np.array([0.5, 1.0, 0.0]))
    target = cube(0.5, 0.35)
    plan = plan_push(target, [manip_scene.arm()], WS, CAM, cfg)
    assert plan.deviation_rad > 0
    end = target.corners(plan.push_vector_world)
    assert np.all(end[:, 1] <= WS.max_world[1] - cfg.table_margin_m)


@settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    x=st.floats(0.2, 0.9),
    y=st.floats(-0.45, 0.45),
    size=st.floats(0.03, 0.15),
    height=st.floats(0.02, 0.25),
    distance=st.floats(0.10, 0.20),
    base_y=st.floats(-0.3, 0.3),
)
@pytest.mark.slow
def test_plans_never_leave_the_workspace_and_keep_the_object_in_view(
    x: float, y: float, size: float, height: float, distance: float, base_y: float
) -> None:
    target = cube(x, y, size, height)
    cfg = PushConfig(push_distance_m=distance)
    try:
        plan = plan_push(target, [manip_scene.arm(y=base_y)], WS, CAM, cfg)
    except PushRefusedError as exc:
        assert str(exc)
        return
    for p in plan.waypoints():
        assert WS.violation(p) is None, p
    end = target.corners(plan.push_vector_world)
    assert CAM.in_view(end, cfg.image_margin_px).all()
    assert np.all(end[:, :2] >= WS.min_world[:2]) and np.all(end[:, :2] <= WS.max_world[:2])
    assert np.linalg.norm(plan.push_vector_world) == pytest.approx(distance)


@pytest.mark.slow
def test_best_placed_arm_is_chosen() -> None:
    left = manip_scene.arm("left", x=0.0, y=0.5, yaw=-0.6)
    right = manip_scene.arm("right", x=0.0, y=-0.5, yaw=0.6)
    assert plan_push(cube(0.7, 0.35), [right, left], WS, CAM).arm_id == "left"
    assert plan_push(cube(0.7, -0.35), [left, right], WS, CAM).arm_id == "right"


def test_unreachable_target_is_refused() -> None:
    far_arm = manip_scene.arm(x=-0.9)
    with pytest.raises(PushRefusedError, match="not reachable") as refused:
        plan_push(cube(0.8, 0.0), [far_arm], WS, CAM)
    # nothing but the distance stands in the way: the object is out of reach
    assert refused.value.beyond_reach


def test_a_pose_no_joint_configuration_reaches_is_beyond_reach() -> None:
    """A point near enough that IK is tried, but which no configuration reaches with the hand
    turned as the push needs, is out of the arm's reach too (the planner then refuses with
    ``beyond_reach``), unlike an obstacle or the view."""
    from types import SimpleNamespace

    from manipulation.planner import BEYOND_REACH, ik_chain

    failed = SimpleNamespace(success=False, position_error_m=0.0004, q=None, limit_margin=0.0)
    arm = SimpleNamespace(
        q_seed=np.zeros(7), roughly_reachable=lambda p: True, ik_world=lambda *a, **k: failed
    )
    ok, _, why = ik_chain(arm, [np.array([0.7, -0.15, 0.64])])  # type: ignore[arg-type]
    assert not ok and why.startswith("no IK for (0.70, -0.15, 0.64)")
    assert why.endswith(BEYOND_REACH)


def test_target_off_the_table_or_too_tall_is_refused() -> None:
    with pytest.raises(PushRefusedError, match="not on the table"):
        plan_push(cube(1.2, 0.0), [manip_scene.arm()], WS, CAM)
    with pytest.raises(PushRefusedError, match="above the workspace top"):
        plan_push(cube(0.5, 0.0, height=0.55), [manip_scene.arm()], WS, CAM)


def test_object_that_would_leave_the_view_is_refused() -> None:
    # a camera looking at only a corner of the table
    cam = manip_scene.camera()
    narrow = type(cam)(
        cam.K * np.array([[4, 1, 1], [1, 4, 1], [1, 1, 1]]), cam.T_world_cam, 640, 480
    )
    with pytest.raises(PushRefusedError, match="view") as refused:
        plan_push(cube(0.3, 0.35), [manip_scene.arm()], WS, narrow)
    assert not refused.value.beyond_reach


def test_bad_push_distance_is_rejected() -> None:
    from bus.errors import InputError

    with pytest.raises(InputError, match=r"0\.10–0\.20"):
        PushConfig(push_distance_m=0.3)


def test_a_hand_starting_low_rises_straight_up_first() -> None:
    import dataclasses

    arm = manip_scene.arm()
    low = np.array([0.6, -0.25, 0.03])
    res = arm.ik_world(low)
    assert res.success
    arm = dataclasses.replace(arm, q_seed=res.q)
    plan = plan_push(cube(0.4, 0.25), [arm], WS, CAM)
    approach = plan.moves[0].move
    assert approach is not None and len(approach.waypoints_world) == 3
    np.testing.assert_allclose(approach.waypoints_world[0], [0.6, -0.25, plan.safe_z_m], atol=1e-3)
    # travel pointing straight down, then turn in place above the start into the push pose
    np.testing.assert_allclose(approach.waypoints_world[1], approach.waypoints_world[2])
    quats = approach.orientations_xyzw
    assert quats is not None and quats.shape == (3, 4)
    np.testing.assert_allclose(quats[0], quats[1])
    lower = plan.moves[1].move
    assert lower is not None and lower.orientations_xyzw is not None
    np.testing.assert_allclose(quats[2], lower.orientations_xyzw[0])


def test_hand_orientation_points_down_with_its_long_axis_across_the_push() -> None:
    from manipulation.planner import hand_orientation_xyzw

    d = np.array([0.6, -0.8, 0.0])
    x, y, z, w = hand_orientation_xyzw(d, manip_scene.arm())
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-9)
    assert abs(float(R[:, 1] @ d)) < 1e-9  # fingers' long axis across the push
    assert float(R[:, 0] @ [1.0, 0.0, 0.0]) > 0  # the turn nearer the arm's forward axis


@pytest.mark.slow
def test_tall_objects_are_pushed_with_the_finger_tips_leading() -> None:
    from manipulation.planner import tool_axis_world

    tall = plan_push(cube(0.4, 0.2, size=0.07, height=0.2), [manip_scene.arm()], WS, CAM)
    assert tall.tilt_rad == pytest.approx(np.pi / 4)
    lower = tall.moves[1].move
    assert lower is not None and lower.orientations_xyzw is not None
    d = tall.push_vector_world / np.linalg.norm(tall.push_vector_world)
    axis = tool_axis_world(d, tall.tilt_rad)
    assert axis[2] < 0 and float(axis @ d) > 0.7  # down and forward, along the push
    # the lowest point of the tilted fingers (about 1.8 cm below the TCP) clears the table
    assert lower.waypoints_world[0, 2] >= WS.table_z_m + WS.min_clearance_m + 0.018
    flat = plan_push(cube(0.4, 0.2, size=0.07, height=0.03), [manip_scene.arm()], WS, CAM)
    assert flat.tilt_rad == 0.0


@pytest.mark.slow
def test_the_push_height_follows_the_objects_height() -> None:
    from manipulation.planner import push_height_m

    def lowered(height: float, cfg: PushConfig | None = None) -> float:
        plan = plan_push(
            cube(0.4, 0.2, size=0.07, height=height), [manip_scene.arm()], WS, CAM, cfg
        )
        lower = plan.moves[1].move
        assert lower is not None
        return float(lower.waypoints_world[0, 2] - WS.table_z_m)

    tip = PushConfig().hand_boxes[0][2]  # the finger tips reach this far below the TCP
    # tall objects: 40 % of their height within 5–8 cm (the TCP), as before
    assert lowered(0.2) == pytest.approx(0.08)
    assert lowered(0.15) == pytest.approx(0.06)
    assert lowered(0.10) == pytest.approx(0.05)
    # a low object (a banana, 3.5 cm) is met at its middle, not passed over …
    assert lowered(0.035) - tip == pytest.approx(0.0175)
    assert lowered(0.035) - tip < 0.035
    # … and the fingers never come closer to the table than the workspace allows
    assert lowered(0.012) - tip >= WS.min_clearance_m - 1e-9
    # without the cap (eval-push --fixed-height) the hand would pass above the banana
    assert lowered(0.035, PushConfig(tip_height_fraction=None)) - tip > 0.035
    assert push_height_m(0.035) == pytest.approx(0.5 * 0.035 + tip)
    # a middle-height object (5.7 cm): the tips 2 cm below its top, not lower
    assert lowered(0.057) - tip == pytest.approx(0.037)
    assert push_height_m(0.0) == pytest.approx(tip)  # raised by the planner to clear the table


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
def test_quaternion_and_matrix_round_trip(v: list[float]) -> None:
    from manipulation.planner import matrix_from_quat_xyzw, quat_xyzw_from_matrix

    q = np.asarray(v)
    if np.linalg.norm(q) < 0.1:
        q = np.array([0.0, 0.0, 0.0, 1.0])
    R = matrix_from_quat_xyzw(q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    R2 = matrix_from_quat_xyzw(quat_xyzw_from_matrix(R))
    np.testing.assert_allclose(R2, R, atol=1e-9)


def test_path_verification_rejects_a_stage_the_arm_cannot_follow() -> None:
    import dataclasses

    from manipulation.planner import verify_path

    arm = manip_scene.arm()
    plan = plan_push(cube(0.45, 0.2), [arm], WS, CAM)
    assert verify_path(arm, plan) is None
    push = plan.moves[2].move
    assert push is not None
    far = dataclasses.replace(push, waypoints_world=np.array([[1.4, 0.0, 0.05]]))
    moves = tuple(
        dataclasses.replace(m, move=far) if m.stage is Stage.PUSH else m for m in plan.moves
    )
    why = verify_path(arm, dataclasses.replace(plan, moves=moves))
    assert why is not None and why.startswith("push")


def test_a_few_stray_points_far_from_the_object_do_not_make_its_box() -> None:
    # a 4 cm tall object's points and one point on an object 28 cm behind it, 20 cm up
    rng = np.random.default_rng(0)
    obj = rng.uniform([0.40, 0.10, 0.0], [0.48, 0.14, 0.04], size=(60, 3))
    stray = np.array([[0.68, 0.12, 0.20]])
    box = PushTarget.from_points(np.vstack([obj, stray]))
    np.testing.assert_allclose(box.max_world, obj.max(axis=0))
    np.testing.assert_allclose(box.min_world, obj.min(axis=0))
    # two large parts of one object (its middle hidden) are both kept
    far_part = obj + np.array([0.0, 0.06, 0.0])
    both = PushTarget.from_points(np.vstack([obj, far_part]))
    assert both.max_world[1] == pytest.approx(far_part[:, 1].max())


@pytest.mark.slow
def test_directions_that_did_not_move_the_object_come_after_the_others() -> None:
    target = cube(0.45, 0.2)
    first = plan_push(target, [manip_scene.arm()], WS, CAM)
    d0 = first.push_vector_world[:2] / np.linalg.norm(first.push_vector_world[:2])
    cfg = PushConfig(avoid_directions_world=((float(d0[0]), float(d0[1])),))
    again = plan_push(target, [manip_scene.arm()], WS, CAM, cfg)
    d1 = again.push_vector_world[:2] / np.linalg.norm(again.push_vector_world[:2])
    assert float(d0 @ d1) < np.cos(cfg.avoid_within_rad)
    assert again.deviation_rad > 0
