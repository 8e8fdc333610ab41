"""Remnants joined to a verified object by what moved with it (perception.comoving,
perception.segment.impose_known with motions)."""

from __future__ import annotations

import numpy as np
import pytest

from perception.comoving import (
    Comoving,
    JoinRecord,
    MotionEvidence,
    chromaticity,
    comoving,
    motion_direction,
    moved_shares,
)
from perception.segment import impose_known, join_moved, make_segmentation
from perception.types import SceneCloud

RED = (0.8, 0.15, 0.1)
GREEN = (0.1, 0.7, 0.2)
BLUE = (0.1, 0.2, 0.8)


def _box(x0: float, y0: float, w: float, d: float, colour: tuple[float, float, float]) -> tuple:
    """The top face (5 mm grid, 5 cm up) of a box with its corner at (x0, y0): points, rgb."""
    xs, ys = np.meshgrid(np.arange(x0, x0 + w - 1e-9, 0.005), np.arange(y0, y0 + d - 1e-9, 0.005))
    pts = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.05)], axis=1)
    return pts, np.tile(np.asarray(colour, np.float32), (len(pts), 1))


def _scene(*parts: tuple) -> tuple[np.ndarray, np.ndarray, list[int]]:
    pts = np.vstack([p for p, _ in parts])
    rgb = np.vstack([c for _, c in parts])
    return pts, rgb, [len(p) for p, _ in parts]


def _cloud(pts: np.ndarray, rgb: np.ndarray) -> SceneCloud:
    n = len(pts)
    return SceneCloud(
        points_world=pts,
        colors=rgb.astype(np.float32),
        pixel_index=np.arange(n, dtype=np.int64),
        image_shape=(1, n),
    )


def _shift(dx: float, dy: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, 3] = (dx, dy)
    return T


def _evidence(before: tuple[np.ndarray, np.ndarray, list[int]], T: np.ndarray) -> MotionEvidence:
    pts, rgb, _ = before
    return MotionEvidence(pts, chromaticity(rgb), T)


def test_a_two_coloured_box_pushed_is_one_object_whatever_its_colours() -> None:
    """A box half red, half green, pushed 5 cm: the push verified its red half; the green half
    (a remnant of the segment that held the whole box) moved with it and joins it."""
    before = _scene(_box(0.0, 0.0, 0.03, 0.04, RED), _box(0.03, 0.0, 0.03, 0.04, GREEN))
    T = _shift(0.05, 0.0)
    pts = before[0] @ T[:3, :3].T + T[:3, 3]
    cloud = _cloud(pts, before[1])
    n_red = before[2][0]
    seg = make_segmentation(cloud, np.ones(len(pts), np.int32))  # the box as one segment
    known = np.zeros((1, len(pts)), bool)
    known[0, :n_red] = True
    assert comoving(pts[n_red:], chromaticity(before[1][n_red:]), _evidence(before, T)) is (
        Comoving.MOVED
    )
    joined = impose_known(seg, [known], min_points=3, motions=[_evidence(before, T)])
    assert joined.n_segments == 1
    # without the motion, a remnant of another colour is another object (the colour rule)
    apart = impose_known(seg, [known], min_points=3)
    assert apart.n_segments == 2


def test_a_touching_box_that_stayed_is_another_object_even_of_the_same_colour() -> None:
    """Two touching boxes, one pushed 5 cm along their common side: the one that stayed is
    another object, of another colour or of the same one (which contact alone would join)."""
    for colour, n_without in ((BLUE, 2), (RED, 1)):
        a_before = _box(0.0, 0.0, 0.04, 0.06, RED)
        b = _box(0.04, 0.0, 0.04, 0.06, colour)
        before = _scene(a_before, b)
        T = _shift(0.0, 0.05)
        a_after = (a_before[0] @ T[:3, :3].T + T[:3, 3], a_before[1])
        pts, rgb, sizes = _scene(a_after, b)
        seg = make_segmentation(_cloud(pts, rgb), np.ones(len(pts), np.int32))
        known = np.zeros((1, len(pts)), bool)
        known[0, : sizes[0]] = True
        ev = _evidence(before, T)
        moved, stayed = moved_shares(pts[sizes[0] :], chromaticity(rgb[sizes[0] :]), ev)
        assert stayed == pytest.approx(1.0) and moved < 0.5
        out = impose_known(seg, [known], min_points=3, motions=[ev])
        assert out.n_segments == 2, colour
        assert impose_known(seg, [known], min_points=3).n_segments == n_without


