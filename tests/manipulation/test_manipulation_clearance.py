"""Obstacle map and obstacle-aware push planning: the hand is lowered onto free table."""

from __future__ import annotations

import dataclasses

import manip_scene
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bus.errors import InputError
from bus.messages import CartesianMove
from manipulation.candidates import Candidate, Clearance
from manipulation.clearance import ObstacleMap
from manipulation.planner import (
    PushConfig,
    PushPlan,
    PushRefusedError,
    PushTarget,
    Stage,
    after_contact,
    free_lowering,
    hand_points_world,
    hidden_share,
    mark_contact,
    obstacle_map,
    plan_push,
    push_rotation,
)

WS = manip_scene.table()
CAM = manip_scene.camera()


def box_top(centre: tuple[float, float], size: float, height: float) -> np.ndarray:
    """(N, 3) points on the top face of a box standing on the table (what a camera sees)."""
    g = np.linspace(-size / 2, size / 2, 9)
    return np.array([[centre[0] + x, centre[1] + y, height] for x in g for y in g])


def cube(x: float, y: float, size: float = 0.06, height: float = 0.06) -> PushTarget:
    return PushTarget.from_centroid(np.array([x, y, height / 2]), np.array([size, size, height]))


def table_points() -> np.ndarray:
    g = np.arange(0.2, 0.9, 0.01)
    h = np.arange(-0.45, 0.45, 0.01)
    return np.array([[x, y, 0.0] for x in g for y in h])


def lowered(plan: PushPlan) -> CartesianMove:
    """The lowering's last move (the slow one, beside the object)."""
    lower = [m.move for m in plan.moves if m.stage is Stage.LOWER][-1]
    assert lower is not None
    return lower


def start_of(plan: PushPlan) -> np.ndarray:
    """Where the hand is lowered to (the start of the push)."""
    return np.asarray(lowered(plan).waypoints_world[0])


def test_the_map_keeps_obstacle_tops_and_leaves_out_the_target_and_the_table() -> None:
    target = cube(0.5, 0.0)
    pts = np.vstack(
        [table_points(), box_top((0.5, 0.0), 0.06, 0.06), box_top((0.5, 0.2), 0.06, 0.1)]
    )
    m = obstacle_map(pts, WS, target)
    tops = m.top_at(np.array([[0.5, 0.0], [0.5, 0.2], [0.3, -0.3], [5.0, 5.0]]))
    np.testing.assert_allclose(tops, [0.0, 0.1, 0.0, 0.0])
    assert m.highest_m == pytest.approx(0.1)
    # a single stray point is not an object; dilation spreads a top to its neighbours
    stray = ObstacleMap.from_points(np.array([[0.3, 0.3, 0.05]]), WS.min_world, WS.max_world, 0.0)
    assert stray.highest_m == 0.0
    grown = m.dilated(0.03)
    assert grown.top_at(np.array([[0.5, 0.255]]))[0] == pytest.approx(0.1)
    assert m.top_at(np.array([[0.5, 0.255]]))[0] == 0.0
    with pytest.raises(InputError, match="empty"):
        ObstacleMap.from_points(pts, np.array([0.5, 0.5]), np.array([0.4, 0.6]), 0.0)


@pytest.mark.slow
def test_the_hand_is_not_lowered_onto_a_neighbour() -> None:
    target = cube(0.45, 0.2)
    free = plan_push(target, [manip_scene.arm()], WS, CAM)
    behind = start_of(free)
    # a tall block standing just where the preferred push would lower the hand
    pts = np.vstack([table_points(), box_top((behind[0], behind[1]), 0.06, 0.12), target.corners()])
    plan = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=obstacle_map(pts, WS, target))
    start = start_of(plan)
    assert plan.deviation_rad > 0
    assert np.linalg.norm(start[:2] - behind[:2]) > 0.06
    # the lowered hand keeps clear of the block
    R = push_rotation(plan.push_vector_world, plan.tilt_rad, flip=False)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, start
    hand = hand_points_world(T)
    near = np.all(np.abs(hand[:, :2] - behind[:2]) < 0.03 + 0.01, axis=1)
    assert not np.any(near & (hand[:, 2] < 0.12))


