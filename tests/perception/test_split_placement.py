"""Where a split lands: between touching objects of unequal size, and a piece next to a
segment of another colour stays a segment of its own (small inline clouds)."""

from __future__ import annotations

import numpy as np

from bus.acts import Relation
from perception.resegment import split_segment
from perception.segment import make_segmentation
from perception.types import SceneCloud, Segmentation

GREEN = (0.1, 0.7, 0.1)
YELLOW = (0.95, 0.85, 0.1)
BLUE = (0.1, 0.2, 0.9)


def _box(lo: tuple[float, float, float], size: tuple[float, float, float]) -> np.ndarray:
    axes = [np.arange(lo[k], lo[k] + size[k] + 1e-9, 0.01) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def _cloud(
    boxes: list[tuple[np.ndarray, tuple[float, float, float]]],
) -> tuple[SceneCloud, np.ndarray]:
    pts = np.concatenate([b for b, _ in boxes])
    colors = np.concatenate([np.tile(c, (len(b), 1)) for b, c in boxes]).astype(np.float32)
    gt = np.concatenate([np.full(len(b), k + 1) for k, (b, _) in enumerate(boxes)]).astype(np.int32)
    T = np.eye(4)  # the camera 0.8 m in front, looking along +y
    T[:3, :3] = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
    T[:3, 3] = [0.0, -0.8, 0.5]
    return SceneCloud(pts, colors, np.arange(len(pts)), (1, len(pts)), T_world_cam=T), gt


def _purity(seg: Segmentation, gt: np.ndarray) -> dict[int, float]:
    """For each ground-truth object, the share of its points in its most common segment."""
    return {
        int(o): float(np.bincount(seg.labels[gt == o]).max() / np.count_nonzero(gt == o))
        for o in np.unique(gt)
    }


def test_split_lands_between_touching_boxes_of_unequal_size() -> None:
    # a 15 cm box and a 4 cm box side by side, touching: the box's middle is inside the big one
    cloud, gt = _cloud(
        [
            (_box((-0.10, 0.0, 0.0), (0.15, 0.06, 0.06)), GREEN),
            (_box((0.06, 0.0, 0.0), (0.04, 0.06, 0.06)), YELLOW),
        ]
    )
    one = make_segmentation(cloud, np.ones(len(gt), dtype=np.int32))
    two = split_segment(one, 1, 2, Relation.NEXT_TO)
    assert two.n_segments == 2
    assert min(_purity(two, gt).values()) > 0.95
    assert len(np.unique(two.labels[gt == 1])) == 1  # the big box is not cut
    assert set(np.unique(two.labels[gt == 2])) != set(np.unique(two.labels[gt == 1]))


def _end_and_neighbour(
    neighbour_colour: tuple[float, float, float],
) -> tuple[Segmentation, np.ndarray]:
    """Segment 1: the left 8 cm of a 12 cm green box (or a box of ``neighbour_colour``);
    segment 2: the box's right 4 cm (green) and a yellow box touching it on the right."""
    cloud, gt = _cloud(
        [
            (_box((-0.12, 0.0, 0.0), (0.07, 0.06, 0.06)), neighbour_colour),
            (_box((-0.04, 0.0, 0.0), (0.03, 0.06, 0.06)), GREEN),
            (_box((0.0, 0.0, 0.0), (0.08, 0.06, 0.06)), YELLOW),
        ]
    )
    return make_segmentation(cloud, np.array([0, 1, 2, 2], dtype=np.int32)[gt]), gt


def test_a_piece_of_another_colour_than_its_neighbour_stays() -> None:
    seg, gt = _end_and_neighbour(BLUE)
    out = split_segment(seg, 2, 2, Relation.NEXT_TO)
    assert out.n_segments == 3
    assert min(_purity(out, gt).values()) > 0.95
    assert len({int(np.bincount(out.labels[gt == o]).argmax()) for o in (1, 2, 3)}) == 3
