"""Objects verified by pushing, at a re-segmentation: two that moved as one are one object, and
one takes what a later push uncovered of it (the push paper's extension step).

After :func:`perception.segment.impose_known` every known object is a segment of its own.

- **Moved as one** (:func:`moved_with`, :class:`MergeBook`, :func:`merge_known`): two known
  objects of which one moved by the other's last accepted motion (moved back by it, its points
  land on matching points of the frame before that motion) and whose own motion of that push
  moved the other so too (the same rigid motion, within the tracker's match distance) are
  one object seen as two (a two-coloured object whose halves were verified by pushes of
  their own). As with :func:`perception.segment.join_moved`, a neighbour pushed along moves
  so too: under one push direction the merge is a hypothesis, confirmed when it held under a
  second push at least 45° from the first; one that stood still while the other moved
  (either's push) is another object for good.
- **Extension** (:func:`uncovered_pixels`, :func:`extend_known`): a segment that holds no
  known object's pixel, was mostly hidden when the object's session last saw the scene
  (something nearer stood in front of it, or no depth), touches the object and has its
  colour where they meet, is the object's newly seen part and joins it. A neighbour that was
  in view all along is not newly seen and stays apart, whatever its colour.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from perception.attention import rgb_to_lab
from perception.comoving import (
    Comoving,
    MotionEvidence,
    MotionMatch,
    chromaticity,
    comoving,
    motion_direction,
)
from perception.segment import known_owners, make_segmentation, relabel
from perception.types import Segmentation

log = logging.getLogger(__name__)

__all__ = [
    "MergeBook",
    "PairSeen",
    "extend_known",
    "merge_known",
    "moved_with",
    "uncovered_pixels",
]


@dataclass(frozen=True)
class PairSeen:
    """What one known object's motion said of another known object.

    Attributes:
        mover: index (into the known objects) of the object whose motion it is.
        other: index of the object tested.
        said: MOVED (the same motion), STAYED, or UNKNOWN.
        direction: (2,) unit push direction of the motion on the table (None: too small).
    """

    mover: int
    other: int
    said: Comoving
    direction: np.ndarray | None


def moved_with(
    seg: Segmentation, known: list[np.ndarray], motions: Sequence[MotionEvidence | None]
) -> list[PairSeen]:
    """Per known object ``k`` with a motion (``motions[k]``, the motions to use: None for an
    object whose motion says nothing new) and per other known object ``j`` in the frame:
    whether ``j``'s known points moved by ``k``'s motion (:func:`perception.comoving.comoving`,
    the points of ``k``'s segment marking where ``k`` itself was). MOVED needs the motions to
    agree both ways: ``j``'s own motion of the same push (``motions[j]``: its session's, found
    where the push took it) moved ``k``'s segment too, within the tracker's match distance;
    otherwise it is UNKNOWN.

    Args:
        seg: a segmentation in which each known object is a segment of its own.
        known: (H, W) bool masks of the known objects on that frame's grid, in order.
        motions: per known object, its motion to test (None, or a shorter list: none).
    """
    labels = np.asarray(seg.labels, dtype=np.int64)
    own = known_owners(seg.cloud, known)
    pts, chroma = seg.cloud.points_world, chromaticity(seg.cloud.colors)
    present = [k for k in range(len(known)) if (own == k + 1).any()]
    out: list[PairSeen] = []
    for k, ev in enumerate(list(motions)[: len(known)]):
        held = labels[(own == k + 1) & (labels > 0)]
        if ev is None or not len(held):
            continue
        in_mine = labels == int(np.bincount(held).argmax())
        mine = pts[in_mine]
        match = MotionMatch(ev, mine)
        direction = motion_direction(ev, mine)
        for j in present:
            if j != k:
                part = own == j + 1
                said = comoving(pts[part], chroma[part], match)
                theirs = motions[j] if j < len(motions) else None
                if said is Comoving.MOVED and not _explains(theirs, in_mine, part, seg):
                    said = Comoving.UNKNOWN  # moved, but not by one rigid motion with it
                out.append(PairSeen(k, j, said, direction))
    return out


def _explains(
    ev: MotionEvidence | None, mine: np.ndarray, theirs: np.ndarray, seg: Segmentation
) -> bool:
    """Whether the other object's motion ``ev`` of the same push (None: unknown) moved the
    points ``mine`` (N,) bool of ``seg``'s cloud too (the other's points ``theirs`` (N,) bool
    marking where it was)."""
    if ev is None:
        return False
    pts, chroma = seg.cloud.points_world, chromaticity(seg.cloud.colors)
    match = MotionMatch(ev, pts[theirs])
    return comoving(pts[mine], chroma[mine], match) is Comoving.MOVED


@dataclass
class MergeBook:
    """The merges of known objects by motion over a run, by their sessions' ids.

    A pair that moved as one under a push is merged, a hypothesis until the same held under a
    push at least ``other_direction_deg`` from the first (confirmed); a pair of which one
    stood still while the other moved is apart for good (two distinct objects never merge).

    Attributes:
        other_direction_deg: two push directions this far apart, degrees, are two different
            pushes of the question (as :class:`perception.comoving.JoinRecord`).
    """

    other_direction_deg: float = 45.0
    directions: dict[frozenset[str], list[np.ndarray]] = field(default_factory=dict)
    apart: set[frozenset[str]] = field(default_factory=set)

    def note(self, a: str, b: str, said: Comoving, direction: np.ndarray | None) -> None:
        """Note what a motion of ``a`` said of ``b`` (:func:`moved_with`)."""
        pair = frozenset((a, b))
        if a == b or not a or not b or pair in self.apart:
            return
        if said is Comoving.STAYED:
            self.apart.add(pair)
            self.directions.pop(pair, None)
        elif said is Comoving.MOVED:
            dirs = self.directions.setdefault(pair, [])
            if direction is not None:
                dirs.append(np.asarray(direction, np.float64))

    def merged(self, a: str, b: str) -> bool:
        """Whether ``a`` and ``b`` stand merged (confirmed or not)."""
        return frozenset((a, b)) in self.directions

    def confirmed(self, a: str, b: str) -> bool:
        """Two pushes at least ``other_direction_deg`` apart moved ``a`` and ``b`` as one."""
        cos = float(np.cos(np.radians(self.other_direction_deg)))
        d = self.directions.get(frozenset((a, b)), [])
        return any(float(u @ v) <= cos for i, u in enumerate(d) for v in d[i + 1 :])

    def groups(self, sessions: Sequence[str]) -> list[list[int]]:
        """The indices of ``sessions`` merged into one object, two or more per group, each in
        the order of ``sessions`` (connected by standing merges)."""
        parent = list(range(len(sessions)))

        def root(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i, a in enumerate(sessions):
            for j in range(i + 1, len(sessions)):
                if self.merged(a, sessions[j]):
                    parent[max(root(i), root(j))] = min(root(i), root(j))
        by_root: dict[int, list[int]] = {}
        for i in range(len(sessions)):
            by_root.setdefault(root(i), []).append(i)
        return [g for g in by_root.values() if len(g) > 1]

    def group_confirmed(self, group: Sequence[str]) -> bool:
        """Every standing merge inside ``group`` is confirmed."""
        return all(
            self.confirmed(a, b)
            for i, a in enumerate(group)
            for b in group[i + 1 :]
            if self.merged(a, b)
        )


def merge_known(
    seg: Segmentation, known: list[np.ndarray], groups: Sequence[Sequence[int]], min_points: int
) -> Segmentation:
    """The segmentation with the segments of each group of known objects (indices into
    ``known``, :meth:`MergeBook.groups`) made one, the first's."""
    if not groups:
        return seg
    labels = np.asarray(seg.labels, dtype=np.int64)
    own = known_owners(seg.cloud, known)
    out = labels.copy()
    for group in groups:
        sids = []
        for k in group:
            held = labels[(own == k + 1) & (labels > 0)]
            if len(held):
                sids.append(int(np.bincount(held).argmax()))
        for sid in sids[1:]:
            out[labels == sid] = sids[0]
    if np.array_equal(out, labels):
        return seg
    return make_segmentation(seg.cloud, relabel(seg.cloud, out, min_points))


