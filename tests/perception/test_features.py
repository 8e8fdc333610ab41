"""Entropy features of eq. (2) and the added ones."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import entropy

from perception.features import (
    FEATURE_NAMES,
    all_segment_features,
    footprint_features,
    hue_of,
    neighbour_labels,
    normalised_entropy,
    segment_features,
)
from perception.types import SceneCloud

CREASE_AT = FEATURE_NAMES.index("inner_valley_share")


@dataclass
class Labelled:
    cloud: SceneCloud
    labels: np.ndarray


def box(
    lo: tuple[float, float, float], size: tuple[float, float, float], step: float = 0.01
) -> np.ndarray:
    axes = [np.arange(lo[k], lo[k] + size[k] + 1e-9, step) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def scene(parts: list[tuple[np.ndarray, tuple[float, float, float], int]]) -> Labelled:
    pts = np.concatenate([p for p, _, _ in parts])
    colors = np.concatenate([np.tile(c, (len(p), 1)) for p, c, _ in parts]).astype(np.float32)
    labels = np.concatenate([np.full(len(p), s) for p, _, s in parts]).astype(np.int32)
    cloud = SceneCloud(pts, colors, np.arange(len(pts)), (1, len(pts)))
    return Labelled(cloud, labels)


def test_normalised_entropy_matches_scipy() -> None:
    counts = np.array([5, 1, 0, 3, 9])
    assert normalised_entropy(counts, 5) == pytest.approx(entropy(counts) / np.log(5))
    assert normalised_entropy(np.ones(8), 8) == pytest.approx(1.0)
    assert normalised_entropy(np.array([7]), 30) == 0.0
    assert normalised_entropy(np.array([]), 30) == 0.0
    assert normalised_entropy(np.array([3, 3]), 1) == 0.0


def test_hue() -> None:
    np.testing.assert_allclose(
        hue_of(np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]])), [0, 120, 240], atol=1e-3
    )


def test_two_colours_raise_hue_entropy() -> None:
    red = box((0, 0, 0), (0.05, 0.05, 0.05))
    blue = box((0.06, 0, 0), (0.05, 0.05, 0.05))
    one = scene([(red, (1, 0, 0), 1), (blue, (0, 0, 1), 2)])
    two = scene([(red, (1, 0, 0), 1), (blue, (0, 0, 1), 1)])
    h = FEATURE_NAMES.index("hue")
    assert segment_features(one, 1)[h] == 0.0 and segment_features(two, 1)[h] > 0.15


def test_shape_size_and_height_features() -> None:
    flat = box((0, 0, 0), (0.10, 0.10, 0.0))
    cube = box((0.3, 0, 0), (0.05, 0.05, 0.05))
    stick = box((0.6, 0, 0), (0.20, 0.01, 0.01))
    s = scene([(flat, (1, 0, 0), 1), (cube, (0, 1, 0), 2), (stick, (0, 0, 1), 3)])
    _, X = all_segment_features(s)
    col = {n: FEATURE_NAMES.index(n) for n in FEATURE_NAMES}
    assert X[0, col["planarity"]] == pytest.approx(0.0, abs=1e-9)
    assert X[1, col["planarity"]] == pytest.approx(1 / 3, abs=1e-6)
    assert X[1, col["elongation"]] == pytest.approx(1.0, abs=1e-6)
    assert X[2, col["elongation"]] < 0.05
    assert X[1, col["log_points"]] == pytest.approx(np.log(len(cube)))
    assert X[1, col["top_height_m"]] == pytest.approx(np.percentile(cube[:, 2], 95))
    assert X[0, col["neighbour_color_dist"]] == 100.0  # borders nothing


def test_feature_vector_shape_and_range() -> None:
    s = scene([(box((0, 0, 0), (0.05, 0.08, 0.12)), (0.2, 0.6, 0.3), 1)])
    f = segment_features(s, 1)
    assert f.shape == (len(FEATURE_NAMES),) and f.dtype == np.float64
    entropies = [FEATURE_NAMES.index(n) for n in FEATURE_NAMES[:6]]
    assert np.all((f[entropies] >= 0) & (f[entropies] <= 1))
    np.testing.assert_array_equal(segment_features(s, 5), np.zeros(len(FEATURE_NAMES)))


def test_adjacency_and_neighbour_colour() -> None:
    a = box((0, 0, 0), (0.04, 0.04, 0.04))
    near = box((0.045, 0, 0), (0.04, 0.04, 0.04))
    same = box((-0.045, 0, 0), (0.04, 0.04, 0.04))
    far = box((0.3, 0, 0), (0.04, 0.04, 0.04))
    s = scene([(a, (1, 0, 0), 1), (near, (0, 1, 0), 2), (far, (0, 0, 1), 3), (same, (1, 0, 0), 4)])
    nb = neighbour_labels(s.cloud.points_world, s.labels)
    assert nb.shape == (len(s.labels), 8)
    assert set(np.unique(nb[s.labels == 3])) <= {-1, 3}
    ids, X = all_segment_features(s)
    assert ids == [1, 2, 3, 4]
    adj = FEATURE_NAMES.index("adjacency")
    col = FEATURE_NAMES.index("neighbour_color_dist")
    assert X[2, adj] == 0.0 and 0.0 < X[0, adj] < 0.5
    assert X[3, col] == pytest.approx(0.0, abs=1e-6)  # same red as segment 1
    assert X[1, col] > 50.0  # green next to red
    np.testing.assert_allclose(X[0], segment_features(s, 1))


def test_parts_apart_but_alike_are_near() -> None:
    # one red object in two parts 3 cm apart (a gap in the depth), and a blue one far away
    left = box((0, 0, 0), (0.04, 0.04, 0.06))
    right = box((0.07, 0, 0), (0.04, 0.04, 0.06))
    far = box((0.4, 0, 0), (0.04, 0.04, 0.06))
    s = scene([(left, (1, 0, 0), 1), (right, (0.95, 0.05, 0), 2), (far, (0, 0, 1), 3)])
    _, X = all_segment_features(s)
    near = FEATURE_NAMES.index("near_color_dist")
    adj = FEATURE_NAMES.index("adjacency")
    assert X[0, adj] == 0.0 and X[1, adj] == 0.0  # not touching ...
    assert X[0, near] < 10.0 and X[1, near] < 10.0  # ... but close and of the same colour
    assert X[2, near] == 100.0


def test_footprint_features() -> None:
    tall = box((0, 0, 0), (0.05, 0.05, 0.15))
    low = box((0.05, 0, 0), (0.05, 0.05, 0.03))
    spread_two, solid_two = footprint_features(np.concatenate([tall, low]))
    spread_one, solid_one = footprint_features(tall)
    assert spread_one == pytest.approx(0.0, abs=1e-9) and spread_two > 0.3
    assert solid_one > 0.9 and solid_two > 0.9
    # an L of two thin boxes leaves a notch in the hull, a plain box of the same area none
    ell = np.concatenate(
        [box((0, 0, 0), (0.12, 0.02, 0.05)), box((0, 0.03, 0), (0.02, 0.09, 0.05))]
    )
    assert footprint_features(ell)[1] < footprint_features(tall)[1] - 0.25
    assert footprint_features(tall[:2]) == (0.0, 1.0)


def test_features_do_not_depend_on_the_world_frame() -> None:
    # the same scene as a z-up world and rotated/shifted like a camera frame (mOSD)
    # (a point spacing off the 10 mm grid, so no point sits on a voxel boundary)
    a = box((0.0, 0.0, 0.0), (0.05, 0.08, 0.12), step=0.0097)
    b = box((0.06, 0.0, 0.0), (0.06, 0.04, 0.05), step=0.0097)
    s = scene([(a, (0.8, 0.2, 0.1), 1), (b, (0.1, 0.3, 0.9), 2)])
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]  # looking along +y
    T[:3, 3] = [0.0, -0.6, 0.5]
    s.cloud.T_world_cam = T
    rot = Rotation.from_euler("xyz", [-110.0, 20.0, 35.0], degrees=True).as_matrix()
    shift = np.array([0.3, -0.2, 0.9])
    moved = SceneCloud(
        s.cloud.points_world @ rot.T + shift,
        s.cloud.colors,
        s.cloud.pixel_index,
        s.cloud.image_shape,
        plane=np.array([*(rot @ s.cloud.plane[:3]), -(rot @ s.cloud.plane[:3]) @ shift]),
        T_world_cam=np.block([[rot @ T[:3, :3], (rot @ T[:3, 3] + shift)[:, None]], [0, 0, 0, 1]]),
    )
    _, X0 = all_segment_features(s)
    _, X1 = all_segment_features(Labelled(moved, s.labels))
    # the crease features: test_crease_features_do_not_depend_on_the_world_frame (a lattice
    # of points ties supervoxel seeds)
    np.testing.assert_allclose(X1[:, :CREASE_AT], X0[:, :CREASE_AT], atol=1e-6)
