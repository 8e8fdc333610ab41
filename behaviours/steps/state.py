"""What the leaves keep on the board between steps: the scene (:class:`SceneState`), the
objects pushed (:class:`PushedObject`), and typed reads of the board.

Over 500 lines because the carrying of a scene across re-segmentations (ids, names, what a
push's points still cover) reads the same state and is kept beside it."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
from behaviours.leaves import Board, StepFailed
from bus.messages import RgbdFrame
from bus.perception_msgs import (
    PushTrackReply,
    SegmentationMsg,
    SegmentInfo,
)
from bus.wording import counted
from manipulation.push_ask import PushMemory


@dataclass
class SceneState:
    """The current segmentation, on the grid of the frame it was made from.

    Attributes:
        frame: the frame that was segmented.
        labels: (H, W) int32, 0 = not an object, 1…n = segments.
        segments: attributes of the segments (``perception/segment``).
        scene_id: the perception service's name for the scene.
        source: what made it (``segment``, ``push``, ``answer``, ``split``).
        step: its index in the run (report images are numbered by it).
    """

    frame: RgbdFrame
    labels: np.ndarray
    segments: list[SegmentInfo]
    scene_id: str = ""
    source: str = "segment"
    step: int = 0

    @classmethod
    def of(cls, frame: RgbdFrame, msg: SegmentationMsg, source: str) -> SceneState:
        """The state of a perception reply on ``frame``.

        Raises:
            StepFailed: the label image does not fit the frame.
        """
        if msg.labels.shape != frame.shape:
            raise StepFailed(
                f"perception: labels {msg.labels.shape} do not fit the frame {frame.shape}"
            )
        return cls(frame, msg.labels.astype(np.int32), list(msg.segments), msg.scene_id, source)

    @property
    def ids(self) -> list[int]:
        """Segment ids."""
        return [s.id for s in self.segments]

    def describe(self, sid: int) -> str:
        """``segment 2 (red)``."""
        for s in self.segments:
            if s.id == sid:
                return f"segment {sid} ({s.color})"
        return f"segment {sid}"

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary (recorder, viewer)."""
        return {
            "step": self.step,
            "source": self.source,
            "segments": [
                {"id": s.id, "color": s.color, "n_points": s.n_points, "place": s.place}
                for s in self.segments
            ],
        }