def uncovered_pixels(
    depth_now: np.ndarray, depth_then: np.ndarray, min_change_m: float = 0.01
) -> np.ndarray:
    """(H, W) bool pixels with depth now (H, W, metres) that ``depth_then`` did not see: no
    depth then, or something more than ``min_change_m`` nearer stood in front (1 cm: above the
    twin's and a stereo head's depth noise at the table)."""
    now = np.asarray(depth_now, np.float64)
    then = np.asarray(depth_then, np.float64)
    if now.shape != then.shape:
        raise ValueError(f"depth now {now.shape} and then {then.shape} must be of one grid")
    with np.errstate(invalid="ignore"):
        valid_now = np.isfinite(now) & (now > 0)
        seen_then = np.isfinite(then) & (then > 0)
        out: np.ndarray = valid_now & (~seen_then | (then < now - min_change_m))
    return out


def extend_known(
    seg: Segmentation,
    known: list[np.ndarray],
    uncovered: Sequence[np.ndarray | None],
    min_points: int,
    min_new_share: float = 0.5,
    touch_m: float = 0.015,
    near_m: float = 0.03,
    absorb_delta_e: float = 20.0,
) -> tuple[Segmentation, list[int]]:
    """The segmentation with every segment that is a known object's newly seen part joined to
    the object's segment; and the indices into ``known`` of the objects so extended.

    Args:
        seg: a segmentation in which each known object is a segment of its own.
        known: (H, W) bool masks of the known objects on that frame's grid, in order.
        uncovered: per known object, the (H, W) bool pixels its session had not seen
            (:func:`uncovered_pixels` against the frame it last saw; None or a shorter list:
            none).
        min_points: as for :func:`perception.segment.impose_known`.
        min_new_share: the share of a segment's points that must be newly seen (half: the
            segment is mostly what was hidden).
        touch_m: the segment has a point this close to the object's segment, metres (a few
            point spacings, as ``impose_known``).
        near_m: the object's points this close to the segment are where they meet, metres;
            their mean colour is compared (a many-coloured object is matched where it
            continues).
        absorb_delta_e: the largest CIE76 difference (Lab) between the mean colours of the
            segment and of the object where they meet (20: clearly different colours, as
            ``impose_known``).
    """
    masks = list(uncovered)[: len(known)]
    if not known or not any(m is not None and np.asarray(m).any() for m in masks):
        return seg, []
    labels = np.asarray(seg.labels, dtype=np.int64)
    own = known_owners(seg.cloud, known)
    objects: list[tuple[int, int, np.ndarray]] = []  # (known index, its segment, new per point)
    for k, m in enumerate(masks):
        held = labels[(own == k + 1) & (labels > 0)]
        if m is None or not len(held):
            continue
        new = np.asarray(m, dtype=bool).ravel()[seg.cloud.pixel_index]
        objects.append((k, int(np.bincount(held).argmax()), new))
    taken = {sid for _, sid, _ in objects} | set(np.unique(labels[own > 0]).tolist())
    out = labels.copy()
    extended: list[int] = []
    for sid in np.unique(labels):
        if sid <= 0 or int(sid) in taken:
            continue
        part = labels == sid
        for k, target, new in objects:
            if float(new[part].mean()) < min_new_share:
                continue
            if _continues(seg, part, labels == target, touch_m, near_m, absorb_delta_e):
                log.debug("segment %d is newly seen of known object %d: joins it", sid, k)
                out[part] = target
                if k not in extended:
                    extended.append(k)
                break
    if not extended:
        return seg, []
    return make_segmentation(seg.cloud, relabel(seg.cloud, out, min_points)), extended


def _continues(
    seg: Segmentation,
    part: np.ndarray,
    obj: np.ndarray,
    touch_m: float,
    near_m: float,
    absorb_delta_e: float,
) -> bool:
    """Whether the points ``part`` (N,) bool touch the object's ``obj`` (N,) bool and have its
    colour where they meet (see :func:`extend_known`)."""
    pts, colours = seg.cloud.points_world, seg.cloud.colors
    mine = pts[obj]
    if not len(mine) or not part.any():
        return False
    d, _ = cKDTree(pts[part]).query(mine, k=1, distance_upper_bound=near_m)
    near = np.isfinite(d)
    if not near.any() or float(d[near].min()) > touch_m:
        return False
    lab_part = rgb_to_lab(colours[part]).mean(axis=0)
    lab_obj = rgb_to_lab(colours[obj][near]).mean(axis=0)
    return bool(float(np.linalg.norm(lab_part - lab_obj)) <= absorb_delta_e)
