"""Re-segmentation of only what changed (perception/incremental) on small synthetic scenes."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import seg_scenes as sc

from bus.messages import RgbdFrame
from bus.perception_msgs import SegmentRequest
from perception.incremental import IncrementalConfig, changed_pixels, segment_changed
from perception.segment import segment_frame
from perception.service import PerceptionService
from perception.types import Segmentation

RED, BLUE, GREEN = sc.RED, sc.BLUE, sc.GREEN


@functools.cache
def _scene(green_x: float, green_y: float = 0.40) -> RgbdFrame:
    """A red, a blue and a green box apart; the green one at ``green_x``, ``green_y``."""
    return sc.render(
        [
            sc.Box((-0.20, 0.40, 0.0), (0.07, 0.07, 0.07), RED, 2),
            sc.Box((-0.05, 0.40, 0.0), (0.07, 0.07, 0.07), BLUE, 3),
            sc.Box((green_x, green_y, 0.0), (0.07, 0.07, 0.07), GREEN, 4),
        ]
    )


@functools.cache
def _whole(green_x: float, green_y: float = 0.40) -> Segmentation:
    """The whole segmentation of :func:`_scene` (shared by the tests; not modified)."""
    return segment_frame(_scene(green_x, green_y))


def _pixels_of(seg: Segmentation, gt: np.ndarray, label: int) -> np.ndarray:
    """(H, W) bool, the pixels of the segment holding most of ground-truth object ``label``."""
    img = seg.label_image()
    ids, counts = np.unique(img[(gt == label) & (img > 0)], return_counts=True)
    assert len(ids), f"no segment on object {label}"
    return np.asarray(img == ids[int(np.argmax(counts))])


def _f(mask: np.ndarray, gt: np.ndarray) -> float:
    inter = np.count_nonzero(mask & gt)
    return 2.0 * inter / max(np.count_nonzero(mask) + np.count_nonzero(gt), 1)


def test_identical_frames_change_no_pixel() -> None:
    frame = _scene(0.10)
    assert not changed_pixels(frame, frame, IncrementalConfig()).any()


def test_a_moved_box_changes_its_old_and_new_place_only() -> None:
    a, b = _scene(0.10), _scene(0.16)
    changed = changed_pixels(a, b, IncrementalConfig(margin_px=0))
    green = (a.labels == 4) | (b.labels == 4)
    assert changed[green].mean() > 0.5
    assert not changed[(a.labels == 2) | (a.labels == 3)].any()  # red and blue untouched


def test_an_unchanged_regions_segments_are_kept() -> None:
    a, b = _scene(0.10), _scene(0.16)
    seg_a = _whole(0.10)
    result = segment_changed(b, a, seg_a)
    assert not result.whole
    assert len(result.kept) == 2 and len(result.resegmented) == 1
    for label in (2, 3):  # red and blue: the very pixels of their previous segments
        before = _pixels_of(seg_a, a.labels, label)
        after = _pixels_of(result.seg, b.labels, label)
        assert np.array_equal(before, after)


def test_a_changed_region_is_segmented_again() -> None:
    a, b = _scene(0.10), _scene(0.16, 0.46)
    seg_a = _whole(0.10)
    result = segment_changed(b, a, seg_a)
    green = _pixels_of(result.seg, b.labels, 4)
    assert _f(green, b.labels == 4) > 0.9  # where the box is now, not where it was
    assert _f(_pixels_of(seg_a, a.labels, 4), b.labels == 4) < 0.6
    assert result.seg.n_segments == 3


def test_the_result_is_the_whole_segmentations_where_everything_is_separate() -> None:
    a, b = _scene(0.10), _scene(0.16)
    whole = _whole(0.16)
    result = segment_changed(b, a, _whole(0.10))
    assert np.array_equal(result.seg.label_image(), whole.label_image())


def test_another_view_is_segmented_whole() -> None:
    a = _scene(0.10)
    b = sc.render([sc.Box((-0.20, 0.40, 0.0), (0.07, 0.07, 0.07), RED, 2)], eye=(0.0, -0.12, 0.55))
    result = segment_changed(b, a, _whole(0.10))
    assert result.whole and not result.kept
    assert np.array_equal(result.seg.label_image(), segment_frame(b).label_image())


def test_a_segment_the_change_reaches_is_segmented_again() -> None:
    # the red box's pixels are marked changed by a small colour patch on it only: the whole
    # red segment is segmented again, the others are kept
    a = _scene(0.10)
    rgb = a.rgb.copy()
    ys, xs = np.nonzero(a.labels == 2)
    rgb[ys[:5], xs[:5]] = 0
    b = dataclasses.replace(a, rgb=rgb)
    seg_a = _whole(0.10)
    result = segment_changed(b, a, seg_a)
    red = int(np.bincount(seg_a.label_image()[a.labels == 2]).argmax())
    assert result.resegmented == [red]
    assert len(result.kept) == 2


def test_the_service_keeps_the_unchanged_segments_of_the_view_it_segmented_last() -> None:
    a, b = _scene(0.10), _scene(0.16)
    svc = PerceptionService(rank=lambda seg: [])
    first = svc.segment(SegmentRequest(a, rank=False))
    second = svc.segment(SegmentRequest(b, rank=False))
    whole = PerceptionService(rank=lambda seg: [], incremental=IncrementalConfig(enabled=False))
    assert np.array_equal(first.labels, _whole(0.10).label_image())
    again = whole.segment(SegmentRequest(b, rank=False))
    assert second.n_segments == 3 == again.n_segments
    red_first = first.labels[a.labels == 2]
    red_second = second.labels[b.labels == 2]
    assert np.array_equal(red_first > 0, red_second > 0)