@dataclass
class PushedObject:
    """An object a push tracking session of the perception service follows
    (``perception/push_track``), as the tree knows it after the session's last reply.

    Attributes:
        session_id: the session.
        mask: (H, W) bool, its pixels in ``frame``.
        frame: the frame ``mask`` is of: the frame after its last push (before any push, the
            frame it was chosen in).
        points_world: (N, 3) float64 its points, world frame: what is pushed next.
        verified: a push accepted its motion as one rigid object and the tracker follows it.
        n_verified: its points verified by at least one push.
        pushes: pushes of it analysed.
        moved: its last push moved it (motion accepted).
        motion_m: its accepted motion at that push, metres.
        segment: its segment in the segmentation of ``frame`` when it was last verified
            (None: none held it).
        memory: what its pushes so far tell the next one (the push retry policy's).
        name: the colour name of the segment it was first pushed as ("": none), which its
            segment keeps while the segment stays about that size (:func:`keep_names`).
        named_points: that segment's cloud points.
    """

    session_id: str
    mask: np.ndarray
    frame: RgbdFrame
    points_world: np.ndarray
    verified: bool = False
    n_verified: int = 0
    pushes: int = 0
    moved: bool = False
    motion_m: float = 0.0
    segment: int | None = None
    memory: PushMemory = field(default_factory=PushMemory)
    name: str = ""
    named_points: int = 0

    @classmethod
    def of(cls, reply: PushTrackReply, frame: RgbdFrame) -> PushedObject:
        """The object a ``perception/push_track`` reply describes, its mask on ``frame``.

        Raises:
            StepFailed: the mask does not fit the frame.
        """
        if reply.mask.shape != frame.shape:
            raise StepFailed(
                f"perception/push_track: mask {reply.mask.shape} does not fit the frame "
                f"{frame.shape}"
            )
        return cls(
            reply.session_id,
            reply.mask.astype(bool),
            frame,
            np.asarray(reply.points_world, np.float64),
            reply.verified,
            reply.n_verified,
            reply.pushes,
            reply.moved,
            reply.motion_m,
        )

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary (recorder, viewer)."""
        return {
            "session": self.session_id,
            "verified": self.verified,
            "n_verified": self.n_verified,
            "pushes": self.pushes,
            "moved": self.moved,
            "motion_m": round(self.motion_m, 3),
            "segment": self.segment,
            "pixels": int(np.count_nonzero(self.mask)),
        }


def holding_segment(labels: np.ndarray, mask: np.ndarray) -> tuple[int, int] | None:
    """The segment of ``labels`` (H, W) holding most of ``mask``'s (H, W) bool pixels, and how
    many of them it holds; ``None`` when no segment holds any."""
    on = labels[mask]
    on = on[on > 0]
    if not len(on):
        return None
    cand, counts = np.unique(on, return_counts=True)
    best = int(np.argmax(counts))
    return int(cand[best]), int(counts[best])


def verified_segments(st: SceneState, verified: dict[str, PushedObject]) -> dict[int, str]:
    """The segments of ``st`` that are an object verified by pushing: ``{segment id: session
    id}``, a segment holding at least half of the object's pixels, of which the object is at
    least half, whose mask is of the same frame as the segmentation (an object whose frame has
    been replaced is left out). A segment the object is less than half of holds something else
    besides it, which the push did not verify."""
    out: dict[int, str] = {}
    for sid, obj in verified.items():
        if obj.frame is not st.frame or obj.mask.shape != st.labels.shape:
            continue
        held = holding_segment(st.labels, obj.mask)
        if held is None or 2 * held[1] < int(np.count_nonzero(obj.mask)):
            continue
        if 2 * held[1] >= int(np.count_nonzero(st.labels == held[0])):
            out[held[0]] = sid
    return out


def shared_segments(
    labels: np.ndarray, masks: dict[str, np.ndarray], merged: dict[str, str] | None = None
) -> dict[int, list[str]]:
    """The segments of ``labels`` (H, W) that hold two or more distinct objects verified by
    pushing: ``{segment id: their session ids}``, in the order of ``masks``.

    ``masks`` holds each object's (H, W) bool pixels in the frame of ``labels``. An object is
    held by the segment holding at least half of its pixels. Two objects are distinct when they
    share less than half of the smaller one's pixels (two sessions of one object, or one that
    verified a fragment of the other's object, share most) and the perception service did not
    merge them as one object that moved as one (``merged``: session → the first session of
    its object, the segmentation's ``merged_sessions``): a segment holding two distinct
    verified objects is not one object, whatever either push verified.
    """
    one = merged or {}
    held: dict[int, list[str]] = {}
    for sid, mask in masks.items():
        m = np.asarray(mask, dtype=bool)
        if m.shape != labels.shape:
            continue
        h = holding_segment(labels, m)
        if h is not None and 2 * h[1] >= int(np.count_nonzero(m)):
            held.setdefault(h[0], []).append(sid)
    out: dict[int, list[str]] = {}
    for seg, sids in held.items():
        distinct: list[str] = []
        for sid in sids:
            m = np.asarray(masks[sid], dtype=bool)
            if all(
                not _same_object(m, np.asarray(masks[o], dtype=bool))
                and one.get(sid, sid) != one.get(o, o)
                for o in distinct
            ):
                distinct.append(sid)
        if len(distinct) >= 2:
            out[seg] = distinct
    return out


def _same_object(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two masks share at least half of the smaller one's pixels."""
    smaller = min(int(np.count_nonzero(a)), int(np.count_nonzero(b)))
    return 2 * int(np.count_nonzero(a & b)) >= max(smaller, 1)


def board_get(bb: Board, key: str, default: Any = None) -> Any:
    try:
        return bb.get(key)
    except (KeyError, AttributeError):
        return default


def board_scene(bb: Board) -> SceneState:
    st = board_get(bb, bbk.SEGMENTATION)
    if not isinstance(st, SceneState):
        raise StepFailed("no segmentation yet")
    return st


def board_frame(bb: Board) -> RgbdFrame:
    f = board_get(bb, bbk.FRAME)
    if not isinstance(f, RgbdFrame):
        raise StepFailed("no frame yet")
    return f


def board_cfg(bb: Board) -> AppConfig:
    cfg = board_get(bb, bbk.CONFIG)
    return cfg if isinstance(cfg, AppConfig) else AppConfig()


def points_of(frame: RgbdFrame, mask: np.ndarray) -> np.ndarray:
    """(N, 3) float64 world points of the pixels of ``mask`` (H, W) with valid depth."""
    rows, cols = np.nonzero(mask & np.isfinite(frame.depth) & (frame.depth > 0))
    z = frame.depth[rows, cols].astype(np.float64)
    K_ = frame.K
    x = (cols - K_[0, 2]) * z / K_[0, 0]
    y = (rows - K_[1, 2]) * z / K_[1, 1]
    cam = np.stack([x, y, z, np.ones_like(z)], axis=1)
    return np.asarray((cam @ frame.T_world_cam.T)[:, :3], np.float64)


#: A point nearer the camera than the surface it saw along the point's ray by more than this,
#: metres, is seen through (the camera sees past where it would be): 2 cm, above a stereo
#: head's depth noise at the table and below an object's size.
SEEN_THROUGH_M = 0.02


def seen_through(
    frame: RgbdFrame, points_world: np.ndarray, tol_m: float = SEEN_THROUGH_M
) -> tuple[int, int]:
    """How many of ``points_world`` (N, 3) project into ``frame`` onto a pixel with depth, and
    how many of those the camera sees through: they lie more than ``tol_m`` nearer than the
    surface it saw there, so nothing stands where they are. Points behind the seen surface
    (hidden, or turned away) count as in view, not seen through."""
    pts = np.asarray(points_world, np.float64).reshape(-1, 3)
    if not len(pts):
        return 0, 0
    T_cam_world = np.linalg.inv(frame.T_world_cam)
    cam = pts @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    z = cam[:, 2]
    h, w = frame.shape
    with np.errstate(divide="ignore", invalid="ignore"):
        col = np.round(frame.K[0, 0] * cam[:, 0] / z + frame.K[0, 2])
        row = np.round(frame.K[1, 1] * cam[:, 1] / z + frame.K[1, 2])
    inside = (z > 1e-6) & (col >= 0) & (col < w) & (row >= 0) & (row < h)
    seen = np.full(len(pts), np.nan)
    seen[inside] = frame.depth[row[inside].astype(np.int64), col[inside].astype(np.int64)]
    with np.errstate(invalid="ignore"):
        ok = inside & np.isfinite(seen) & (seen > 0)
        through = ok & (z < seen - tol_m)
    return int(np.count_nonzero(ok)), int(np.count_nonzero(through))


#: A segment of fewer pixels than this (about 25 × 25) is small: its outline's jitter from frame
#: to frame is a large part of it, so its intersection over union is no test of identity.
SMALL_SEGMENT_PX = 625


def carry_over(old: SceneState, new: SceneState, ids: list[int]) -> dict[int, int]:
    """Map segments of ``old`` to the segment of ``new`` covering the same pixels.

    A segment maps when its best-matching new segment has intersection over union ≥ 0.5. A
    small segment (:data:`SMALL_SEGMENT_PX`) that none matches so maps to the nearest new
    segment of 0.5–2 × its size whose centroid lies within one of its diameters (at least
    4 px) of its own, when no other old segment is nearer to that one.

    Returns:
        ``{old id: new id}`` for the ids in ``ids`` that map.
    """
    out: dict[int, int] = {}
    if old.labels.shape != new.labels.shape:
        return out
    centroids: tuple[Centroids, Centroids] | None = None
    for sid in ids:
        m = old.labels == sid
        if not m.any():
            continue
        cand, counts = np.unique(new.labels[m], return_counts=True)
        best, best_iou = 0, 0.0
        for c, n in zip(cand, counts, strict=True):
            if c == 0:
                continue
            union = np.count_nonzero(m | (new.labels == c))
            iou = float(n) / float(max(int(union), 1))
            if iou > best_iou:
                best, best_iou = int(c), iou
        if best and best_iou >= 0.5:
            out[sid] = best
        elif int(m.sum()) < SMALL_SEGMENT_PX:
            if centroids is None:  # computed once, only when a small segment needs them
                centroids = (_centroids(old.labels), _centroids(new.labels))
            near = _nearest_like(*centroids, sid)
            if near:
                out[sid] = near
    return out


#: {segment id: ((row, col) centroid, pixels)} of a label image's segments.
Centroids = dict[int, tuple[np.ndarray, int]]


def _centroids(labels: np.ndarray) -> Centroids:
    """The centroid and size of each labelled segment of ``labels``."""
    out: Centroids = {}
    for i in np.unique(labels):
        if i == 0:
            continue
        rc = np.argwhere(labels == i)
        out[int(i)] = (rc.mean(axis=0), len(rc))
    return out


def _nearest_like(olds: Centroids, news: Centroids, sid: int) -> int:
    """The new segment a small old segment ``sid`` became (0: none): see :func:`carry_over`."""
    c0, n0 = olds[sid]
    reach = max(4.0, 2.0 * float(np.sqrt(n0 / np.pi)))
    best, best_d = 0, np.inf
    for j, (c, n) in news.items():
        d = float(np.linalg.norm(c - c0))
        if 0.5 * n0 <= n <= 2.0 * n0 and d <= reach and d < best_d:
            best, best_d = j, d
    if not best:
        return 0
    cb = news[best][0]
    rivals = (float(np.linalg.norm(c - cb)) for i, (c, _) in olds.items() if i != sid)
    return best if all(d > best_d for d in rivals) else 0


#: Point counts of two segments within this ratio of each other are one segment that kept its
#: extent: a segment that split, merged or took a neighbour changed by more (on the default
#: scene a two-box segment of 607 points split into 412 and 340); a pushed object seen anew
#: changes by less.
SAME_EXTENT = 1.25


def same_extent(a: int, b: int) -> bool:
    """Whether two segments of ``a`` and ``b`` cloud points are about one size
    (:data:`SAME_EXTENT`)."""
    return a > 0 and b > 0 and max(a, b) <= SAME_EXTENT * min(a, b)


def keep_names(
    old: SceneState, new: SceneState, objects: Sequence[PushedObject] = ()
) -> SceneState:
    """``new`` with each segment that is an old one called by the old one's colour name: one
    name per object through a run, though the colour read off its pixels wavers between
    frames (light, the arm's shadow, what a push uncovered).

    A new segment is an old one when it covers the same pixels (:func:`carry_over`, the only
    old segment that maps to it) or holds a pushed object followed into its frame
    (``objects``, :func:`verified_segments`: the object is at least half of it and it at least
    half of the object), and it kept its extent (:func:`same_extent`); the pushed object's
    name is the one it was first pushed as (:attr:`PushedObject.name`). A segment that split,
    merged or took a neighbour keeps the colour read off it.
    """
    names: dict[int, str] = {}
    olds = {s.id: s for s in old.segments}
    news = {s.id: s for s in new.segments}
    mapping = carry_over(old, new, old.ids)
    hits = Counter(mapping.values())
    for o, n in mapping.items():
        if hits[n] == 1 and same_extent(olds[o].n_points, news[n].n_points):
            names[n] = olds[o].color
    followed = {o.session_id: o for o in objects if o.name}
    for seg, session in verified_segments(new, followed).items():
        obj = followed[session]
        if same_extent(obj.named_points, news[seg].n_points):
            names[seg] = obj.name
    if not any(names.get(s.id, s.color) != s.color for s in new.segments):
        return new
    return replace(new, segments=[replace(s, color=names.get(s.id, s.color)) for s in new.segments])


#: Why a segment is confident when it holds an object verified by pushing.
PUSHED = "pushed"


def adopt(bb: Board, new: SceneState) -> str:
    """Make ``new`` the current segmentation, carrying trust, give-ups, the pushes aimed at
    each segment and the target over (to the new segment covering the same pixels).

    Trust earned by a push (:data:`PUSHED`) follows the verified object, not the pixels: it
    is carried by pixels only to a segmentation of the same frame; in a new frame a pushed
    object may have left its pixels to another, so it goes to the segment holding the object
    its session verified (:func:`verified_segments` here; the segment leaf adds the objects it
    found again by their masks and sessions)."""
    old = board_get(bb, bbk.SEGMENTATION)
    step = int(board_get(bb, bbk.STEP, 0) or 0) + 1
    new = replace(new, step=step)
    if isinstance(old, SceneState):
        objects = {
            **(board_get(bb, bbk.PUSH_TRACKED, {}) or {}),
            **(board_get(bb, bbk.VERIFIED, {}) or {}),
        }
        new = keep_names(old, new, [o for o in objects.values() if isinstance(o, PushedObject)])
    confident: dict[int, str] = dict(board_get(bb, bbk.CONFIDENT, {}) or {})
    given_up: list[int] = list(board_get(bb, bbk.GIVEN_UP, []) or [])
    attempts: dict[int, int] = dict(board_get(bb, bbk.PUSH_ATTEMPTS, {}) or {})
    target = board_get(bb, bbk.TARGET)
    if isinstance(old, SceneState):
        same_view = old.frame is new.frame
        keep = [
            i for i, why in confident.items() if why != "ranker" and (same_view or why != PUSHED)
        ]
        ids = [*keep, *given_up, *attempts, *([target] if target else [])]
        mapping = carry_over(old, new, list(dict.fromkeys(ids)))
        confident = {mapping[i]: confident[i] for i in keep if i in mapping}
        given_up = [mapping[i] for i in given_up if i in mapping]
        moved: dict[int, int] = {}
        for i, n in attempts.items():
            if i in mapping:
                moved[mapping[i]] = max(moved.get(mapping[i], 0), n)
        attempts = moved
        target = mapping.get(target) if target else None
    else:
        confident = {}
        given_up = []
        attempts = {}
    verified = board_get(bb, bbk.VERIFIED, {}) or {}
    for seg, _ in verified_segments(new, verified).items():
        confident[seg] = PUSHED
    bb.set(bbk.SEGMENTATION, new, overwrite=True)
    most = int(board_get(bb, bbk.MOST_SEGMENTS, 0) or 0)
    bb.set(bbk.MOST_SEGMENTS, max(most, len(new.segments)), overwrite=True)
    bb.set(bbk.STEP, step, overwrite=True)
    bb.set(bbk.CONFIDENT, confident, overwrite=True)
    bb.set(bbk.GIVEN_UP, given_up, overwrite=True)
    bb.set(bbk.PUSH_ATTEMPTS, attempts, overwrite=True)
    bb.set(bbk.TARGET, target, overwrite=True)
    if isinstance(old, SceneState) and old.scene_id != new.scene_id:
        bb.set(bbk.QUESTION, None, overwrite=True)  # a new scene: the dialog starts over
    colours = ", ".join(s.color for s in new.segments) or "none"
    return f"{counted(len(new.segments), 'segment')} ({colours})"


SEG_WRITES = (
    bbk.SEGMENTATION,
    bbk.MOST_SEGMENTS,
    bbk.STEP,
    bbk.CONFIDENT,
    bbk.GIVEN_UP,
    bbk.PUSH_ATTEMPTS,
    bbk.TARGET,
    bbk.QUESTION,
)
#: What :func:`adopt` reads besides :data:`SEG_WRITES`: the pushed objects, whose segments
#: keep their names (:func:`keep_names`).
SEG_READS = (*SEG_WRITES, bbk.PUSH_TRACKED, bbk.VERIFIED)


def pushed_object(bb: Board) -> PushedObject | None:
    """The object the current tracking session follows (None: no session)."""
    sid = board_get(bb, bbk.PUSH_SESSION)
    tracked = board_get(bb, bbk.PUSH_TRACKED, {}) or {}
    obj = tracked.get(sid) if sid else None
    return obj if isinstance(obj, PushedObject) else None
