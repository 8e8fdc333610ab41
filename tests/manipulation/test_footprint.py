"""Where a pushed object may end up: the footprint after a push, and the longest push that
keeps it on the table and in view (inline geometry)."""

from __future__ import annotations

import manip_scene
import numpy as np
import pytest

from bus.errors import InputError
from manipulation.footprint import fitting_push, footprint_problem, predicted_footprint
from manipulation.planner import CameraModel, PushConfig, PushTarget, plan_push

WS = manip_scene.table()  # x 0.2–0.9, y ±0.45
CAM = manip_scene.camera()
X = np.array([1.0, 0.0, 0.0])


def box(x: float, y: float, size: float = 0.06) -> PushTarget:
    return PushTarget.from_centroid(np.array([x, y, size / 2]), np.array([size, size, size]))


def test_the_footprint_is_the_box_moved_by_the_push_overshoot_and_slide() -> None:
    cfg = PushConfig(push_overshoot_m=0.02, slide_margin_m=0.03)
    corners = predicted_footprint(box(0.5, 0.0), X, 0.15, cfg)
    assert corners.shape == (16, 3)
    # 0.5 + 0.03 (half) + 0.15 + 0.02 + 0.03 = 0.73 at the far side; the near side 0.64
    assert corners[:, 0].max() == pytest.approx(0.73)
    assert corners[:, 0].min() == pytest.approx(0.5 - 0.03 + 0.17)
    np.testing.assert_allclose([corners[:, 1].min(), corners[:, 1].max()], [-0.03, 0.03])
    with pytest.raises(InputError, match="unit x–y vector"):
        predicted_footprint(box(0.5, 0.0), np.array([2.0, 0.0, 0.0]), 0.15, cfg)


def test_a_push_towards_the_table_edge_is_shortened_until_it_fits() -> None:
    cfg = PushConfig(slide_margin_m=0.03, table_margin_m=0.02)
    # the far side at 0.675 + 0.03; the edge 0.9 - 0.02 = 0.88: 0.705 + d + 0.05 <= 0.88
    dist, why = fitting_push(box(0.675, 0.0), X, 0.15, 0.10, WS, None, cfg)
    assert why == "" and dist == pytest.approx(0.12)
    edge = footprint_problem(predicted_footprint(box(0.675, 0.0), X, 0.15, cfg), WS, None, cfg)
    assert edge == "object would leave the table"
    # nearer the edge even the shortest push does not fit: refused with the reason
    dist, why = fitting_push(box(0.75, 0.0), X, 0.15, 0.10, WS, None, cfg)
    assert dist is None and why == "object would leave the table"
    # away from the edge the full push fits
    assert fitting_push(box(0.40, 0.0), X, 0.15, 0.10, WS, None, cfg) == (0.15, "")


def test_a_push_out_of_the_cameras_view_is_shortened_until_it_stays_in_view() -> None:
    # a narrow camera: at x 0.55 its image ends near y 0.345, well inside the table
    K = np.array([[525.0, 0.0, 159.5], [0.0, 525.0, 119.5], [0.0, 0.0, 1.0]])
    eye, centre = np.array([1.45, 0.0, 0.85]), np.array([0.55, 0.0, 0.0])
    narrow = CameraModel(K, manip_scene.look_at(eye, centre), 320, 240)
    cfg = PushConfig()
    target, sideways = box(0.55, 0.13), np.array([0.0, 1.0, 0.0])
    assert narrow.in_view(target.corners(), cfg.image_margin_px).all()
    assert fitting_push(target, sideways, 0.15, 0.10, WS, None, cfg) == (0.15, "")
    dist, why = fitting_push(target, sideways, 0.15, 0.10, WS, narrow, cfg)
    assert why == "" and dist is not None and 0.10 <= dist < 0.15
    at = predicted_footprint(target, sideways, dist, cfg)
    beyond = predicted_footprint(target, sideways, dist + 0.01, cfg)
    assert footprint_problem(at, WS, narrow, cfg) == ""
    assert footprint_problem(beyond, WS, narrow, cfg) == "object would leave the camera's view"
    # beyond the view even at the shortest push: no fit
    dist, why = fitting_push(box(0.55, 0.20), sideways, 0.15, 0.10, WS, narrow, cfg)
    assert dist is None and why == "object would leave the camera's view"


@pytest.mark.slow
def test_the_planner_keeps_the_slid_footprint_on_the_table_and_in_view() -> None:
    """Pushed towards a central point by the edge, the planned push leaves the object, slid
    on by the margin, on the table and in view — shortened, or turned."""
    arm = manip_scene.arm()
    cfg = PushConfig(central_point_world=np.array([0.95, 0.40, 0.0]))
    for x, y in [(0.65, 0.3), (0.6, 0.35), (0.5, 0.0)]:
        target = box(x, y)
        plan = plan_push(target, [arm], WS, CAM, cfg)
        d = plan.push_vector_world / np.linalg.norm(plan.push_vector_world)
        dist = float(np.linalg.norm(plan.push_vector_world))
        assert 0.10 - 1e-9 <= dist <= 0.15 + 1e-9
        assert footprint_problem(predicted_footprint(target, d, dist, cfg), WS, CAM, cfg) == ""
