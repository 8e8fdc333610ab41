"""The supporting plane: the table among the floor, walls and the tops of flat objects."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
import seg_scenes as sc
from conftest import data_dir

from bus.messages import RgbdFrame
from perception.cloud import backproject, frame_to_cloud
from perception.table import (
    TableConfig,
    find_table,
    noise_height_threshold,
    table_pixels,
    thin_layer_beyond,
)

# world frame of the synthetic scenes: the table top is z = 0, z up
TABLE = np.array([0.0, 0.0, 1.0, 0.0])


def _assert_table_plane(frame: RgbdFrame, plane: np.ndarray) -> None:
    """``plane`` is the synthetic table z = 0, in the frame's world frame."""
    T = frame.T_world_cam
    if np.allclose(T, np.eye(4)):  # bare recording: the plane is in the camera frame
        T = sc.look_at(np.asarray((0.0, -0.1, 0.55)), np.asarray((0.0, 0.45, 0.0)))
        expected = TABLE @ T  # the same plane in the camera frame
    else:
        expected = TABLE
    np.testing.assert_allclose(plane[:3], expected[:3], atol=0.02)
    assert plane[3] == pytest.approx(expected[3], abs=0.004)


def _object_share(frame: RgbdFrame, label: int) -> float:
    """Share of the object's pixels that frame_to_cloud keeps."""
    cloud = frame_to_cloud(frame)
    assert frame.labels is not None
    img = cloud.label_image(np.ones(len(cloud), np.int32)) > 0
    obj = frame.labels == label
    return float((img & obj).sum() / obj.sum())


POSED_AND_BARE: list[Callable[[RgbdFrame], RgbdFrame]] = [lambda f: f, sc.as_bare_recording]


@pytest.mark.parametrize("view", POSED_AND_BARE, ids=["posed", "bare"])
@pytest.mark.slow
def test_a_pile_of_flat_books_is_not_the_table(view: Callable[[RgbdFrame], RgbdFrame]) -> None:
    # the 3 cm books' tops are a plane parallel to and above the table, with nearly as many
    # points as the visible table: they lie on it, inside its extent, so they are not it
    frame = view(sc.books_on_table())
    cloud = frame_to_cloud(frame)
    _assert_table_plane(frame, cloud.plane)
    assert cloud.gt_labels is not None
    for book in (2, 3, 4, 5, 6):
        assert _object_share(frame, book) > 0.8, book


@pytest.mark.slow
def test_the_table_above_the_floor_wins() -> None:
    frame = sc.box_on_table_with_floor()
    cloud = frame_to_cloud(frame)
    _assert_table_plane(frame, cloud.plane)
    assert cloud.gt_labels is not None
    assert set(np.unique(cloud.gt_labels)) == {2}
    assert _object_share(frame, 2) > 0.85


@pytest.mark.slow
def test_thin_objects_just_above_the_table_are_not_the_table() -> None:
    # their tops are a level plane 1.5 cm up, inside the table's extent: they lie on it, and
    # the highest plane standing on nothing (the table, above the floor) is the table
    frame = sc.thin_pads_with_floor()
    cloud = frame_to_cloud(frame)
    _assert_table_plane(frame, cloud.plane)
    for pad in (2, 3, 4):
        assert _object_share(frame, pad) > 0.8, pad


@pytest.mark.parametrize("view", POSED_AND_BARE, ids=["posed", "bare"])
@pytest.mark.slow
def test_a_wall_behind_the_table_is_neither_table_nor_object(
    view: Callable[[RgbdFrame], RgbdFrame],
) -> None:
    frame = view(sc.wall_behind_table())
    cloud = frame_to_cloud(frame)
    if np.allclose(frame.T_world_cam, np.eye(4)):
        T = sc.look_at(np.asarray((0.35, -0.15, 0.45)), np.asarray((-0.05, 0.6, 0.1)))
        expected = TABLE @ T
        np.testing.assert_allclose(cloud.plane[:3], expected[:3], atol=0.02)
    else:
        _assert_table_plane(frame, cloud.plane)
    assert cloud.gt_labels is not None
    assert np.mean(cloud.gt_labels == 8) < 0.02  # the wall
    assert _object_share(frame, 2) > 0.85


@pytest.mark.slow
def test_objects_on_every_piece_of_a_split_table_are_kept() -> None:
    # the bar cuts the table in two; the box stands on the smaller, far piece
    frame = sc.bar_across_table()
    assert _object_share(frame, 3) > 0.85
    assert _object_share(frame, 2) > 0.85


@pytest.mark.parametrize("view", POSED_AND_BARE, ids=["posed", "bare"])
@pytest.mark.slow
def test_a_slab_beyond_the_seen_table_survives_depth_noise(
    view: Callable[[RgbdFrame], RgbdFrame],
) -> None:
    # the 15 mm slab covers the table at the image's edge: half its footprint lies beyond
    # the hull of the table that is seen, and it is a thin layer joined to the table
    frame = view(sc.with_depth_noise(sc.slab_at_the_edge_of_view(), 0.0015))
    assert _object_share(frame, 2) > 0.95
    assert _object_share(frame, 3) > 0.9
    assert _object_share(frame, 4) > 0.9


def _layer_case() -> tuple[np.ndarray, np.ndarray]:
    """Anchors (the seen table, z = 0, x < 0) and a grid of uv points beyond it (x ≥ 0)."""
    g = np.arange(0.0, 0.2, 0.004)
    table = np.array([(x, y, 0.0) for x in np.arange(-0.3, 0.0, 0.004) for y in g])
    uv = np.array([(x, y) for x in np.arange(0.004, 0.2, 0.004) for y in g])
    return table, uv