@pytest.mark.slow
def test_the_object_is_not_pushed_into_a_neighbour_when_another_way_is_free() -> None:
    target = cube(0.45, 0.2)
    free = plan_push(target, [manip_scene.arm()], WS, CAM)
    d = free.push_vector_world[:2] / np.linalg.norm(free.push_vector_world[:2])
    ahead = target.centre_world[:2] + d * 0.075  # 1.5 cm in front of the target
    pts = np.vstack([table_points(), box_top((ahead[0], ahead[1]), 0.06, 0.04)])
    plan = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=obstacle_map(pts, WS, target))
    d2 = plan.push_vector_world[:2] / np.linalg.norm(plan.push_vector_world[:2])
    assert float(d2 @ d) < np.cos(np.radians(30))


@pytest.mark.slow
def test_the_approach_passes_above_the_obstacles_around_the_target() -> None:
    target = cube(0.45, 0.2, height=0.04)
    pts = np.vstack([table_points(), box_top((0.6, 0.05), 0.06, 0.3)])
    plain = plan_push(target, [manip_scene.arm()], WS, CAM)
    plan = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=obstacle_map(pts, WS, target))
    assert plain.safe_z_m == pytest.approx(0.14)
    assert plan.safe_z_m == pytest.approx(0.4)
    approach = plan.moves[0].move
    assert approach is not None and np.all(approach.waypoints_world[:, 2] >= 0.4 - 1e-9)
    # a tall object far from the target does not raise the approach
    far = np.vstack([table_points(), box_top((0.85, -0.4), 0.06, 0.3)])
    low = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=obstacle_map(far, WS, target))
    assert low.safe_z_m == pytest.approx(0.14)


@pytest.mark.slow
def test_a_contact_marks_the_spot_and_the_new_plan_lowers_elsewhere() -> None:
    target = cube(0.45, 0.2)
    empty = obstacle_map(table_points(), WS, target)
    first = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=empty)
    assert first.moves[1].stage is Stage.LOWER
    lower = lowered(first)
    assert lower is not None and lower.orientations_xyzw is not None
    from manipulation.planner import matrix_from_quat_xyzw

    T = np.eye(4)
    T[:3, :3] = matrix_from_quat_xyzw(lower.orientations_xyzw[0])
    T[:3, 3] = start_of(first) + np.array([0.0, 0.0, 0.04])  # stopped 4 cm above the start
    marked = mark_contact(empty, T)
    assert marked.top_at(start_of(first)[None, :2])[0] > 0.03
    again = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=marked)
    assert np.linalg.norm(start_of(again)[:2] - start_of(first)[:2]) > 0.05
    # after_contact marks the same spot and puts the push's direction after the others
    cfg = PushConfig(avoid_directions_world=((0.0, 1.0),))
    taken, after = after_contact(empty, T, first.push_vector_world, cfg)
    assert np.array_equal(taken.top_z, mark_contact(empty, T, cfg).top_z)
    d = first.push_vector_world
    assert after.avoid_directions_world == ((0.0, 1.0), (float(d[0]), float(d[1])))