def test_a_motion_too_small_to_tell_leaves_the_colour_rule() -> None:
    """A push of 1 cm (under twice the match distance) tells nothing: the colour rule
    decides (a green remnant stays apart)."""
    before = _scene(_box(0.0, 0.0, 0.03, 0.04, RED), _box(0.03, 0.0, 0.03, 0.04, GREEN))
    T = _shift(0.01, 0.0)
    pts = before[0] @ T[:3, :3].T + T[:3, 3]
    ev = _evidence(before, T)
    assert comoving(pts, chromaticity(before[1]), ev) is Comoving.UNKNOWN
    assert comoving(pts, chromaticity(before[1]), None) is Comoving.UNKNOWN
    seg = make_segmentation(_cloud(pts, before[1]), np.ones(len(pts), np.int32))
    known = np.zeros((1, len(pts)), bool)
    known[0, : before[2][0]] = True
    assert impose_known(seg, [known], min_points=3, motions=[ev]).n_segments == 2


def test_a_rotated_object_is_explained_by_its_motion() -> None:
    """A 30° turn about the box's centre and a shift: the motion, not the place, explains it."""
    before = _scene(_box(0.0, 0.0, 0.06, 0.04, GREEN))
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    T = _shift(0.04, 0.03)
    T[:2, :2] = [[c, -s], [s, c]]
    pts = before[0] @ T[:3, :3].T + T[:3, 3]
    assert comoving(pts, chromaticity(before[1]), _evidence(before, T)) is Comoving.MOVED


def test_motion_evidence_refuses_arrays_of_the_wrong_shape() -> None:
    with pytest.raises(ValueError, match=r"must both be \(M, 3\)"):
        MotionEvidence(np.zeros((4, 3)), np.zeros((3, 3)), np.eye(4))
    with pytest.raises(ValueError, match="T_motion"):
        MotionEvidence(np.zeros((4, 3)), np.zeros((4, 3)), np.eye(3))


YELLOW = (0.9, 0.75, 0.1)


def test_a_neighbour_pushed_along_is_not_explained_by_where_the_object_was() -> None:
    """A yellow box pushed 15 cm with a yellow neighbour in front pushed 5 cm less: moved back
    by the box's motion, the neighbour lands on the box's own old place. Counted there it
    "moved with" the box; with the box's own points marking that place it does not."""
    box = _box(0.0, 0.0, 0.04, 0.04, YELLOW)
    nb = _box(-0.04, 0.0, 0.03, 0.04, YELLOW)
    T = _shift(-0.15, 0.0)
    ev = _evidence(_scene(box, nb), T)
    box_after = box[0] @ T[:3, :3].T + T[:3, 3]
    nb_after = nb[0] + np.array([-0.10, 0.0, 0.0])
    c = chromaticity(nb[1])
    assert comoving(nb_after, c, ev) is Comoving.MOVED  # the old rule
    moved, _ = moved_shares(nb_after, c, ev, box_after)
    assert moved < 0.1
    assert comoving(nb_after, c, ev, object_after=box_after) is not Comoving.MOVED


def test_the_objects_own_points_do_not_hide_its_other_part() -> None:
    """The two-coloured box pushed 5 cm: its green half, away from the red half's old place,
    still moved with it when the red half's points are known."""
    before = _scene(_box(0.0, 0.0, 0.03, 0.04, RED), _box(0.03, 0.0, 0.03, 0.04, GREEN))
    T = _shift(0.05, 0.0)
    pts = before[0] @ T[:3, :3].T + T[:3, 3]
    n_red = before[2][0]
    said = comoving(
        pts[n_red:], chromaticity(before[1][n_red:]), _evidence(before, T), object_after=pts[:n_red]
    )
    assert said is Comoving.MOVED


def _two_piece_scene(piece_motion: np.ndarray) -> tuple:
    """A red mug seen as two pieces 3 cm apart (a box in front hides its middle), pushed
    6 cm along y with its left piece verified; the right piece moves by ``piece_motion``; a
    blue box stands still beside them. Returns the segmentation after (three segments), the
    known mask and the motion evidence."""
    left, right = _box(0.0, 0.0, 0.03, 0.04, RED), _box(0.06, 0.0, 0.02, 0.04, RED)
    still = _box(0.15, 0.0, 0.04, 0.04, BLUE)
    before = _scene(left, right, still)
    T = _shift(0.0, 0.06)
    l_after = left[0] @ T[:3, :3].T + T[:3, 3]
    r_after = right[0] @ piece_motion[:3, :3].T + piece_motion[:3, 3]
    pts, rgb, sizes = _scene((l_after, left[1]), (r_after, right[1]), still)
    labels = np.repeat([1, 2, 3], sizes).astype(np.int32)
    seg = make_segmentation(_cloud(pts, rgb), labels)
    known = np.zeros((1, len(pts)), bool)
    known[0, : sizes[0]] = True
    return seg, known, _evidence(before, T)


