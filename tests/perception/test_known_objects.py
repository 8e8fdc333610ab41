"""Known objects at a re-segmentation (perception.known_objects): two verified objects that
moved as one merged under the join's hypothesis rule, and a verified object extended over what
a push uncovered of it, or by a segment lying on it, on small inline clouds."""

from __future__ import annotations

import itertools

import numpy as np

from perception.comoving import Comoving, MotionEvidence, chromaticity
from perception.known_objects import (
    MergeBook,
    absorb_on_footprint,
    extend_known,
    merge_known,
    moved_with,
    not_seen_through,
    uncovered_pixels,
)
from perception.segment import make_segmentation
from perception.types import SceneCloud, Segmentation

RED = (0.8, 0.15, 0.1)
GREEN = (0.1, 0.7, 0.2)
BLUE = (0.1, 0.2, 0.8)
Part = tuple[np.ndarray, np.ndarray]


def _box(x0: float, y0: float, w: float, d: float, colour: tuple[float, float, float]) -> Part:
    """The top face (5 mm grid, 5 cm up) of a box with its corner at (x0, y0): points, rgb."""
    xs, ys = np.meshgrid(np.arange(x0, x0 + w - 1e-9, 0.005), np.arange(y0, y0 + d - 1e-9, 0.005))
    pts = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.05)], axis=1)
    return pts, np.tile(np.asarray(colour, np.float32), (len(pts), 1))


def _moved(part: Part, T: np.ndarray) -> Part:
    return part[0] @ T[:3, :3].T + T[:3, 3], part[1]


def _shift(dx: float, dy: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, 3] = (dx, dy)
    return T


def _segmentation(*parts: Part) -> tuple[Segmentation, list[np.ndarray]]:
    """One segment per part, in order (pixel i = point i), and each part's pixel mask."""
    pts = np.vstack([p for p, _ in parts])
    rgb = np.vstack([c for _, c in parts]).astype(np.float32)
    n = len(pts)
    cloud = SceneCloud(points_world=pts, colors=rgb, pixel_index=np.arange(n), image_shape=(1, n))
    sizes = [len(p) for p, _ in parts]
    labels = np.repeat(np.arange(1, len(parts) + 1), sizes).astype(np.int32)
    ends = np.cumsum([0, *sizes])
    masks = []
    for a, b in itertools.pairwise(ends):
        m = np.zeros((1, n), bool)
        m[0, a:b] = True
        masks.append(m)
    return make_segmentation(cloud, labels), masks


SESSIONS = ["push-1", "push-2", "push-3"]


def _note(book: MergeBook, seen: list) -> None:
    for p in seen:
        book.note(SESSIONS[p.mover], SESSIONS[p.other], p.said, p.direction)


def _evidence(before: list[Part], T: np.ndarray) -> MotionEvidence:
    pts = np.vstack([p for p, _ in before])
    rgb = np.vstack([c for _, c in before])
    return MotionEvidence(pts, chromaticity(rgb), T)


# a cube of two colours (red half, green half, touching) and a blue box 10 cm away
HALF_A, HALF_B = _box(0.0, 0.0, 0.03, 0.04, RED), _box(0.03, 0.0, 0.03, 0.04, GREEN)
STILL = _box(0.16, 0.0, 0.04, 0.04, BLUE)


def _after_push_of_b(T: np.ndarray, a_too: bool) -> tuple[Segmentation, list, MotionEvidence]:
    """The frame after half B was pushed by ``T`` (half A with it when ``a_too``): its
    segmentation (A, B, the still box), masks, and B's motion evidence."""
    a = _moved(HALF_A, T) if a_too else HALF_A
    seg, masks = _segmentation(a, _moved(HALF_B, T), STILL)
    return seg, masks, _evidence([HALF_A, HALF_B, STILL], T)


def test_two_verified_halves_that_moved_as_one_are_merged_as_a_hypothesis() -> None:
    """B's push moved A by B's motion: the pair is merged, one segment, not confirmed; the
    still box is another object (apart for good)."""
    seg, masks, ev = _after_push_of_b(_shift(0.0, 0.06), a_too=True)
    seen = moved_with(seg, masks, [ev, ev, None])  # A found where the push took it: its motion
    said = {(p.mover, p.other): p.said for p in seen}
    assert said == {
        (0, 1): Comoving.MOVED,
        (0, 2): Comoving.STAYED,
        (1, 0): Comoving.MOVED,
        (1, 2): Comoving.STAYED,
    }
    book = MergeBook()
    _note(book, seen)
    groups = book.groups(SESSIONS)
    assert groups == [[0, 1]]
    assert not book.group_confirmed(["push-1", "push-2"])
    out = merge_known(seg, masks, groups, min_points=3)
    assert out.n_segments == 2
    n_a = len(HALF_A[0])
    assert len(np.unique(out.labels[: 2 * n_a])) == 1
    assert out.labels[-1] != out.labels[0]