def test_hidden_share_counts_what_stands_between_the_object_and_the_camera() -> None:
    target = cube(0.5, 0.0, size=0.05, height=0.04)
    eye = CAM.T_world_cam[:3, 3]
    toward = (eye[:2] - target.centre_world[:2]) / np.linalg.norm(eye[:2] - target.centre_world[:2])
    none = np.zeros(3)
    empty = obstacle_map(table_points(), WS, target)
    assert hidden_share(target, none, empty, CAM) == 0.0
    # a tall wall 10 cm in front of the object (towards the camera) hides all of it …
    front = target.centre_world[:2] + 0.1 * toward
    wall = [box_top((front[0], front[1] + dy), 0.05, 0.3) for dy in (-0.04, 0.0, 0.04)]
    walled = obstacle_map(np.vstack([table_points(), *wall]), WS, target)
    assert hidden_share(target, none, walled, CAM) == 1.0
    # … a low one only the lower part of the side the camera sees …
    low = [box_top((front[0], front[1] + dy), 0.05, 0.06) for dy in (-0.04, 0.0, 0.04)]
    share = hidden_share(
        target, none, obstacle_map(np.vstack([table_points(), *low]), WS, target), CAM
    )
    assert 0.0 < share < 0.5
    # … and the same wall behind the object nothing; moved 20 cm sideways it is in sight again
    back = target.centre_world[:2] - 0.1 * toward
    behind = [box_top((back[0], back[1] + dy), 0.05, 0.3) for dy in (-0.04, 0.0, 0.04)]
    assert (
        hidden_share(
            target, none, obstacle_map(np.vstack([table_points(), *behind]), WS, target), CAM
        )
        == 0.0
    )
    assert hidden_share(target, np.array([0.0, 0.2, 0.0]), walled, CAM) == 0.0
    with pytest.raises(InputError, match="shift_world"):
        hidden_share(target, np.array([0.0, np.nan, 0.0]), walled, CAM)
    with pytest.raises(InputError, match="shift_world"):
        hidden_share(target, np.zeros(2), walled, CAM)


@pytest.mark.slow
def test_the_object_is_not_pushed_behind_a_tall_neighbour_when_another_way_keeps_it_in_sight() -> (
    None
):
    target = cube(0.45, 0.2, size=0.05, height=0.04)
    free = plan_push(target, [manip_scene.arm()], WS, CAM)
    end = free.predicted_end_world[:2]
    eye = CAM.T_world_cam[:3, 3]
    toward = (eye[:2] - end) / np.linalg.norm(eye[:2] - end)
    block = end + 0.12 * toward  # a tall box between where the push ends and the camera
    tall = [
        box_top((block[0] + dx, block[1] + dy), 0.04, 0.25)
        for dx in (-0.02, 0.02)
        for dy in (-0.02, 0.02)
    ]
    pts = np.vstack([table_points(), *tall])
    obstacles = obstacle_map(pts, WS, target)
    assert hidden_share(target, free.push_vector_world, obstacles, CAM) > 0.85
    plan = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=obstacles)
    assert hidden_share(target, plan.push_vector_world, obstacles, CAM) <= 0.85
    # switched off, the push ends behind the block
    off = PushConfig(max_hidden_share=1.0)
    blind = plan_push(target, [manip_scene.arm()], WS, CAM, off, obstacles)
    assert hidden_share(target, blind.push_vector_world, obstacles, CAM) > 0.85


def test_hand_widths_must_match_the_boxes() -> None:
    with pytest.raises(InputError, match="one width per hand box"):
        PushConfig(hand_half_widths_m=(0.03,))


@pytest.mark.slow
@settings(
    max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    x=st.floats(0.3, 0.75),
    y=st.floats(-0.35, 0.35),
    others=st.lists(
        st.tuples(st.floats(-0.12, 0.12), st.floats(-0.12, 0.12), st.floats(0.02, 0.2)),
        max_size=4,
    ),
)
def test_plans_with_obstacles_stay_in_the_workspace_and_prefer_free_lowering(
    x: float, y: float, others: list[tuple[float, float, float]]
) -> None:
    target = cube(x, y)
    pts = [table_points()]
    for dx, dy, h in others:
        if max(abs(dx), abs(dy)) > 0.07:  # not overlapping the target
            pts.append(box_top((x + dx, y + dy), 0.05, h))
    obstacles = obstacle_map(np.vstack(pts), WS, target)
    try:
        plan = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=obstacles)
    except PushRefusedError as exc:
        assert str(exc)
        return
    for p in plan.waypoints():
        assert WS.violation(p) is None, p
    assert CAM.in_view(target.corners(plan.push_vector_world), 8.0).all()