def test_a_thin_layer_joined_to_the_table_is_kept_and_a_wall_is_not() -> None:
    table, uv = _layer_case()
    rng = np.random.default_rng(0)
    slab_h = 0.015 + rng.normal(0.0, 0.002, len(uv))  # a 15 mm slab's top, noisy
    slab = np.column_stack([uv, slab_h])
    cfg = TableConfig()
    assert thin_layer_beyond(uv, slab_h, slab, table, cfg).all()
    # the same layer 10 cm from the seen table is nothing joined to it
    far = slab + np.array([0.1, 0.0, 0.0])
    assert not thin_layer_beyond(far[:, :2], slab_h, far, table, cfg).any()
    # a wall rising from the table's seen edge: every column spans its height
    z = np.arange(0.01, 0.4, 0.004)
    wall = np.array([(0.002, y, h) for y in np.arange(0.0, 0.2, 0.004) for h in z])
    assert not thin_layer_beyond(wall[:, :2], wall[:, 2], wall, table, cfg).any()
    assert not thin_layer_beyond(uv, slab_h, slab, np.zeros((0, 3)), cfg).any()


def test_plane_pixels_apart_from_the_table_are_not_table() -> None:
    # a strip on the plane's height far from the table, across a gap below the plane (where
    # a wall crosses the plane's extension) is not part of the table
    h, w = 40, 60
    height = np.full((h, w), -0.2)
    height[20:, :] = 0.0  # the table
    height[25:30, 20:30] = 0.05  # an object on it
    height[2:4, :] = 0.0  # the strip
    height[:2, :] = 0.3  # the wall above the strip
    pix = np.arange(h * w, dtype=np.int64)
    on = table_pixels(height.reshape(-1), pix, (h, w), 0.6, TableConfig())
    on_img = on.reshape(h, w)
    assert on_img[20:, :].sum() == (height[20:, :] == 0.0).sum()
    assert not on_img[:20].any()


@pytest.mark.slow
def test_table_fit_is_deterministic_and_ignores_point_order() -> None:
    frame = sc.books_on_table()
    pts, _ = backproject(frame)
    a = find_table(pts, frame.T_world_cam, 0.6)
    b = find_table(pts, frame.T_world_cam, 0.6)
    np.testing.assert_array_equal(a.plane, b.plane)
    perm = np.random.default_rng(1).permutation(len(pts))
    c = find_table(pts[perm], frame.T_world_cam, 0.6)
    np.testing.assert_allclose(c.plane, a.plane, atol=2e-3)


@pytest.mark.slow
def test_mosd_cluttered_desk_plane_is_the_desk() -> None:
    root = data_dir() / "mosd-complex"
    paths = sorted(root.glob("complex*.pcd"))
    if not paths:
        pytest.skip(f"mOSD complex scenes not found at {root}")
    from hw.replay import load_frame

    for path in paths:
        frame = load_frame(path)
        assert frame.labels is not None
        pts, pix = backproject(frame)
        lab = frame.labels.reshape(-1)[pix]
        plane = find_table(pts, frame.T_world_cam, 0.6).plane
        on = np.abs(pts @ plane[:3] + plane[3]) < 0.01
        desk = (lab >= 1) & (lab <= 9)
        assert np.mean(desk[on]) > 0.9, path.name
        assert np.mean(on[desk]) > 0.9, path.name


def test_noise_height_threshold_follows_the_table_noise() -> None:
    rng = np.random.default_rng(0)
    clean = rng.normal(0.0, 0.0002, 5000)
    noisy = rng.normal(0.0, 0.004, 5000)
    mid = rng.normal(0.0, 0.0012, 5000)
    assert noise_height_threshold(clean, 0.012, 0.004, 4.0) == 0.004
    assert noise_height_threshold(noisy, 0.012, 0.004, 4.0) == 0.012
    assert 0.004 < noise_height_threshold(mid, 0.012, 0.004, 4.0) < 0.006
    assert noise_height_threshold(clean[:50], 0.012, 0.004, 4.0) == 0.012  # too few points


@pytest.mark.slow
def test_ransac_runs_on_one_open3d_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    # Open3D's RANSAC shares one seeded generator between its threads: only on one thread
    # does the seed fix the plane (on mOSD two runs gave tables of 3629 and 3627 points)
    import open3d as o3d

    seen: list[int] = []
    real = o3d.geometry.PointCloud.segment_plane

    def spy(self: o3d.geometry.PointCloud, *args: object, **kwargs: object) -> object:
        seen.append(int(o3d.utility.get_max_threads()))
        return real(self, *args, **kwargs)

    before = int(o3d.utility.get_max_threads())
    monkeypatch.setattr(o3d.geometry.PointCloud, "segment_plane", spy)
    frame = sc.books_on_table()
    pts, _ = backproject(frame, 3.0)
    find_table(pts, frame.T_world_cam, 0.5)
    assert seen and set(seen) == {1}
    assert int(o3d.utility.get_max_threads()) == before


def test_the_push_support_plane_is_fitted_on_one_seeded_thread(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the push pipeline's plane goes through the same fitter as the table's
    import open3d as o3d

    from perception.push.cloud import fit_support_plane, organise

    seen: list[int] = []
    real = o3d.geometry.PointCloud.segment_plane

    def spy(self: o3d.geometry.PointCloud, *args: object, **kwargs: object) -> object:
        seen.append(int(o3d.utility.get_max_threads()))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(o3d.geometry.PointCloud, "segment_plane", spy)
    cloud = organise(sc.books_on_table())
    first, again = fit_support_plane(cloud), fit_support_plane(cloud)
    assert seen and set(seen) == {1}
    np.testing.assert_array_equal(first, again)
    assert abs(first[2]) > 0.99  # the desk of this scene is level in the world frame