def test_a_piece_that_moved_by_the_objects_motion_joins_it() -> None:
    """The mug's right piece, a segment of its own, moved by the mug's motion: it joins the
    verified piece (and the join is reported); the box that stood still does not."""
    seg, known, ev = _two_piece_scene(_shift(0.0, 0.06))
    out, joined = join_moved(seg, [known[0]], [ev], min_points=3)
    assert joined == [0]
    assert out.n_segments == 2
    n_still = 8 * 8  # the blue box's points, last
    assert len(np.unique(out.labels[:-n_still])) == 1  # both pieces, one segment
    assert out.labels[-1] != out.labels[0]


def test_a_piece_that_moved_otherwise_or_without_evidence_stays_apart() -> None:
    """Moved 6 cm the other way, or with no motion known, the right piece is not joined."""
    seg, known, ev = _two_piece_scene(_shift(0.0, -0.06))
    assert join_moved(seg, [known[0]], [ev], min_points=3) == (seg, [])
    seg, known, _ = _two_piece_scene(_shift(0.0, 0.06))
    assert join_moved(seg, [known[0]], [None], min_points=3) == (seg, [])


def _evidence_along(dx: float, dy: float) -> tuple[MotionEvidence, np.ndarray]:
    box = _box(0.0, 0.0, 0.04, 0.04, RED)
    T = _shift(dx, dy)
    return _evidence(_scene(box), T), box[0] @ T[:3, :3].T + T[:3, 3]


def test_a_join_is_confirmed_only_by_a_push_in_another_direction() -> None:
    """Joined under a push along x: a hypothesis; again under the same push's evidence (a
    later segmentation) or a second push along x: still one; under a push along y (90°
    away): confirmed."""
    rec = JoinRecord()
    ev1, after1 = _evidence_along(0.06, 0.0)
    d1 = motion_direction(ev1, after1)
    assert d1 is not None and np.allclose(d1, (1.0, 0.0))
    assert rec.update(ev1, True, d1)
    assert rec.update(ev1, True, d1)
    ev2, after2 = _evidence_along(0.05, 0.01)  # 11° from the first: the same direction
    assert rec.update(ev2, True, motion_direction(ev2, after2))
    ev3, after3 = _evidence_along(0.0, 0.06)
    assert not rec.update(ev3, True, motion_direction(ev3, after3))
    assert rec.confirmed


def test_a_push_that_took_nothing_ends_the_hypothesis() -> None:
    """Joined under a push along x; the next push (along y) took no segment: the neighbour
    stayed behind, and a later join along y is a new hypothesis, not a confirmation."""
    rec = JoinRecord()
    ev1, after1 = _evidence_along(0.06, 0.0)
    assert rec.update(ev1, True, motion_direction(ev1, after1))
    ev2, after2 = _evidence_along(0.0, 0.06)
    assert not rec.update(ev2, False, motion_direction(ev2, after2))
    assert rec.directions == []
    ev3, after3 = _evidence_along(0.0, -0.06)
    assert rec.update(ev3, True, motion_direction(ev3, after3))
    assert not rec.confirmed
    assert motion_direction(ev1, np.zeros((0, 3))) is None


def test_an_old_motion_that_took_nothing_joins_nothing_later() -> None:
    """A new motion may join; once a segmentation by it took nothing, a later one (after
    other pushes) may not; one whose join stands may join again (the piece is its own
    segment in every segmentation)."""
    rec = JoinRecord()
    ev1, after1 = _evidence_along(0.06, 0.0)
    assert rec.may_join(ev1)
    rec.update(ev1, False, motion_direction(ev1, after1))
    assert not rec.may_join(ev1)
    ev2, after2 = _evidence_along(0.0, 0.06)
    assert rec.may_join(ev2)
    rec.update(ev2, True, motion_direction(ev2, after2))
    assert rec.may_join(ev2)
