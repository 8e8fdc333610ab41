"""Segment labels in the pictures sit on the segment they name, inside the image."""

from __future__ import annotations

import numpy as np

from behaviours.images import label_anchor, overlay


def test_the_anchor_is_the_segment_pixel_farthest_from_its_boundary() -> None:
    ell = np.zeros((40, 40), bool)
    ell[5:35, 5:12] = True  # an L: a tall bar and a foot
    ell[28:35, 5:35] = True
    x, y = label_anchor(ell)
    assert ell[y, x]  # inside the L, not at its centroid (which lies outside it)
    ys, xs = np.nonzero(ell)
    assert not ell[int(ys.mean()), int(xs.mean())]
    edge = np.zeros((30, 30), bool)
    edge[:, 26:] = True  # a strip along the image's right edge
    x, y = label_anchor(edge)
    assert edge[y, x] and x < 29  # the edge is boundary too: not on the last column
    two = np.zeros((30, 60), bool)
    two[10:14, 2:6] = True  # a small piece
    two[5:25, 30:55] = True  # the widest piece
    x, y = label_anchor(two)
    assert 30 <= x < 55 and 5 <= y < 25


def _box_of_label(img: np.ndarray) -> tuple[slice, slice]:
    """Rows and columns of the dark label box (RGB (20, 20, 20))."""
    dark = np.all(img == 20, axis=-1)
    rows, cols = np.nonzero(dark)
    return slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1)


def test_a_label_is_drawn_on_its_segment_and_inside_the_image() -> None:
    """A long thin segment and one against the right edge: each label is centred on its own
    segment (before: to the right of the segment's rightmost pixel, far from a long one's
    middle, and shifted away from one at the edge)."""
    h, w = 120, 600  # wide enough not to be enlarged
    rgb = np.full((h, w, 3), 200, np.uint8)
    for mask_of in (
        lambda lab: lab.__setitem__((slice(55, 65), slice(20, 580)), 1),  # a bar across
        lambda lab: lab.__setitem__((slice(0, 120), slice(560, 600)), 1),  # the right edge
        lambda lab: lab.__setitem__((slice(100, 120), slice(0, 200)), 1),  # bottom left
    ):
        labels = np.zeros((h, w), np.int32)
        mask_of(labels)
        img = overlay(rgb, labels, names={1: "yellow"}, said={1: "front yellow"})
        rows, cols = _box_of_label(img)
        assert img.shape[:2] == (h, w)
        cy, cx = (rows.start + rows.stop) // 2, (cols.start + cols.stop) // 2
        seg_rows, seg_cols = np.nonzero(labels == 1)
        assert seg_rows.min() <= cy <= seg_rows.max(), (rows, cols)
        assert (labels[rows, cols] == 1).any(), (rows, cols)  # the label covers its segment
        if (seg_cols.max() - seg_cols.min()) > 300:  # a long segment: labelled at its middle
            assert abs(cx - (seg_cols.min() + seg_cols.max()) / 2) < 20, (rows, cols)


def test_labels_of_neighbours_do_not_cover_each_other() -> None:
    import cv2

    h, w = 200, 600
    labels = np.zeros((h, w), np.int32)
    labels[80:120, 200:300] = 1  # two boxes side by side: their anchors 100 px apart,
    labels[80:120, 300:400] = 2  # closer than their labels are wide
    said = {1: "leftmost grey", 2: "rightmost yellow"}
    img = overlay(np.full((h, w, 3), 200, np.uint8), labels, {1: "grey", 2: "yellow"}, said=said)
    dark = np.all(img == 20, axis=-1).astype(np.uint8)
    _, _, stats, _ = cv2.connectedComponentsWithStats(dark)
    boxes = [tuple(b[:4]) for b in stats[1:] if b[4] > 500]  # not the letters' dark dots
    assert len(boxes) == 2, boxes  # two label boxes apart, not one drawn over the other


def _intersect(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def test_eight_packed_segments_get_labels_that_do_not_overlap() -> None:
    """Eight small segments in two touching rows of four, each narrower than its label
    (an eight-object table seen from the camera): no two label boxes intersect, and each
    label stays near its segment."""
    from behaviours.images import label_box, label_spots

    h, w = 480, 640
    labels = np.zeros((h, w), np.int32)
    for k in range(8):
        y, x = 200 + 30 * (k // 4), 220 + 50 * (k % 4)
        labels[y : y + 30, x : x + 50] = k + 1
    texts = {k: f"{k}* back left light brown" for k in range(1, 9)}
    spots = label_spots(labels, texts)
    assert sorted(spots) == list(range(1, 9))
    boxes = {k: label_box(texts[k], x, y, labels.shape) for k, (x, y) in spots.items()}
    for a in boxes:
        for b in boxes:
            if a < b:
                assert not _intersect(boxes[a], boxes[b]), (a, b, boxes[a], boxes[b])
    for k, (x, y) in spots.items():
        ys, xs = np.nonzero(labels == k)
        assert np.hypot(x - xs.mean(), y - ys.mean()) < 200, (k, x, y)


def test_a_free_label_stays_on_its_anchor_and_a_full_image_keeps_the_anchors() -> None:
    from behaviours.images import label_anchor, label_spots

    labels = np.zeros((60, 400), np.int32)
    labels[10:50, 10:60] = 1
    labels[10:50, 300:390] = 2
    spots = label_spots(labels, {1: "1 red", 2: "2 blue"})
    assert spots == {1: label_anchor(labels == 1), 2: label_anchor(labels == 2)}
    tiny = np.zeros((20, 40), np.int32)  # no room for a second label anywhere
    tiny[:, :20], tiny[:, 20:] = 1, 2
    spots = label_spots(tiny, {1: "1 a long name", 2: "2 another long name"})
    assert spots[2] == label_anchor(tiny == 2)