@pytest.mark.slow
def test_the_object_is_kept_where_the_arm_can_push_it_again() -> None:
    arm = manip_scene.arm()
    target = cube(0.55, 0.0)
    away = np.array([0.9, 0.0, 0.0])  # the preferred push would take it out of reach
    last = plan_push(
        target, [arm], WS, CAM, PushConfig(central_point_world=away, keep_pushable=False)
    )
    assert last.deviation_rad == 0.0
    plan = plan_push(
        target,
        [arm],
        WS,
        CAM,
        PushConfig(central_point_world=away),
        obstacles=obstacle_map(table_points(), WS, target),
    )
    end = plan.predicted_end_world
    probe = np.array([end[0], end[1], start_of(plan)[2]])
    probe[:2] += probe[:2] / np.linalg.norm(probe[:2]) * (0.03 + 0.08)
    assert arm.roughly_reachable(probe)
    assert not arm.roughly_reachable(np.array([0.70 + 0.11, 0.0, probe[2]]))


@pytest.mark.slow
def test_an_object_at_the_edge_of_reach_is_not_pushed_farther_out() -> None:
    # no push keeps this cube where it can be pushed from behind again; of those that leave
    # it out of reach, the one that leaves it least far out wins, not the nearest turn from
    # the (outward) preferred direction
    arm = manip_scene.arm()
    target = cube(0.74, 0.0)
    away = np.array([0.9, 0.0, 0.0])
    obstacles = obstacle_map(table_points(), WS, target)
    plan = plan_push(target, [arm], WS, CAM, PushConfig(central_point_world=away), obstacles)
    r_end = float(np.linalg.norm(plan.predicted_end_world[:2] - arm.base_world[:2]))
    assert r_end < 0.74  # brought back towards the arm
    coarse = plan_push(
        target,
        [arm],
        WS,
        CAM,
        PushConfig(central_point_world=away, pushable_step_m=10.0),  # out of reach: all alike
        obstacles,
    )
    assert float(np.linalg.norm(coarse.predicted_end_world[:2] - arm.base_world[:2])) > r_end


def test_reach_excess_is_the_sphere_test_as_a_distance() -> None:
    arm = manip_scene.arm()
    for x in np.linspace(0.3, 1.0, 15):
        p = np.array([x, 0.1, 0.05])
        assert arm.roughly_reachable(p) == (arm.reach_excess_m(p) <= 0.0)
    near, far = arm.reach_excess_m(np.array([0.7, 0, 0.05])), arm.reach_excess_m([0.8, 0, 0.05])
    assert far - near == pytest.approx(0.1, abs=0.02)


@pytest.mark.slow
def test_a_cube_boxed_in_between_two_walls_is_pushed_with_the_hand_turned() -> None:
    # Tall walls 7 cm either side of a small cube: lowered upright, the 21 cm hand body lies
    # across the push and meets a wall in every direction; turned, its 7 cm side fits between.
    target = cube(0.45, 0.0, size=0.057, height=0.057)
    walls = [box_top((x, y), 0.06, 0.12) for x in np.arange(0.25, 0.76, 0.05) for y in (-0.1, 0.1)]
    obstacles = obstacle_map(np.vstack([table_points(), *walls]), WS, target)
    arm = manip_scene.arm()
    plan = plan_push(target, [arm], WS, CAM, obstacles=obstacles)  # on by default
    d = plan.push_vector_world / np.linalg.norm(plan.push_vector_world)
    lower = lowered(plan)
    assert lower.orientations_xyzw is not None
    from manipulation.planner import matrix_from_quat_xyzw

    R = matrix_from_quat_xyzw(lower.orientations_xyzw[0])
    assert abs(float(R[:, 1] @ d)) > 0.99  # the hand's long axis along the push
    assert abs(d[0]) > 0.99  # along the gap
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, start_of(plan)
    hand = hand_points_world(T)
    assert np.all((np.abs(hand[:, 1]) < 0.07) | (hand[:, 2] > 0.12))  # clear of the walls
    # upright only, every push would lower the hand onto a wall: none is chosen
    upright_only = PushConfig(turn_when_boxed_in=False)
    with pytest.raises(PushRefusedError, match="lower the hand onto another object"):
        plan_push(target, [arm], WS, CAM, upright_only, obstacles=obstacles)


