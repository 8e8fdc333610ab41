"""segment_frame / segment_cloud on synthetic scenes and (when present) on mOSD."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
import seg_scenes as sc
from conftest import data_dir
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bus.errors import InputError
from perception.cloud import frame_to_cloud
from perception.segment import SegmentConfig, permute, segment_cloud, segment_frame
from perception.types import SceneCloud, Segmentation


def _purity(seg: Segmentation) -> list[tuple[int, float]]:
    """(majority gt label, fraction) of every segment."""
    assert seg.cloud.gt_labels is not None
    out = []
    for s in seg.segments:
        counts = np.bincount(seg.cloud.gt_labels[seg.labels == s.id])
        out.append((int(np.argmax(counts)), float(counts.max() / counts.sum())))
    return out


@pytest.mark.slow
def test_touching_boxes_of_different_colour_are_separated() -> None:
    seg = segment_frame(sc.two_touching_boxes())
    assert seg.n_segments == 2
    pur = _purity(seg)
    assert sorted(g for g, _ in pur) == [2, 3]
    assert all(f > 0.95 for _, f in pur)
    assert sorted(s.color for s in seg.segments) == ["blue", "red"]
    img = seg.label_image()
    assert img.dtype == np.uint16
    assert img.shape == (sc.H, sc.W)
    assert set(np.unique(img)) == {0, 1, 2}


@pytest.mark.slow
def test_same_colour_boxes_apart_are_two_segments() -> None:
    seg = segment_frame(sc.two_apart_boxes())
    assert seg.n_segments == 2
    assert all(f > 0.95 for _, f in _purity(seg))
    # ids run left to right
    x = [s.centroid_world[0] for s in seg.segments]
    assert x == sorted(x)


def test_empty_table_gives_zero_segments() -> None:
    seg = segment_frame(sc.empty_table())
    assert seg.n_segments == 0
    assert not seg.label_image().any()


def test_no_valid_depth_is_an_input_error() -> None:
    frame = sc.two_touching_boxes()
    with pytest.raises(InputError):
        segment_frame(dataclasses.replace(frame, depth=np.zeros_like(frame.depth)))


@pytest.mark.slow
def test_frame_without_colour_segments_by_geometry() -> None:
    frame = sc.render(
        [
            sc.Box((-0.14, 0.40, 0.0), (0.07, 0.07, 0.07), sc.RED, 2),
            sc.Box((0.07, 0.40, 0.0), (0.07, 0.07, 0.07), sc.RED, 3),
        ],
        with_color=False,
    )
    seg = segment_frame(frame)
    assert seg.n_segments == 2
    assert all(s.color == "black" for s in seg.segments)


@functools.lru_cache(maxsize=1)
def _reference() -> tuple[SceneCloud, np.ndarray, np.ndarray]:
    frame = sc.two_touching_boxes()
    cloud = frame_to_cloud(frame)
    return cloud, frame.rgb, segment_cloud(cloud, rgb=frame.rgb).labels


@pytest.mark.slow
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_labels_do_not_depend_on_point_order(seed: int) -> None:
    cloud, rgb, ref = _reference()
    order = np.random.default_rng(seed).permutation(len(cloud))
    labels = segment_cloud(permute(cloud, order), rgb=rgb).labels
    assert {1, 2} <= set(np.unique(ref).tolist())  # two boxes: a non-trivial labelling
    np.testing.assert_array_equal(labels, ref[order])


@pytest.mark.slow
def test_mosd_scene_is_segmented_well() -> None:
    root = data_dir() / "mosd-learn"
    if not (root / "learn3.pcd").is_file():
        pytest.skip(f"mOSD data not found at {root}")
    from hw.replay import load_frame
    from perception.metrics import evaluate, mosd_objects

    frame = load_frame(root / "learn3.pcd")
    assert frame.labels is not None
    seg = segment_frame(frame, SegmentConfig())
    m = evaluate(seg.label_image(), mosd_objects(frame.labels))
    assert m.overlap_f > 0.9


@pytest.mark.slow
def test_ocid_empty_table_has_no_segments() -> None:
    rgb = data_dir() / "ocid-easy" / "rgb" / "result_2018-08-24-13-22-52.png"
    if not rgb.is_file():
        pytest.skip(f"OCID data not found at {rgb}")
    from hw.replay import Intrinsics, load_frame

    frame = load_frame(rgb, Intrinsics(615.0, 615.0, 320.0, 240.0))
    assert frame.labels is not None
    assert frame.labels.max() < 3  # the recording shows no object
    assert segment_frame(frame).n_segments == 0


def _strip_cloud() -> tuple[object, np.ndarray]:
    """A 1 × 30 grid of points along x: pixels 0-9, 10-19, 20-29 (three blobs)."""
    from perception.types import SceneCloud

    n = 30
    pts = np.stack([np.arange(n) * 0.01, np.zeros(n), np.full(n, 0.05)], axis=1)
    cloud = SceneCloud(
        points_world=pts,
        colors=np.full((n, 3), 0.5, np.float32),
        pixel_index=np.arange(n, dtype=np.int64),
        image_shape=(1, n),
    )
    return cloud, np.arange(n)


def test_impose_known_gives_a_verified_object_back_its_own_segment() -> None:
    from perception.segment import impose_known, make_segmentation

    cloud, x = _strip_cloud()
    merged = make_segmentation(cloud, np.where(x < 20, 1, 2).astype(np.int32))  # 0-19 as one
    cloud.colors[:10] = [0.1, 0.2, 0.9]  # the neighbour merged with it is blue
    known = (x >= 10) & (x < 20)  # the pushed object: pixels 10-19
    out = impose_known(merged, [known.reshape(1, -1)], min_points=3)
    labels = out.labels
    assert out.n_segments == 3
    assert len(set(labels[:10])) == 1 and len(set(labels[10:20])) == 1
    assert labels[0] != labels[10] != labels[20]


def test_impose_known_lets_the_object_absorb_its_own_rim() -> None:
    from perception.segment import impose_known, make_segmentation

    cloud, x = _strip_cloud()
    seg = make_segmentation(cloud, np.where(x < 20, 1, 2).astype(np.int32))
    known = x < 17  # the object verified without its last 3 pixels (3 < 0.25 × 20)
    out = impose_known(seg, [known.reshape(1, -1)], min_points=2)
    assert out.n_segments == 2
    assert len(set(out.labels[:20])) == 1
    # a remnant of another colour is another object, however small
    cloud.colors[17:20] = [0.9, 0.1, 0.1]
    out = impose_known(seg, [known.reshape(1, -1)], min_points=2)
    assert out.n_segments == 3 and out.labels[17] != out.labels[0]


def test_impose_known_joins_a_touching_remnant_of_the_objects_colour() -> None:
    from perception.segment import impose_known, make_segmentation

    cloud, x = _strip_cloud()
    seg = make_segmentation(cloud, np.where(x < 20, 1, 2).astype(np.int32))
    known = x < 10  # verified: half of the segment; the other half touches it, same colour
    out = impose_known(seg, [known.reshape(1, -1)], min_points=2)
    assert out.n_segments == 2 and len(set(out.labels[:20])) == 1
    # the same remnant 5 cm away is another object
    cloud.points_world[10:20, 0] += 0.05
    out = impose_known(seg, [known.reshape(1, -1)], min_points=2)
    assert out.n_segments == 3


def test_impose_known_with_nothing_known_changes_nothing() -> None:
    from perception.segment import impose_known, make_segmentation

    cloud, x = _strip_cloud()
    seg = make_segmentation(cloud, np.where(x < 20, 1, 2).astype(np.int32))
    assert impose_known(seg, [], min_points=3) is seg
    with pytest.raises(ValueError, match="fewer than the frame"):
        impose_known(seg, [np.ones((1, 5), bool)], min_points=3)


def test_impose_known_keeps_separate_parts_of_a_known_mask_apart() -> None:
    from perception.segment import impose_known, make_segmentation

    cloud, _ = _strip_cloud()
    cloud.points_world[15:, 0] += 0.05  # pixels 0-14 and 15-29: two parts 6 cm apart
    seg = make_segmentation(cloud, np.ones(30, np.int32))
    out = impose_known(seg, [np.ones((1, 30), bool)], min_points=3)
    assert out.n_segments == 2 and out.labels[0] != out.labels[20]


@pytest.mark.slow
def test_frame_to_labels_is_deterministic() -> None:
    # every random step (RANSAC, table-colour sample, GMM init) is seeded: same frame, same labels
    frame = sc.stacked_boxes()
    first = segment_frame(frame)
    second = segment_frame(frame)
    assert first.n_segments >= 2
    np.testing.assert_array_equal(first.cloud.points_world, second.cloud.points_world)
    np.testing.assert_array_equal(first.labels, second.labels)


def test_the_seeds_and_the_merge_share_one_normal_estimate(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import open3d as o3d

    calls: list[int] = []
    real = o3d.geometry.PointCloud.estimate_normals

    def spy(self: o3d.geometry.PointCloud, *args: object, **kwargs: object) -> object:
        calls.append(len(self.points))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(o3d.geometry.PointCloud, "estimate_normals", spy)
    frame = sc.books_on_table()
    seg = segment_frame(frame)
    assert seg.n_segments >= 2  # seeds found and the merge ran over several segments
    assert calls == [len(seg.cloud)]
