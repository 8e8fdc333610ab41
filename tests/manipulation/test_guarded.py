"""The lowering and the lift are slow only near what the hand could meet (manipulation.guarded)."""

from __future__ import annotations

import manip_scene
import numpy as np
import pytest

from manipulation.guarded import clear_height
from manipulation.planner import (
    PushConfig,
    PushPlan,
    PushTarget,
    Stage,
    hand_points_world,
    matrix_from_quat_xyzw,
    obstacle_map,
    plan_push,
)

WS = manip_scene.table()
CAM = manip_scene.camera()
SLOW = PushConfig().guarded_speed_mps
FAST = PushConfig().approach_speed_mps


def box_top(centre: tuple[float, float], size: float, height: float) -> np.ndarray:
    g = np.arange(-size / 2, size / 2 + 1e-9, 0.005)
    return np.array([[centre[0] + x, centre[1] + y, height] for x in g for y in g])


def table_points() -> np.ndarray:
    g = np.arange(0.2, 0.9, 0.01)
    h = np.arange(-0.45, 0.45, 0.01)
    return np.array([[x, y, 0.0] for x in g for y in h])


def cube(x: float, y: float, height: float = 0.06) -> PushTarget:
    return PushTarget.from_centroid(np.array([x, y, height / 2]), np.array([0.06, 0.06, height]))


def stages(plan: PushPlan, stage: Stage) -> list[tuple[float, np.ndarray]]:
    """(speed, last waypoint) of each move of ``stage``, in order."""
    return [
        (m.move.speed_mps, m.move.waypoints_world[-1])
        for m in plan.moves
        if m.stage is stage and m.move is not None
    ]


def test_a_tall_neighbour_raises_the_safe_height_but_not_the_slow_part() -> None:
    target = cube(0.45, 0.2, height=0.04)
    pts = np.vstack([table_points(), box_top((0.6, 0.05), 0.06, 0.3)])
    obstacles = obstacle_map(pts, WS, target)
    plan = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=obstacles)
    old = plan_push(
        target, [manip_scene.arm()], WS, CAM, PushConfig(guarded_zone_m=None), obstacles
    )
    assert plan.safe_z_m == pytest.approx(0.4) and old.safe_z_m == pytest.approx(0.4)
    (fast, above), (slow, start) = stages(plan, Stage.LOWER)
    ((old_speed, old_start),) = stages(old, Stage.LOWER)
    assert (fast, slow, old_speed) == (FAST, SLOW, SLOW)
    np.testing.assert_allclose(start, old_start)  # the same push, lowered faster
    np.testing.assert_allclose(above[:2], start[:2])
    # the slow part starts the zone above the finger tips (1.1 cm below the TCP) over the
    # object beside them (4 cm), far below the 40 cm safe height
    zone = PushConfig().guarded_zone_m
    assert zone is not None
    assert above[2] == pytest.approx(0.04 + 0.011 + zone)
    (slow_up, up), (fast_up, lifted) = stages(plan, Stage.LIFT)
    ((_, old_lifted),) = stages(old, Stage.LIFT)
    assert (slow_up, fast_up) == (SLOW, FAST)
    np.testing.assert_allclose(lifted, old_lifted)
    assert up[2] < 0.2
    # the moves before and after are those of the plan without the split
    assert [m.stage for m in plan.moves] == [
        Stage.APPROACH, Stage.LOWER, Stage.LOWER, Stage.PUSH, Stage.LIFT, Stage.LIFT,
        Stage.RETREAT,
    ]  # fmt: skip
    assert [m.stage for m in old.moves] == list(Stage)


def test_without_an_obstacle_map_the_lowering_is_slow_all_the_way() -> None:
    target = cube(0.45, 0.2, height=0.04)
    plan = plan_push(target, [manip_scene.arm()], WS, CAM)
    assert [s for s, _ in stages(plan, Stage.LOWER)] == [SLOW]
    assert [s for s, _ in stages(plan, Stage.LIFT)] == [SLOW]


def test_while_fast_every_part_of_the_hand_is_the_zone_above_what_is_under_it() -> None:
    target = cube(0.45, 0.2, height=0.04)
    # 12 cm blocks around the object, a 30 cm box further off that raises the safe height
    blocks = [box_top((0.45 + dx, 0.2 + dy), 0.04, 0.12) for dx in (-0.12, 0.12)
              for dy in (-0.12, 0.12)]  # fmt: skip
    obstacles = obstacle_map(
        np.vstack([table_points(), *blocks, box_top((0.6, -0.1), 0.06, 0.3)]), WS, target
    )
    plan = plan_push(target, [manip_scene.arm()], WS, CAM, obstacles=obstacles)
    zone = PushConfig().guarded_zone_m
    assert zone is not None
    fast_lowering = [
        m.move
        for m in plan.moves
        if m.stage is Stage.LOWER and m.move is not None and m.move.speed_mps == FAST
    ]
    assert len(fast_lowering) == 1
    move = fast_lowering[0]
    assert move.orientations_xyzw is not None
    T = np.eye(4)
    T[:3, :3] = matrix_from_quat_xyzw(move.orientations_xyzw[0])
    T[:3, 3] = move.waypoints_world[-1]
    hand = hand_points_world(T)
    ground = obstacles.dilated(0.01).top_at(hand[:, :2])
    widened = 0.015 + PushConfig().standoff_m
    over = np.all(
        (hand[:, :2] >= target.min_world[:2] - widened)
        & (hand[:, :2] <= target.max_world[:2] + widened),
        axis=1,
    )
    ground = np.where(over, np.maximum(ground, target.max_world[2]), ground)
    lowest = float(np.min(hand[:, 2] - ground))
    assert zone - 1e-6 <= lowest < zone + 0.01  # the zone above what is under it, no more
    push = next(m.move for m in plan.moves if m.stage is Stage.PUSH)
    assert push is not None
    (_, turn), _ = stages(plan, Stage.LIFT)
    assert turn[2] >= push.waypoints_world[-1][2] + zone - 1e-9


def test_clear_height_is_the_highest_top_under_each_part_less_its_height() -> None:
    table = obstacle_map(
        np.vstack([table_points(), box_top((0.5, 0.0), 0.1, 0.1)]), WS, cube(0.3, 0.3)
    )
    tip = np.array([[0.0, 0.0, -0.011]])  # one sample 1.1 cm below the TCP
    body = np.array([[0.1, 0.0, 0.05]])  # one 10 cm ahead and 5 cm above it
    far = (np.array([0.3, 0.3, 0.0]), np.array([0.31, 0.31, 0.02]))  # the object elsewhere
    d = np.array([1.0, 0.0])
    assert clear_height(np.array([0.5, 0.0]), d, tip, table, *far, 0.0, 0.0) == pytest.approx(0.111)
    assert clear_height(np.array([0.4, 0.0]), d, body, table, *far, 0.0, 0.0) == pytest.approx(0.05)
    assert clear_height(np.array([0.25, 0.4]), d, tip, table, *far, 0.0, 0.0) == pytest.approx(
        0.011
    )
    # over the object's box (widened by the margin) its top counts: it is not in the map
    obj = (np.array([0.3, 0.3, 0.0]), np.array([0.34, 0.34, 0.09]))
    at = np.array([0.35, 0.32])
    assert clear_height(at, d, tip, table, *obj, 0.0, 0.0) == pytest.approx(0.011)
    assert clear_height(at, d, tip, table, *obj, 0.0, 0.02) == pytest.approx(0.101)
