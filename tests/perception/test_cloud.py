"""frame_to_cloud: plane removal, table extent, pixel map, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import seg_scenes as sc
from conftest import data_dir

from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.cloud import CloudConfig, frame_to_cloud


def test_no_valid_depth_raises_input_error() -> None:
    frame = sc.two_touching_boxes()
    bad = dataclasses.replace(frame, depth=np.full_like(frame.depth, np.nan))
    with pytest.raises(InputError, match="no valid depth"):
        frame_to_cloud(bad)


def test_empty_table_gives_empty_cloud() -> None:
    cloud = frame_to_cloud(sc.empty_table())
    assert len(cloud) == 0
    assert cloud.label_image(np.zeros(0, np.int32)).shape == (sc.H, sc.W)
    assert abs(cloud.plane[2]) > 0.99


def test_boxes_kept_table_removed_plane_up() -> None:
    frame = sc.two_touching_boxes()
    cloud = frame_to_cloud(frame)
    assert len(cloud) > 200
    np.testing.assert_allclose(cloud.plane[:3], [0, 0, 1], atol=0.02)
    assert cloud.plane[3] == pytest.approx(0.0, abs=0.005)
    h = cloud.height_above_plane()
    assert h.min() > CloudConfig().min_height_floor_m - 1e-9
    assert cloud.gt_labels is not None
    assert set(np.unique(cloud.gt_labels)) <= {2, 3}
    # every object pixel seen above the table comes back on the grid
    img = cloud.label_image(np.ones(len(cloud), np.int32))
    assert frame.labels is not None
    seen_high = (frame.labels >= 2) & (img > 0)
    assert seen_high.sum() / (frame.labels >= 2).sum() > 0.85
    assert np.all(frame.labels[img > 0] >= 2)


def test_table_axes_right_handed_and_up() -> None:
    cloud = frame_to_cloud(sc.two_touching_boxes())
    R = cloud.table_axes()
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[2], cloud.plane[:3])
    assert R[0] @ cloud.T_world_cam[:3, 0] > 0.9  # x is the camera's right


def test_frame_without_colour_still_works() -> None:
    frame = sc.render([sc.Box((-0.05, 0.4, 0.0), (0.1, 0.1, 0.1), sc.RED, 2)], with_color=False)
    assert not frame.rgb.any()
    cloud = frame_to_cloud(frame)
    assert len(cloud) > 100
    assert not cloud.colors.any()


def test_objects_outside_the_table_are_dropped() -> None:
    frame = sc.render(
        [
            sc.Box((-0.05, 0.40, 0.0), (0.08, 0.08, 0.08), sc.RED, 2),
            sc.Box((0.45, 0.40, 0.0), (0.08, 0.08, 0.08), sc.BLUE, 3),  # beyond the table edge
        ],
        table_half_m=0.3,
    )
    cloud = frame_to_cloud(frame)
    assert cloud.gt_labels is not None
    assert 2 in cloud.gt_labels
    assert np.mean(cloud.gt_labels == 3) < 0.05


def test_mosd_scene_plane_and_objects() -> None:
    root = data_dir() / "mosd-learn"
    if not (root / "learn0.pcd").is_file():
        pytest.skip(f"mOSD data not found at {root}")
    from hw.replay import load_frame

    frame = load_frame(root / "learn0.pcd")
    cloud = frame_to_cloud(frame)
    assert frame.labels is not None
    objects = frame.labels // 10 >= 2
    img = cloud.label_image(np.ones(len(cloud), np.int32)) > 0
    assert (img & objects).sum() / objects.sum() > 0.9
    assert (img & objects).sum() / img.sum() > 0.97
    # camera frame, y down: the table normal points up, i.e. towards -y and the camera
    assert cloud.plane[1] < -0.5


def _flat_pad() -> RgbdFrame:
    """A 7 mm thin red pad (a sponge cloth, scissors' blades) beside a 6 cm box."""
    return sc.render(
        [
            sc.Box((-0.12, 0.40, 0.0), (0.10, 0.08, 0.007), sc.RED, 2),
            sc.Box((0.04, 0.40, 0.0), (0.06, 0.06, 0.06), sc.BLUE, 3),
        ]
    )


def test_low_object_kept_on_clean_depth() -> None:
    frame = _flat_pad()
    cloud = frame_to_cloud(frame)
    assert cloud.gt_labels is not None
    img = cloud.label_image(np.ones(len(cloud), np.int32))
    assert frame.labels is not None
    pad = frame.labels == 2
    assert np.count_nonzero(pad & (img > 0)) > 0.8 * np.count_nonzero(pad)
    assert np.count_nonzero((frame.labels == 1) & (img > 0)) == 0  # no table point


def test_noisy_depth_keeps_the_full_margin() -> None:
    frame = _flat_pad()
    rng = np.random.default_rng(3)
    valid = frame.depth > 0
    depth = frame.depth.copy()
    depth[valid] += rng.normal(0.0, 0.004, np.count_nonzero(valid)).astype(np.float32)
    cloud = frame_to_cloud(dataclasses.replace(frame, depth=depth))
    assert cloud.gt_labels is not None
    # the 7 mm pad is within the noise's margin: (nearly) all of it is left to the table
    assert np.count_nonzero(cloud.gt_labels == 2) < 0.1 * np.count_nonzero(cloud.gt_labels == 3)
    assert cloud.height_above_plane().min() > CloudConfig().min_height_m - 0.003