def test_a_merge_is_confirmed_by_a_push_in_another_direction() -> None:
    """Moved as one along y, then along y again (the same direction: still a hypothesis),
    then along x (90° away): confirmed."""
    book = MergeBook()
    for dx, dy in ((0.0, 0.06), (0.01, 0.05)):
        seg, masks, ev = _after_push_of_b(_shift(dx, dy), a_too=True)
        _note(book, moved_with(seg, masks, [ev, ev]))
    assert book.merged("push-1", "push-2")
    assert not book.confirmed("push-1", "push-2")
    seg, masks, ev = _after_push_of_b(_shift(0.06, 0.0), a_too=True)
    _note(book, moved_with(seg, masks, [ev, ev]))
    assert book.confirmed("push-1", "push-2")
    assert book.group_confirmed(["push-1", "push-2"])


def test_two_objects_each_moved_by_its_own_push_never_merge() -> None:
    """B pushed while A stood still: apart; a later push that moves them as one (A pushed
    along with B) does not merge them again."""
    book = MergeBook()
    seg, masks, ev = _after_push_of_b(_shift(0.0, 0.06), a_too=False)
    seen = moved_with(seg, masks, [None, ev])
    assert [(p.other, p.said) for p in seen] == [(0, Comoving.STAYED), (2, Comoving.STAYED)]
    _note(book, seen)
    seg, masks, ev = _after_push_of_b(_shift(0.06, 0.0), a_too=True)
    _note(book, moved_with(seg, masks, [ev, ev]))
    assert not book.merged("push-1", "push-2")
    assert book.groups(["push-1", "push-2"]) == []


def test_moved_along_without_its_own_motion_or_by_another_is_not_merged() -> None:
    """A moved by B's motion, but A's own motion of that push is unknown (not found) or
    3 cm off: not one rigid motion, no merge (and not apart either)."""
    seg, masks, ev = _after_push_of_b(_shift(0.0, 0.06), a_too=True)
    seen = moved_with(seg, masks, [None, ev])
    assert {(p.mover, p.other): p.said for p in seen}[(1, 0)] is Comoving.UNKNOWN
    other = _evidence([HALF_A, HALF_B, STILL], _shift(0.03, 0.06))
    seen = moved_with(seg, masks, [other, ev])
    assert {(p.mover, p.other): p.said for p in seen}[(1, 0)] is Comoving.UNKNOWN


def test_no_motion_says_nothing_of_known_pairs() -> None:
    seg, masks, _ = _after_push_of_b(_shift(0.0, 0.06), a_too=True)
    assert moved_with(seg, masks, [None, None]) == []
    assert merge_known(seg, masks, [], min_points=3) is seg


def test_uncovered_pixels_are_those_something_nearer_hid_or_without_depth_then() -> None:
    then = np.array([[0.5, 0.5, 0.0, 0.7]])
    now = np.array([[0.7, 0.505, 0.6, 0.7]])
    assert uncovered_pixels(now, then).tolist() == [[True, False, True, False]]
    assert uncovered_pixels(np.zeros((1, 4)), then).tolist() == [[False] * 4]


# a verified red sponge; what a push uncovered of it beyond its old edge; a red neighbour
SPONGE = _box(0.0, 0.0, 0.04, 0.04, RED)
NEW_PART = _box(0.04, 0.0, 0.03, 0.04, RED)
NEIGHBOUR = _box(0.0, 0.04, 0.04, 0.03, RED)  # touching the sponge along its other side


def test_a_verified_object_takes_its_newly_seen_part_not_a_touching_neighbour() -> None:
    """The newly seen red part touching the sponge joins it; the red neighbour touching it,
    in view all along, stays another segment."""
    seg, masks = _segmentation(SPONGE, NEW_PART, NEIGHBOUR)
    uncovered = masks[1].copy()
    out, extended = extend_known(seg, [masks[0]], [uncovered], min_points=3)
    assert extended == [0]
    assert out.n_segments == 2
    n, m = len(SPONGE[0]), len(NEW_PART[0])
    assert len(np.unique(out.labels[: n + m])) == 1
    assert out.labels[n + m] != out.labels[0]


def test_a_newly_seen_part_of_another_colour_or_apart_stays_a_segment() -> None:
    """Newly seen but green, or newly seen but 3 cm away: not the sponge's."""
    green = _box(0.04, 0.0, 0.03, 0.04, GREEN)
    seg, masks = _segmentation(SPONGE, green)
    assert extend_known(seg, [masks[0]], [masks[1]], min_points=3) == (seg, [])
    away = _box(0.07, 0.0, 0.03, 0.04, RED)
    seg, masks = _segmentation(SPONGE, away)
    assert extend_known(seg, [masks[0]], [masks[1]], min_points=3) == (seg, [])
    seg, masks = _segmentation(SPONGE, NEW_PART)
    assert extend_known(seg, [masks[0]], [None], min_points=3) == (seg, [])


