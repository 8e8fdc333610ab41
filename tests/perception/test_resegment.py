"""Re-segmentation: split along a relation, merge, add a missed object."""

from __future__ import annotations

import numpy as np
import pytest
import seg_scenes as sc

from bus.acts import Relation
from bus.errors import InputError
from perception.resegment import add_object, merge_segments, split_axis, split_segment
from perception.segment import make_segmentation, segment_frame
from perception.types import Segmentation


def _as_one(seg: Segmentation) -> Segmentation:
    """The same cloud with every object point in one segment."""
    return make_segmentation(seg.cloud, (seg.labels > 0).astype(np.int32))


def _pure(seg: Segmentation) -> list[float]:
    assert seg.cloud.gt_labels is not None
    out = []
    for s in seg.segments:
        c = np.bincount(seg.cloud.gt_labels[seg.labels == s.id])
        out.append(float(c.max() / c.sum()))
    return out


@pytest.mark.slow
def test_split_on_top_of_separates_a_stacked_pair() -> None:
    one = _as_one(segment_frame(sc.stacked_boxes()))
    assert one.n_segments == 1
    np.testing.assert_allclose(split_axis(one, 1, Relation.TOP_OF), one.cloud.plane[:3])
    two = split_segment(one, 1, 2, Relation.TOP_OF)
    assert two.n_segments == 2
    assert min(_pure(two)) > 0.9
    # the lower piece keeps the id; the upper one is new and "on top"
    assert two.segment(2).centroid_world[2] > two.segment(1).centroid_world[2]
    assert "on top" in two.segment(2).place


@pytest.mark.slow
def test_split_next_to_separates_a_side_by_side_pair() -> None:
    one = _as_one(segment_frame(sc.two_touching_boxes()))
    axis = split_axis(one, 1, Relation.NEXT_TO)
    assert abs(axis @ one.cloud.table_axes()[0]) > 0.9
    two = split_segment(one, 1, 2, Relation.NEXT_TO)
    assert two.n_segments == 2
    assert min(_pure(two)) > 0.9


@pytest.mark.slow
def test_in_front_of_axis_is_along_the_view() -> None:
    one = _as_one(segment_frame(sc.two_touching_boxes()))
    axis = split_axis(one, 1, Relation.IN_FRONT_OF)
    assert abs(axis @ one.cloud.table_axes()[1]) > 0.9


@pytest.mark.slow
def test_merge_merges_and_keeps_ids_contiguous() -> None:
    seg = segment_frame(sc.two_touching_boxes())
    merged = merge_segments(seg, 2, 1)
    assert merged.n_segments == 1
    np.testing.assert_array_equal(merged.labels > 0, seg.labels > 0)
    assert merged.segments[0].n_points == sum(s.n_points for s in seg.segments)
    with pytest.raises(InputError):
        merge_segments(seg, 1, 1)
    with pytest.raises(InputError):
        merge_segments(seg, 1, 7)


@pytest.mark.slow
def test_add_object_splits_when_the_count_is_too_low() -> None:
    one = _as_one(segment_frame(sc.two_touching_boxes()))
    two = add_object(one, 2)
    assert two.n_segments == 2
    assert min(_pure(two)) > 0.9
    assert add_object(two, 2) is two


@pytest.mark.slow
def test_add_object_takes_unexplained_points_first() -> None:
    seg = segment_frame(sc.two_apart_boxes())
    labels = seg.labels.copy()
    labels[labels == 2] = 0  # "missed" the second box
    missed = make_segmentation(seg.cloud, labels)
    back = add_object(missed, 2)
    assert back.n_segments == 2
    assert np.mean(back.labels[seg.labels == 2] > 0) > 0.95
    assert min(_pure(back)) > 0.95


@pytest.mark.slow
def test_bad_requests_are_input_errors() -> None:
    seg = segment_frame(sc.two_touching_boxes())
    with pytest.raises(InputError):
        split_segment(seg, 5, 2, Relation.NEXT_TO)
    with pytest.raises(InputError):
        split_segment(seg, 1, 0, Relation.NEXT_TO)
    with pytest.raises(InputError, match="too few"):
        split_segment(seg, 1, 10_000, None)
    assert split_segment(seg, 1, 1, None) is seg
