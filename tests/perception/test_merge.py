"""merge_neighbours on small inline clouds: box faces, touching boxes, a box on a box."""

from __future__ import annotations

import numpy as np
import pytest

from perception.attention import rgb_to_lab
from perception.merge import MergeConfig, merge_neighbours, merge_neighbours_rgb

STEP_M = 0.005
CAMERA = np.array([0.35, -0.9, 0.9])


def _face(lo: np.ndarray, hi: np.ndarray, axis: int, at: float) -> np.ndarray:
    """Grid points of the face of box ``lo``…``hi`` at coordinate ``at`` along ``axis``."""
    free = [k for k in range(3) if k != axis]
    u = np.arange(lo[free[0]], hi[free[0]] + 1e-9, STEP_M)
    v = np.arange(lo[free[1]], hi[free[1]] + 1e-9, STEP_M)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    pts = np.zeros((uu.size, 3))
    pts[:, free[0]], pts[:, free[1]], pts[:, axis] = uu.ravel(), vv.ravel(), at
    return pts


def _box(lo: tuple[float, ...], hi: tuple[float, ...]) -> dict[str, np.ndarray]:
    """The faces of a box the camera sees (top, front −y, right +x), by name."""
    a, b = np.array(lo), np.array(hi)
    return {
        "top": _face(a, b, 2, b[2]),
        "front": _face(a, b, 1, a[1]),
        "right": _face(a, b, 0, b[0]),
    }


