"""Segment attributes: colour names, upright boxes, places."""

from __future__ import annotations

import numpy as np
import pytest
import seg_scenes as sc

from perception.attributes import color_names, dominant_color, upright_box
from perception.segment import make_segmentation
from perception.types import COLOR_NAMES, SceneCloud


def test_colour_names_of_pure_colours() -> None:
    rgb = np.array(
        [
            [0.9, 0.05, 0.05],
            [1.0, 0.5, 0.0],
            [0.95, 0.9, 0.1],
            [0.1, 0.7, 0.1],
            [0.1, 0.2, 0.9],
            [0.5, 0.1, 0.8],
            [1.0, 0.5, 0.8],
            [0.45, 0.28, 0.1],
            [0.95, 0.95, 0.95],
            [0.5, 0.5, 0.5],
            [0.05, 0.05, 0.05],
        ]
    )
    assert list(color_names(rgb)) == list(COLOR_NAMES)
    assert dominant_color(np.tile([0.1, 0.2, 0.9], (5, 1))) == "blue"


def test_upright_box_of_a_rotated_box() -> None:
    rng = np.random.default_rng(0)
    local = rng.uniform([-0.1, -0.03, 0.0], [0.1, 0.03, 0.05], (2000, 3))
    a = np.deg2rad(30)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    pts = local @ Rz.T + [0.2, 0.5, 0.0]
    center, R, extent = upright_box(pts, np.eye(3))
    np.testing.assert_allclose(extent, [0.2, 0.06, 0.05], atol=0.005)
    np.testing.assert_allclose(R[:, 2], [0, 0, 1])
    assert abs(R[:, 0] @ Rz[:, 0]) > 0.99
    np.testing.assert_allclose(center, [0.2, 0.5, 0.025], atol=0.005)
    assert np.linalg.det(R) == pytest.approx(1.0)


def _cloud(parts: list[tuple[np.ndarray, tuple[float, float, float]]]) -> SceneCloud:
    pts = np.concatenate([p for p, _ in parts])
    cols = np.concatenate([np.tile(c, (len(p), 1)) for p, c in parts]).astype(np.float32)
    T = sc.look_at(np.array([0.0, -0.3, 0.5]), np.array([0.0, 0.4, 0.0]))
    return SceneCloud(pts, cols, np.arange(len(pts)), (100, 100), T_world_cam=T)


def _grid(lo: tuple[float, float, float], size: tuple[float, float, float]) -> np.ndarray:
    ax = [np.arange(lo[k], lo[k] + size[k] + 1e-9, 0.01) for k in range(3)]
    return np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, 3)


def test_places_left_right_front_back_middle_on_top() -> None:
    left = _grid((-0.3, 0.4, 0.01), (0.06, 0.06, 0.06))
    mid = _grid((-0.03, 0.3, 0.01), (0.06, 0.06, 0.06))
    right = _grid((0.25, 0.5, 0.01), (0.06, 0.06, 0.06))
    top = _grid((-0.29, 0.41, 0.08), (0.04, 0.04, 0.04))
    cloud = _cloud([(left, sc.RED), (mid, sc.BLUE), (right, sc.GREEN), (top, sc.YELLOW)])
    labels = np.repeat([1, 2, 3, 4], [len(left), len(mid), len(right), len(top)]).astype(np.int32)
    seg = make_segmentation(cloud, labels)
    places = {s.color: s.place for s in seg.segments}
    assert "rightmost" in places["green"]
    assert "front" in places["blue"]
    assert "middle" in places["blue"]
    assert "back" in places["green"]
    assert places["yellow"] == ["on top"] or "on top" in places["yellow"]
    assert "on top" not in places["red"]
    s = seg.segment(2)
    assert s.volume_m3 == pytest.approx(float(np.prod(s.box_extent)))
    assert s.n_points == len(mid)


def test_a_coloured_box_with_a_white_and_grey_label_is_named_by_its_colour() -> None:
    red, white, grey = [0.8, 0.1, 0.1], [0.95, 0.95, 0.95], [0.5, 0.5, 0.5]
    box = np.array([red] * 45 + [white] * 25 + [grey] * 30)
    assert dominant_color(box) == "red"
    assert dominant_color(np.array([red] * 30 + [white] * 35 + [grey] * 35)) == "grey"


def test_a_faint_colour_cast_leaves_a_white_object_white() -> None:
    bluish_white = [0.76, 0.79, 0.95]  # saturation 0.2: named blue point by point
    assert color_names(np.array([bluish_white]))[0] == "blue"
    assert dominant_color(np.array([bluish_white] * 60 + [[0.95, 0.95, 0.95]] * 40)) == "white"


def test_the_most_frequent_chromatic_name_wins_over_other_hues() -> None:
    mix = np.array([[0.9, 0.8, 0.1]] * 30 + [[0.1, 0.2, 0.9]] * 20 + [[0.5, 0.5, 0.5]] * 50)
    assert dominant_color(mix) == "yellow"


def test_a_pale_segment_with_no_achromatic_point_is_named_by_its_hue() -> None:
    # saturation 0.2: named by hue (not grey), yet not clearly chromatic
    pale = np.tile([0.6, 0.48, 0.48], (10, 1))
    assert dominant_color(pale) == str(color_names(pale)[0])