def test_a_segment_mostly_in_view_before_is_not_taken() -> None:
    """A touching red segment of which only a sliver was hidden (under half) stays apart."""
    seg, masks = _segmentation(SPONGE, NEIGHBOUR)
    sliver = np.zeros_like(masks[1])
    idx = np.flatnonzero(masks[1][0])
    sliver[0, idx[: len(idx) // 4]] = True
    assert extend_known(seg, [masks[0]], [sliver], min_points=3) == (seg, [])


def _side(x: float, y0: float, d: float, height: float, colour: tuple[float, float, float]) -> Part:
    """A vertical face at x (5 mm grid) from y0 over ``d``, from the table up to ``height``."""
    ys, zs = np.meshgrid(np.arange(y0, y0 + d - 1e-9, 0.005), np.arange(0.005, height, 0.005))
    pts = np.stack([np.full(ys.size, x), ys.ravel(), zs.ravel()], axis=1)
    return pts, np.tile(np.asarray(colour, np.float32), (len(pts), 1))


# a 6 cm many-coloured cube: its red top (known) and a green side face of its own segment
CUBE_TOP = _box(0.0, 0.0, 0.06, 0.06, RED)
CUBE_TOP = (CUBE_TOP[0] + [0.0, 0.0, 0.01], CUBE_TOP[1])  # 6 cm up
CUBE_SIDE = _side(-0.002, 0.0, 0.06, 0.058, GREEN)


def test_a_segment_on_a_verified_object_joins_it() -> None:
    """Another colour of a verified cube, cut off by the re-segmentation, is the cube's."""
    seg, masks = _segmentation(CUBE_TOP, CUBE_SIDE, STILL)
    out, absorbed = absorb_on_footprint(seg, [masks[0]], [None], min_points=3)
    assert absorbed == [0]
    assert out.n_segments == 2
    n = len(CUBE_TOP[0]) + len(CUBE_SIDE[0])
    assert len(np.unique(out.labels[:n])) == 1 and out.labels[n] != out.labels[0]


def test_a_neighbour_beside_it_or_standing_on_it_stays_apart() -> None:
    """A 1.6 cm die against the cube's side, a box 10 cm away and a block standing on the
    cube's top are not on it."""
    die = _box(-0.017, 0.02, 0.016, 0.016, BLUE)
    die = (die[0] - [0.0, 0.0, 0.034], die[1])  # 1.6 cm high
    on_top = _box(0.01, 0.01, 0.03, 0.03, GREEN)
    on_top = (on_top[0] + [0.0, 0.0, 0.04], on_top[1])  # 9 cm up, 3 cm above the top
    seg, masks = _segmentation(CUBE_TOP, die, STILL, on_top)
    assert absorb_on_footprint(seg, [masks[0]], [None], min_points=3) == (seg, [])


def test_a_segment_on_it_that_stood_still_while_it_moved_stays_apart() -> None:
    """The same side face, but the object's last motion says it stayed where it was."""
    T = _shift(0.0, 0.08)
    seg, masks = _segmentation(CUBE_TOP, CUBE_SIDE)
    before = [_moved(CUBE_TOP, np.linalg.inv(T)), CUBE_SIDE]
    ev = _evidence(before, T)
    assert absorb_on_footprint(seg, [masks[0]], [ev], min_points=3) == (seg, [])
    # moved with it: joins
    moved = _evidence([_moved(CUBE_TOP, np.linalg.inv(T)), _moved(CUBE_SIDE, np.linalg.inv(T))], T)
    assert absorb_on_footprint(seg, [masks[0]], [moved], min_points=3)[1] == [0]


def test_the_sessions_points_give_the_footprint_the_mask_does_not_show() -> None:
    """Only the side is known in this frame; the session's points (its top, seen before)
    put the top's segment on the object."""
    seg, masks = _segmentation(CUBE_SIDE, CUBE_TOP)
    assert absorb_on_footprint(seg, [masks[0]], [None], min_points=3) == (seg, [])
    out, absorbed = absorb_on_footprint(seg, [masks[0]], [None], min_points=3, extra=[CUBE_TOP[0]])
    assert absorbed == [0] and out.n_segments == 1


def test_points_the_camera_sees_through_are_not_the_objects() -> None:
    """A camera at the origin looking down +z at a surface 1 m away: a point 10 cm in front
    of it is not there; one on it, one behind it (hidden) and one out of view are kept."""
    K = np.array([[50.0, 0.0, 31.5], [0.0, 50.0, 23.5], [0.0, 0.0, 1.0]])
    depth = np.ones((48, 64))
    pts = np.array([[0.0, 0.0, 0.9], [0.0, 0.0, 1.0], [0.1, 0.0, 1.2], [5.0, 0.0, 1.0]])
    kept = not_seen_through(pts, depth, K, np.eye(4))
    np.testing.assert_array_equal(kept, pts[1:])