def _cloud(
    parts: list[tuple[np.ndarray, int, tuple[float, float, float]]], seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points with 1 mm noise, RGB colours, labels) of ``(points, label, rgb)`` parts."""
    rng = np.random.default_rng(seed)
    pts = np.concatenate([p for p, _, _ in parts])
    labels = np.concatenate([np.full(len(p), k) for p, k, _ in parts])
    colors = np.concatenate([np.tile(c, (len(p), 1)) for p, _, c in parts])
    return pts + rng.normal(0.0, 0.001, pts.shape), colors, labels


def _n_segments(labels: np.ndarray) -> int:
    return len(np.unique(labels[labels > 0]))


@pytest.mark.parametrize("seed", [0, 1])
def test_a_box_split_into_faces_becomes_one(seed: int) -> None:
    box = _box((-0.08, -0.05, 0.0), (0.08, 0.05, 0.1))
    pts, col, lab = _cloud(
        [
            (box["top"], 1, (0.80, 0.30, 0.20)),
            (np.concatenate([box["front"], box["right"]]), 2, (0.65, 0.24, 0.16)),  # shaded
        ],
        seed,
    )
    out = merge_neighbours_rgb(pts, col, lab, CAMERA)
    assert _n_segments(out) == 1


def test_a_face_split_by_its_print_becomes_one() -> None:
    # the MRF splits a printed face where its colour changes; the seam is flat, no valley
    box = _box((-0.08, -0.05, 0.0), (0.08, 0.05, 0.1))
    top = box["top"]
    left = top[:, 0] < 0.0
    pts, col, lab = _cloud(
        [
            (top[left], 1, (0.80, 0.75, 0.70)),
            (top[~left], 2, (0.85, 0.60, 0.45)),
            (np.concatenate([box["front"], box["right"]]), 2, (0.70, 0.52, 0.40)),
        ]
    )
    assert _n_segments(merge_neighbours_rgb(pts, col, lab, CAMERA)) == 1


def test_touching_boxes_of_different_colours_stay_two() -> None:
    a = _box((-0.10, -0.05, 0.0), (0.0, 0.05, 0.1))
    b = _box((0.0, -0.05, 0.0), (0.10, 0.05, 0.1))
    pts, col, lab = _cloud(
        [
            (np.concatenate([a["top"], a["front"]]), 1, (0.85, 0.15, 0.10)),
            (np.concatenate([b["top"], b["front"], b["right"]]), 2, (0.10, 0.25, 0.85)),
        ]
    )
    out = merge_neighbours_rgb(pts, col, lab, CAMERA)
    np.testing.assert_array_equal(out, lab)


def test_a_box_on_a_box_stays_two() -> None:
    # same colour: only the concave seam where the top box stands on the lower one parts them
    low = _box((-0.10, -0.10, 0.0), (0.10, 0.10, 0.1))
    high = _box((-0.05, -0.05, 0.1), (0.05, 0.05, 0.2))
    top = low["top"]
    under = (np.abs(top[:, 0]) < 0.05) & (np.abs(top[:, 1]) < 0.05)
    colour = (0.75, 0.55, 0.30)
    pts, col, lab = _cloud(
        [
            (np.concatenate([top[~under], low["front"], low["right"]]), 1, colour),
            (np.concatenate([high["top"], high["front"], high["right"]]), 2, colour),
        ]
    )
    out = merge_neighbours_rgb(pts, col, lab, CAMERA)
    np.testing.assert_array_equal(out, lab)


def test_flat_objects_touching_along_a_sliver_stay_two() -> None:
    # two books lying side by side, same colour, their edges touching along 3 cm only
    a = _box((-0.20, 0.0, 0.0), (0.0, 0.15, 0.02))
    b = _box((0.005, 0.12, 0.0), (0.20, 0.27, 0.02))
    colour = (0.6, 0.6, 0.55)
    pts, col, lab = _cloud([(a["top"], 1, colour), (b["top"], 2, colour)])
    np.testing.assert_array_equal(merge_neighbours_rgb(pts, col, lab, CAMERA), lab)
    # what keeps them apart is the seam's length against their size
    loose = MergeConfig(min_seam_ratio=0.0)
    assert _n_segments(merge_neighbours_rgb(pts, col, lab, CAMERA, loose)) == 1


def test_segments_apart_in_3d_are_never_merged() -> None:
    a = _box((-0.10, -0.05, 0.0), (-0.02, 0.05, 0.1))
    b = _box((0.02, -0.05, 0.0), (0.10, 0.05, 0.1))
    colour = (0.5, 0.5, 0.5)
    pts, col, lab = _cloud(
        [
            (np.concatenate(list(a.values())), 1, colour),
            (np.concatenate(list(b.values())), 2, colour),
        ]
    )
    np.testing.assert_array_equal(merge_neighbours_rgb(pts, col, lab, CAMERA), lab)


def test_background_is_kept_and_a_disabled_merge_changes_nothing() -> None:
    box = _box((-0.08, -0.05, 0.0), (0.08, 0.05, 0.1))
    pts, col, lab = _cloud(
        [
            (box["top"], 1, (0.8, 0.3, 0.2)),
            (box["front"], 2, (0.7, 0.25, 0.18)),
            (box["right"], 0, (0.7, 0.25, 0.18)),
        ]
    )
    out = merge_neighbours_rgb(pts, col, lab, CAMERA)
    np.testing.assert_array_equal(out == 0, lab == 0)
    assert _n_segments(out) == 1
    same = merge_neighbours_rgb(pts, col, lab, CAMERA, MergeConfig(enabled=False))
    np.testing.assert_array_equal(same, lab)


def test_rows_must_match() -> None:
    pts = np.zeros((4, 3))
    with pytest.raises(ValueError, match="one row per point"):
        merge_neighbours(pts, rgb_to_lab(np.zeros((3, 3))), np.ones(4, int), CAMERA)


def test_segments_that_touch_nowhere_skip_the_seam_graph(monkeypatch: pytest.MonkeyPatch) -> None:
    import perception.merge as merge

    calls: list[int] = []
    real = merge.seam_graph

    def counted(*args: object, **kwargs: object) -> merge.SeamGraph:
        calls.append(1)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(merge, "seam_graph", counted)
    a = _box((-0.10, -0.05, 0.0), (-0.02, 0.05, 0.1))
    b = _box((0.02, -0.05, 0.0), (0.10, 0.05, 0.1))  # 4 cm apart
    pts, col, lab = _cloud(
        [(np.concatenate(list(a.values())), 1, (0.5, 0.5, 0.5)), (b["top"], 2, (0.5, 0.5, 0.5))]
    )
    np.testing.assert_array_equal(merge_neighbours_rgb(pts, col, lab, CAMERA), lab)
    assert not calls
    box = _box((-0.08, -0.05, 0.0), (0.08, 0.05, 0.1))  # one box in two segments: they touch
    pts, col, lab = _cloud(
        [
            (box["top"], 1, (0.80, 0.30, 0.20)),
            (np.concatenate([box["front"], box["right"]]), 2, (0.65, 0.24, 0.16)),
        ]
    )
    assert _n_segments(merge_neighbours_rgb(pts, col, lab, CAMERA)) == 1
    assert len(calls) == 1