@pytest.mark.slow
def test_keeping_the_object_in_sight_comes_before_a_free_way_down() -> None:
    target = cube(0.45, 0.2, size=0.05, height=0.04)
    arm = manip_scene.arm()
    free = plan_push(target, [arm], WS, CAM)
    d = free.push_vector_world[:2] / np.linalg.norm(free.push_vector_world[:2])
    # posts round the object, 10 cm out, leave the hand a free way down only behind it (for
    # the push it would make anyway) …
    ring = [np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)]
    posts = [
        box_top((0.45 + 0.1 * u[0], 0.2 + 0.1 * u[1]), 0.02, 0.10)
        for u in ring
        if u @ -d <= np.cos(np.radians(60))
    ]
    base = np.vstack([table_points(), *posts])
    blind = PushConfig(max_hidden_share=1.0)
    down = plan_push(target, [arm], WS, CAM, blind, obstacle_map(base, WS, target))
    # … and a tall box between where that push ends and the camera
    end = down.predicted_end_world[:2]
    eye = CAM.T_world_cam[:3, 3]
    block = end + 0.12 * (eye[:2] - end) / np.linalg.norm(eye[:2] - end)
    tall = [
        box_top((block[0] + dx, block[1] + dy), 0.04, 0.25)
        for dx in (-0.02, 0.02)
        for dy in (-0.02, 0.02)
    ]
    obstacles = obstacle_map(np.vstack([base, *tall]), WS, target)
    hidden = plan_push(target, [arm], WS, CAM, blind, obstacles)
    np.testing.assert_allclose(hidden.push_vector_world, down.push_vector_world)
    assert hidden_share(target, hidden.push_vector_world, obstacles, CAM) > 0.85
    # in sight, the hand lowered beside a post (within its clearance, not on it), rather
    # than out of sight by the free way down
    plan = plan_push(target, [arm], WS, CAM, obstacles=obstacles)
    assert hidden_share(target, plan.push_vector_world, obstacles, CAM) <= 0.85
    start = start_of(plan)
    assert min(np.linalg.norm(p[:, :2].mean(axis=0) - start[:2]) for p in posts) < 0.08


@pytest.mark.slow
def test_a_push_that_would_lower_the_hand_onto_a_neighbour_is_never_chosen() -> None:
    """Boxed in by tall blocks all round (closer than the hand can fit, upright or turned),
    no push is planned — none lowers the hand onto a block; with one side opened, the push
    is lowered there, onto free table, whatever the preferred direction."""
    target = cube(0.5, 0.0)
    ring = [(0.5 + 0.09 * np.cos(a), 0.09 * np.sin(a)) for a in np.linspace(0, 2 * np.pi, 24)]
    blocks = [box_top(c, 0.04, 0.15) for c in ring]
    boxed = obstacle_map(np.vstack([table_points(), *blocks]), WS, target)
    with pytest.raises(PushRefusedError, match="lower the hand onto another object"):
        plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=boxed)
    # the ranked order is kept, the lowering ones left out

    def cand(lowering: bool, hidden: bool, k: int) -> Candidate:
        z = np.zeros(3)
        clear = Clearance(lowering, hidden=hidden, touching=lowering)
        return Candidate(z, float(k), z, z, z, z, 0.0, 0.15, clear)

    order = [cand(True, False, 0), cand(False, False, 1), cand(True, True, 2), cand(False, True, 3)]
    assert [g.deviation_rad for g in free_lowering(order)] == [1.0, 3.0]
    # within the clearances but not on the neighbour's points: kept
    near = dataclasses.replace(order[1], clearance=Clearance(True, lowering_depth_m=0.01))
    assert free_lowering([near]) == [near]
    with pytest.raises(PushRefusedError, match="every push would lower"):
        free_lowering([cand(True, False, 0)])
    assert [g.deviation_rad for g in free_lowering([cand(False, True, 0)])] == [0.0]
