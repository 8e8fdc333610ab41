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
- **On its footprint** (:func:`absorb_on_footprint`): a segment that holds no known object's
  pixel and lies, most of it, on the known object itself — within a few point spacings of
  its points across the table and no higher than its top — belongs to it (another colour of
  a many-coloured object, which a re-segmentation cut off) unless it stood still while the
  object moved: it joins the object and is not pushed. A neighbour, even one pushed along,
  stands beside the object, not on it.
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
    "absorb_on_footprint",
    "extend_known",
    "merge_known",
    "moved_with",
    "not_seen_through",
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


def _segment_of(labels: np.ndarray, own: np.ndarray, k: int) -> int | None:
    """The segment holding most of known object ``k``'s points (``own`` == k + 1, per point);
    None when none of them is in a segment."""
    held = labels[(own == k + 1) & (labels > 0)]
    return int(np.bincount(held).argmax()) if len(held) else None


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
        sid = _segment_of(labels, own, k)
        if ev is None or sid is None:
            continue
        in_mine = labels == sid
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
            if (sid := _segment_of(labels, own, k)) is not None:
                sids.append(sid)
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
        sid = _segment_of(labels, own, k)
        if m is None or sid is None:
            continue
        new = np.asarray(m, dtype=bool).ravel()[seg.cloud.pixel_index]
        objects.append((k, sid, new))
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


def absorb_on_footprint(
    seg: Segmentation,
    known: list[np.ndarray],
    motions: Sequence[MotionEvidence | None],
    min_points: int,
    extra: Sequence[np.ndarray | None] = (),
    near_m: float = 0.008,
    above_m: float = 0.01,
    min_share: float = 0.8,
) -> tuple[Segmentation, list[int]]:
    """The segmentation with every segment that lies on a known object joined to the object's
    segment; and the indices into ``known`` of the objects that took one.

    A segment holding no known object's pixel lies on object ``k`` when at least
    ``min_share`` of its points are within ``near_m`` across the table (the plane's x–y) of
    the object's points and no more than ``above_m`` above its top; it joins unless the
    object's last motion (``motions[k]``) says it stayed where it was while the object
    moved. Of two objects it lies on, the one holding more of it takes it.

    Args:
        seg: a segmentation in which each known object is a segment of its own.
        known: (H, W) bool masks of the known objects on that frame's grid, in order.
        motions: per known object, its last accepted motion (None, or a shorter list: none).
        min_points: as for :func:`perception.segment.impose_known`.
        extra: per known object, more of its points (M, 3), world frame, where they are now
            (its tracking session's, seen from earlier views; None or a shorter list: none).
        near_m: about one and a half point spacings of the cloud (5 mm voxels), metres: a
            side of the object lies under its top's edge, while a small neighbour against it
            (a 1.6 cm die) reaches farther out.
        above_m: above the object's top by more than this is something standing on it.
        min_share: most of the segment (a neighbour touching the object has a rim on it).
    """
    if not known:
        return seg, []
    labels = np.asarray(seg.labels, dtype=np.int64)
    own = known_owners(seg.cloud, known)
    pts, chroma = seg.cloud.points_world, chromaticity(seg.cloud.colors)
    R = seg.cloud.table_axes()
    up, d0 = np.asarray(seg.cloud.plane[:3], np.float64), float(seg.cloud.plane[3])
    more = list(extra)
    objects: list[tuple[int, int, cKDTree, float, np.ndarray]] = []
    for k in range(len(known)):
        sid = _segment_of(labels, own, k)
        if sid is None:
            continue
        mine = pts[own == k + 1]
        if k < len(more) and more[k] is not None and len(more[k]):  # type: ignore[arg-type]
            mine = np.concatenate([mine, np.asarray(more[k], np.float64).reshape(-1, 3)])
        top = float(np.max(mine @ up + d0))
        objects.append((k, sid, cKDTree(mine @ R[:2].T), top, mine))
    taken = set(np.unique(labels[own > 0]).tolist())
    out = labels.copy()
    absorbed: list[int] = []
    for sid in np.unique(labels):
        if sid <= 0 or int(sid) in taken:
            continue
        part = labels == sid
        p = pts[part]
        best: tuple[float, int, int] | None = None
        for k, target, tree, top, mine in objects:
            d, _ = tree.query(p @ R[:2].T, k=1, distance_upper_bound=near_m)
            share = float(np.mean(np.isfinite(d) & (p @ up + d0 <= top + above_m)))
            if share < min_share or (best is not None and share <= best[0]):
                continue
            ev = motions[k] if k < len(motions) else None
            if comoving(p, chroma[part], ev, object_after=mine) is Comoving.STAYED:
                continue
            best = (share, k, target)
        if best is not None:
            log.debug("segment %d lies on known object %d: joins it", sid, best[1])
            out[part] = best[2]
            if best[1] not in absorbed:
                absorbed.append(best[1])
    if not absorbed:
        return seg, []
    return make_segmentation(seg.cloud, relabel(seg.cloud, out, min_points)), absorbed


def not_seen_through(
    points_world: np.ndarray,
    depth: np.ndarray,
    K: np.ndarray,
    T_world_cam: np.ndarray,
    tol_m: float = 0.02,
) -> np.ndarray:
    """(N, 3) the points of ``points_world`` the camera of a frame (``depth`` (H, W) metres
    along the optical axis, ``K``, ``T_world_cam``) does not see through: on or behind the
    surface it saw along their ray, or out of its view. A point more than ``tol_m`` nearer
    than that surface is not there (2 cm: above depth noise, below an object's size)."""
    from perception.push.cloud import axis_depth, project

    pts = np.asarray(points_world, np.float64).reshape(-1, 3)
    h, w = np.asarray(depth).shape
    idx, inside = project(pts, K, T_world_cam, (h, w))
    seen = np.asarray(depth, np.float64).reshape(-1)[idx]
    with np.errstate(invalid="ignore"):
        through = (
            inside & np.isfinite(seen) & (seen > 0) & (axis_depth(pts, T_world_cam) < seen - tol_m)
        )
    kept: np.ndarray = pts[~through]
    return kept
