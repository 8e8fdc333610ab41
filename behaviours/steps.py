"""What each leaf of the tree does: the service calls (:class:`~behaviours.leaves.Call`) and the
pure steps between them (choose a target, verify a push, take stock).

This is the one module that knows the services' message contracts; :mod:`behaviours.trees`
only arranges these steps.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
from behaviours.leaves import Board, BusContext, Call, StepFailed
from behaviours.services import question_of
from bus.acts import ActKind, DialogAct, ObjectRef
from bus.dialog_msgs import AskRequest
from bus.keys import Node
from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus
from bus.messages import Ack, ArmRequest, CaptureRequest, MoveOutcome, MoveStatus, RgbdFrame
from bus.perception_msgs import (
    AnalyseReply,
    AnalyseRequest,
    PushTrackPhase,
    PushTrackReply,
    PushTrackRequest,
    RankReply,
    RankRequest,
    ResegmentCommand,
    ResegmentKind,
    SegmentationMsg,
    SegmentInfo,
    SegmentRequest,
)
from manipulation.retry import PushMemory

log = logging.getLogger(__name__)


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
    """The segments of ``st`` that hold an object verified by pushing: ``{segment id: session
    id}``, a segment holding at least half of the object's pixels whose mask is of the same
    frame as the segmentation (an object whose frame has been replaced is left out)."""
    out: dict[int, str] = {}
    for sid, obj in verified.items():
        if obj.frame is not st.frame or obj.mask.shape != st.labels.shape:
            continue
        held = holding_segment(st.labels, obj.mask)
        if held is not None and 2 * held[1] >= int(np.count_nonzero(obj.mask)):
            out[held[0]] = sid
    return out


def _get(bb: Board, key: str, default: Any = None) -> Any:
    try:
        return bb.get(key)
    except (KeyError, AttributeError):
        return default


def _state(bb: Board) -> SceneState:
    st = _get(bb, bbk.SEGMENTATION)
    if not isinstance(st, SceneState):
        raise StepFailed("no segmentation yet")
    return st


def _frame(bb: Board) -> RgbdFrame:
    f = _get(bb, bbk.FRAME)
    if not isinstance(f, RgbdFrame):
        raise StepFailed("no frame yet")
    return f


def _cfg(bb: Board) -> AppConfig:
    cfg = _get(bb, bbk.CONFIG)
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


def carry_over(old: SceneState, new: SceneState, ids: list[int]) -> dict[int, int]:
    """Map segments of ``old`` to the segment of ``new`` covering the same pixels.

    A segment maps when its best-matching new segment has intersection over union ≥ 0.5.

    Returns:
        ``{old id: new id}`` for the ids in ``ids`` that map.
    """
    out: dict[int, int] = {}
    if old.labels.shape != new.labels.shape:
        return out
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
    return out


def adopt(bb: Board, new: SceneState) -> str:
    """Make ``new`` the current segmentation, carrying trust, give-ups and the target over."""
    old = _get(bb, bbk.SEGMENTATION)
    step = int(_get(bb, bbk.STEP, 0) or 0) + 1
    new = replace(new, step=step)
    confident: dict[int, str] = dict(_get(bb, bbk.CONFIDENT, {}) or {})
    given_up: list[int] = list(_get(bb, bbk.GIVEN_UP, []) or [])
    target = _get(bb, bbk.TARGET)
    if isinstance(old, SceneState):
        keep = [i for i, why in confident.items() if why != "ranker"]
        mapping = carry_over(old, new, [*keep, *given_up, *([target] if target else [])])
        confident = {mapping[i]: confident[i] for i in keep if i in mapping}
        given_up = [mapping[i] for i in given_up if i in mapping]
        target = mapping.get(target) if target else None
    else:
        confident = {}
        given_up = []
    bb.set(bbk.SEGMENTATION, new, overwrite=True)
    most = int(_get(bb, bbk.MOST_SEGMENTS, 0) or 0)
    bb.set(bbk.MOST_SEGMENTS, max(most, len(new.segments)), overwrite=True)
    bb.set(bbk.STEP, step, overwrite=True)
    bb.set(bbk.CONFIDENT, confident, overwrite=True)
    bb.set(bbk.GIVEN_UP, given_up, overwrite=True)
    bb.set(bbk.TARGET, target, overwrite=True)
    if isinstance(old, SceneState) and old.scene_id != new.scene_id:
        bb.set(bbk.QUESTION, None, overwrite=True)  # a new scene: the dialog starts over
    colours = ", ".join(s.color for s in new.segments) or "none"
    return f"{len(new.segments)} segments ({colours})"


# ------------------------------------------------------------------------------ calls

SEG_WRITES = (
    bbk.SEGMENTATION,
    bbk.MOST_SEGMENTS,
    bbk.STEP,
    bbk.CONFIDENT,
    bbk.GIVEN_UP,
    bbk.TARGET,
    bbk.QUESTION,
)


def capture_call(cfg: AppConfig) -> Call:
    """``head/capture`` → ``/look/frame``."""

    def on_reply(bb: Board, frame: RgbdFrame) -> str:
        bb.set(bbk.FRAME, frame, overwrite=True)
        h, w = frame.shape
        return f"frame {w}×{h} from {frame.frame_id or 'the head'}"

    return Call(
        Node.HEAD,
        "capture",
        RgbdFrame,
        lambda bb: CaptureRequest(True),
        on_reply,
        cfg.timeouts.capture_s,
        writes=(bbk.FRAME,),
    )


#: Depth change, metres, under which a pixel of a verified object still shows it.
STILL_THERE_M = 0.01
#: Share of a verified object's pixels that must still show it for it to be known in a frame.
STILL_THERE_SHARE = 0.6


def known_objects(
    frame: RgbdFrame, verified: dict[str, PushedObject], first: str | None = None
) -> list[tuple[str, np.ndarray]]:
    """The objects verified by pushing that ``frame`` shows where they were: ``(session id,
    (H, W) bool mask)``, ``first`` first, then the most verified points first; no pixel in two.

    An object whose mask is of ``frame`` itself is known there. One of an earlier frame, from
    the same camera pose, is known by the pixels whose depth changed less than
    :data:`STILL_THERE_M`, when they are at least :data:`STILL_THERE_SHARE` of it (otherwise
    it moved or is hidden, and the next segmentation finds it again).
    """
    order = sorted(verified.items(), key=lambda kv: (kv[0] != first, -kv[1].n_verified, kv[0]))
    taken = np.zeros(frame.shape, dtype=bool)
    out: list[tuple[str, np.ndarray]] = []
    for sid, obj in order:
        if not obj.verified or obj.mask.shape != frame.shape:
            continue
        mask = np.asarray(obj.mask, dtype=bool)
        if obj.frame is not frame:
            if not np.allclose(obj.frame.T_world_cam, frame.T_world_cam, atol=1e-4):
                continue
            now, then = frame.depth, obj.frame.depth
            with np.errstate(invalid="ignore"):
                still = (now > 0) & (then > 0) & (np.abs(now - then) < STILL_THERE_M)
            kept = mask & still
            if np.count_nonzero(kept) < STILL_THERE_SHARE * np.count_nonzero(mask):
                continue
            mask = kept
        mask = mask & ~taken
        if mask.any():
            taken |= mask
            out.append((sid, mask))
    return out


def segment_call(cfg: AppConfig, source: str = "segment") -> Call:
    """``perception/segment`` of ``/look/frame`` → ``/segment/segmentation``; the objects
    verified by pushing that the frame still shows (:func:`known_objects`) are segments of
    their own, and confident ("pushed")."""

    sent: list[tuple[str, np.ndarray]] = []  # the known objects of the request under way

    def request(bb: Board) -> SegmentRequest:
        verified = dict(_get(bb, bbk.VERIFIED, {}) or {})
        sent[:] = known_objects(_frame(bb), verified, _get(bb, bbk.PUSH_SESSION))
        masks = [m for _, m in sent]
        stack = np.stack(masks).astype(np.uint8) if masks else None
        return SegmentRequest(_frame(bb), rank=False, known_masks=stack)

    def on_reply(bb: Board, reply: SegmentationMsg) -> str:
        msg = adopt(bb, SceneState.of(_frame(bb), reply, source)) + f" ({reply.scene_id})"
        st = _state(bb)
        confident = dict(_get(bb, bbk.CONFIDENT, {}) or {})
        verified = dict(_get(bb, bbk.VERIFIED, {}) or {})
        n = 0
        for session, mask in sent:
            held = holding_segment(st.labels, mask)
            if held is None:
                continue
            seg = held[0]
            confident[seg] = "pushed"
            obj = verified.get(session)
            if isinstance(obj, PushedObject):
                verified[session] = replace(obj, segment=seg)
            n += 1
        bb.set(bbk.CONFIDENT, confident, overwrite=True)
        bb.set(bbk.VERIFIED, verified, overwrite=True)
        return msg + (f"; {n} verified objects kept" if n else "")

    return Call(
        Node.PERCEPTION,
        "segment",
        SegmentationMsg,
        request,
        on_reply,
        cfg.timeouts.segment_s,
        reads=(bbk.FRAME, bbk.VERIFIED, bbk.PUSH_SESSION, *SEG_WRITES),
        writes=(*SEG_WRITES, bbk.VERIFIED),
    )


def rank_call(cfg: AppConfig) -> Call:
    """``perception/rank`` of the segmentation → ``/rank/ranking`` and ``/rank/confident``."""

    def request(bb: Board) -> RankRequest:
        return RankRequest(_state(bb).scene_id)

    def on_reply(bb: Board, reply: RankReply) -> str:
        st = _state(bb)
        if reply.scene_id != st.scene_id:
            raise StepFailed(f"perception/rank ranked {reply.scene_id}, not {st.scene_id}")
        ranking = [
            (int(i), float(p)) for i, p in zip(reply.segment_ids, reply.p_wrong, strict=True)
        ]
        unknown = {i for i, _ in ranking} - set(st.ids)
        if unknown:
            raise StepFailed(
                f"perception/rank: ranked segments {sorted(unknown)} that do not exist"
            )
        confident = {
            i: why
            for i, why in (_get(bb, bbk.CONFIDENT, {}) or {}).items()
            if why != "ranker" and i in st.ids
        }
        trust = cfg.policy.trust_below(cfg.person)
        trusted = cfg.policy.ranker_trusted(cfg.person, reply.calibration_shown)
        bb.set(bbk.RANKER_TRUSTED, trusted, overwrite=True)
        if trusted:
            for i, p in ranking:
                if p < trust and i not in confident:
                    confident[i] = "ranker"
        bb.set(bbk.RANKING, ranking, overwrite=True)
        bb.set(bbk.CONFIDENT, confident, overwrite=True)
        if not ranking:
            return "no segment to rank"
        i, p = ranking[0]
        return f"most doubtful: {st.describe(i)}, p(wrong) = {p:.2f}; {len(confident)} confident"

    return Call(
        Node.PERCEPTION,
        "rank",
        RankReply,
        request,
        on_reply,
        cfg.timeouts.rank_s,
        reads=(bbk.SEGMENTATION, bbk.CONFIDENT),
        writes=(bbk.RANKING, bbk.CONFIDENT, bbk.RANKER_TRUSTED),
    )


def free_destination(
    st: SceneState, target: int, distance_m: float, lo: np.ndarray, hi: np.ndarray, n: int = 24
) -> np.ndarray | None:
    """Where to push ``target`` so it ends up away from the other segments.

    Candidates lie ``distance_m`` from the target's centroid (``n`` directions on the table,
    inside the workspace ``lo``…``hi`` with a margin); each is scored by how close the other
    segments come to the straight path of the push (centroid distance minus half their
    footprint); the best-scored one wins.

    Returns:
        (3,) float64 world point, or ``None`` when there is no other segment or no candidate.
    """
    seg = {s.id: s for s in st.segments}
    if target not in seg or len(seg) < 2:
        return None
    c = np.asarray(seg[target].centroid_world, np.float64)
    others = [
        (np.asarray(s.centroid_world[:2], np.float64), 0.5 * float(np.max(s.box_extent[:2])))
        for s in st.segments
        if s.id != target
    ]
    half = 0.5 * float(np.max(seg[target].box_extent[:2]))
    best, best_score = None, -np.inf
    for a in np.linspace(0.0, 2 * np.pi, n, endpoint=False):
        d = np.array([np.cos(a), np.sin(a)])
        end = c[:2] + distance_m * d
        margin = half + 0.02
        if np.any(end < lo[:2] + margin) or np.any(end > hi[:2] - margin):
            continue
        score = np.inf
        for centre, r in others:
            t = float(np.clip((centre - c[:2]) @ d, 0.0, distance_m))
            gap = float(np.linalg.norm(c[:2] + t * d - centre)) - r - half
            score = min(score, gap)
        if score > best_score:
            best, best_score = end, score
    if best is None:
        return None
    return np.array([best[0], best[1], c[2]], np.float64)


#: Stages of a push after which the object has been pushed, even if the push then failed.
PUSHED_STAGES = frozenset({"lift", "retreat"})


def scene_points(frame: RgbdFrame, lo: np.ndarray, hi: np.ndarray, stride: int = 2) -> np.ndarray:
    """(M, 3) float32 world points of ``frame`` over the workspace ``lo``…``hi`` (3,) each,
    above its table (``lo[2]``) and below its top: what the hand must keep clear of on a push.

    Every ``stride``-th pixel in x and y (the obstacle map's 1 cm cells need no more), so the
    request stays small.
    """
    mask = np.zeros(frame.shape, bool)
    mask[:: max(stride, 1), :: max(stride, 1)] = True
    pts = points_of(frame, mask)
    keep = np.all((pts[:, :2] >= lo[:2]) & (pts[:, :2] <= hi[:2]), axis=1)
    keep &= (pts[:, 2] > lo[2] + 0.005) & (pts[:, 2] <= hi[2])
    return np.ascontiguousarray(pts[keep], dtype=np.float32)


def _pushed_object(bb: Board) -> PushedObject | None:
    """The object the current tracking session follows (None: no session)."""
    sid = _get(bb, bbk.PUSH_SESSION)
    tracked = _get(bb, bbk.PUSH_TRACKED, {}) or {}
    obj = tracked.get(sid) if sid else None
    return obj if isinstance(obj, PushedObject) else None


def _push_points(bb: Board, st: SceneState, target: int) -> np.ndarray:
    """(N, 3) what a push of ``target`` pushes: the points of the object its tracking session
    follows, or the segment's own points when the session has none."""
    obj = _pushed_object(bb)
    if obj is not None and len(obj.points_world) >= 10:
        return obj.points_world
    return points_of(st.frame, st.labels == target)


def push_call(cfg: AppConfig) -> Call:
    """``manipulation/push`` of the target: the points of the object its tracking session
    follows (the hypothesis standing for the segment, or the object verified so far; the
    segment's own points when it has none), with the segmented frame's points (see
    :func:`scene_points`) so the service plans around the other objects, and what the
    session's earlier pushes tell the service's retry policy (``manipulation.retry``: which
    push of the object it is, whether it is the last the budget allows, whether it repeats a
    push that moved nothing); counts the push and logs the event."""

    def request(bb: Board) -> PushRequest:
        st = _state(bb)
        target = _get(bb, bbk.TARGET)
        if target is None:
            raise StepFailed("nothing to push: no target segment")
        pts = _push_points(bb, st, int(target))
        if len(pts) < 10:
            raise StepFailed(f"{st.describe(target)} has too few points to push ({len(pts)})")
        lo, hi = cfg.workspace.arrays()
        h, w = st.frame.shape
        bb.set(bbk.FRAME_BEFORE_PUSH, st.frame, overwrite=True)
        dest = None
        if cfg.workspace.push_into_free_space:
            dest = free_destination(st, int(target), cfg.workspace.push_distance_m, lo, hi)
        obj = _pushed_object(bb)
        memory = obj.memory if obj is not None else PushMemory()
        pushes = int(_get(bb, bbk.PUSHES, 0) or 0)
        ask = memory.ask(pts, keep_pushable=pushes + 1 < push_budget(bb))
        avoid = np.array(ask.avoid_directions_world, np.float64).reshape(-1, 2)
        return PushRequest(
            lo,
            hi,
            target_points_world=pts,
            K=st.frame.K,
            T_world_cam=st.frame.T_world_cam,
            image_width=w,
            image_height=h,
            push_distance_m=cfg.workspace.push_distance_m,
            central_point_world=dest,
            scene_points_world=scene_points(st.frame, lo, hi),
            push_index=ask.push_index,
            keep_pushable=ask.keep_pushable,
            repeat=ask.repeat,
            avoid_directions_world=avoid if ask.repeat else None,
        )

    def on_reply(bb: Board, out: PushOutcome) -> str:
        st = _state(bb)
        target = int(_get(bb, bbk.TARGET) or 0)
        obj = _pushed_object(bb)
        if obj is not None:  # what the next push of the object must know of this one
            obj.memory.record(
                _push_points(bb, st, target),
                tuple((float(x), float(y)) for x, y in out.planned_directions_world),
                tuple((float(x), float(y)) for x, y in out.tried_directions_world),
            )
        # a push that failed after the push stage itself (lift, retreat) has moved the object
        pushed = out.status is PushStatus.PUSHED or (
            out.status is PushStatus.FAILED and out.stage in PUSHED_STAGES
        )
        moved_arm = pushed or out.status in (PushStatus.CONTACT, PushStatus.STOPPED)
        pushes = int(_get(bb, bbk.PUSHES, 0) or 0) + (1 if moved_arm else 0)
        bb.set(bbk.PUSHES, pushes, overwrite=True)
        bb.set(bbk.PUSH_OUTCOME, out, overwrite=True)
        events = list(_get(bb, bbk.PUSH_EVENTS, []) or [])
        events.append(
            {
                "t": time.time(),
                "target": target,
                "target_name": st.describe(target),
                "status": out.status.value,
                "reason": out.reason,
                "arm": out.arm_id,
                "stage": out.stage,
                "vector_m": [round(float(v), 3) for v in out.push_vector_world],
                "step": st.step,
                "round": int(_get(bb, bbk.ROUND, 0) or 0),
            }
        )
        bb.set(bbk.PUSH_EVENTS, events, overwrite=True)
        why = f": {out.reason}" if out.reason else ""
        if out.status is PushStatus.STOPPED:
            # Someone stopped the arm (Ctrl-C, the wrench guard, an operator's arm/stop): the
            # run ends here; nothing pushes again.
            bb.set(bbk.VERDICT, f"stopped: push of {st.describe(target)}{why}", overwrite=True)
        if not pushed:
            raise StepFailed(f"push of {st.describe(target)}: {out.status.value}{why}")
        d = float(np.linalg.norm(out.push_vector_world))
        done = f"pushed {st.describe(target)} by {d * 100:.0f} cm with {out.arm_id}"
        return done if out.status is PushStatus.PUSHED else f"{done}, then {out.reason}"

    def stop_arms(bus: BusContext) -> None:
        bus.client(Node.ARM, "stop", Ack).request(ArmRequest("*"), cfg.timeouts.stop_s)

    return Call(
        Node.MANIPULATION,
        "push",
        PushOutcome,
        request,
        on_reply,
        cfg.timeouts.push_s,
        reads=(
            bbk.CONFIG,
            bbk.SEGMENTATION,
            bbk.TARGET,
            bbk.PUSH_SESSION,
            bbk.PUSH_TRACKED,
            bbk.PUSHES,
            bbk.MOST_SEGMENTS,
            bbk.PUSH_EVENTS,
        ),
        # (the verdict: a stopped push ends the run)
        writes=(
            bbk.FRAME_BEFORE_PUSH,
            bbk.PUSHES,
            bbk.PUSH_OUTCOME,
            bbk.PUSH_EVENTS,
            bbk.VERDICT,
        ),
        on_cancel=stop_arms,
        # the arm's driver (the arm and its force-torque sensor): a push sent while it is
        # away would fail at once; the leaf waits for it to come back
        waits_for=(Node.ARM, Node.FT),
    )


def track_target(bb: Board) -> str:
    """Continue the tracking session whose object is the target segment → ``/push/session``:
    the open session whose object's mask covers the segment's pixels with intersection over
    union ≥ 0.5, best first; fails when there is none (a new session begins)."""
    st = _state(bb)
    target = _get(bb, bbk.TARGET)
    bb.set(bbk.PUSH_SESSION, None, overwrite=True)
    if target is None:
        raise StepFailed("no target segment")
    seg = st.labels == int(target)
    best, best_iou = None, 0.0
    for sid, obj in (_get(bb, bbk.PUSH_TRACKED, {}) or {}).items():
        if not isinstance(obj, PushedObject) or obj.mask.shape != seg.shape:
            continue
        union = int(np.count_nonzero(obj.mask | seg))
        iou = float(np.count_nonzero(obj.mask & seg)) / float(max(union, 1))
        if iou > best_iou:
            best, best_iou = sid, iou
    if best is None or best_iou < 0.5:
        raise StepFailed(f"no tracking session follows {st.describe(int(target))}")
    bb.set(bbk.PUSH_SESSION, best, overwrite=True)
    return f"{best} follows {st.describe(int(target))} (IoU {best_iou:.2f})"


def begin_track_call(cfg: AppConfig) -> Call:
    """``perception/push_track`` begin on the segmented frame and the target segment → a new
    session in ``/push/tracked``, ``/push/session``."""

    def request(bb: Board) -> PushTrackRequest:
        st = _state(bb)
        target = _get(bb, bbk.TARGET)
        if target is None:
            raise StepFailed("no target segment to track")
        mask = (st.labels == int(target)).astype(np.uint8)
        return PushTrackRequest(PushTrackPhase.BEGIN, frame=st.frame, target_mask=mask)

    def on_reply(bb: Board, reply: PushTrackReply) -> str:
        st = _state(bb)
        obj = PushedObject.of(reply, st.frame)
        tracked = dict(_get(bb, bbk.PUSH_TRACKED, {}) or {})
        tracked[obj.session_id] = obj
        bb.set(bbk.PUSH_TRACKED, tracked, overwrite=True)
        bb.set(bbk.PUSH_SESSION, obj.session_id, overwrite=True)
        return f"{reply.session_id}: {reply.message} ({reply.seconds:.1f} s)"

    return Call(
        Node.PERCEPTION,
        "push_track",
        PushTrackReply,
        request,
        on_reply,
        cfg.timeouts.track_s,
        reads=(bbk.SEGMENTATION, bbk.TARGET, bbk.PUSH_TRACKED),
        writes=(bbk.PUSH_TRACKED, bbk.PUSH_SESSION),
    )


def track_call(cfg: AppConfig) -> Call:
    """``perception/push_track`` after the push: the session's analysis of the new frame →
    ``/push/analysis``, the object in ``/push/tracked``, and in ``/push/verified`` while it is
    verified. The session ends (its descriptor kept by the service) when the push budget is
    spent."""

    def request(bb: Board) -> PushTrackRequest:
        sid = _get(bb, bbk.PUSH_SESSION)
        if not sid:
            raise StepFailed("no tracking session for the push")
        out = _get(bb, bbk.PUSH_OUTCOME)
        vector = None
        if isinstance(out, PushOutcome) and np.any(out.push_vector_world):
            vector = np.asarray(out.push_vector_world, dtype=np.float64)
        last = int(_get(bb, bbk.PUSHES, 0) or 0) >= push_budget(bb)
        return PushTrackRequest(
            PushTrackPhase.AFTER, str(sid), _frame(bb), push_vector_world=vector, end=last
        )

    def on_reply(bb: Board, reply: PushTrackReply) -> str:
        obj = PushedObject.of(reply, _frame(bb))
        bb.set(bbk.PUSH_ANALYSIS, reply, overwrite=True)
        tracked = dict(_get(bb, bbk.PUSH_TRACKED, {}) or {})
        verified = dict(_get(bb, bbk.VERIFIED, {}) or {})
        old = tracked.pop(obj.session_id, None)
        if isinstance(old, PushedObject):
            obj.memory = old.memory
        if not reply.ended:
            tracked[obj.session_id] = obj
        verified.pop(obj.session_id, None)
        if obj.verified and obj.mask.any():
            verified[obj.session_id] = obj
        bb.set(bbk.PUSH_TRACKED, tracked, overwrite=True)
        bb.set(bbk.VERIFIED, verified, overwrite=True)
        events = list(_get(bb, bbk.PUSH_EVENTS, []) or [])
        if events:
            events[-1] = {
                **events[-1],
                "session": reply.session_id,
                "moved": reply.moved,
                "verified": reply.verified,
                "n_verified": reply.n_verified,
                "motion_m": round(reply.motion_m, 3),
                "analysis": reply.message,
            }
            bb.set(bbk.PUSH_EVENTS, events, overwrite=True)
        return f"{reply.message} ({reply.seconds:.1f} s)"

    return Call(
        Node.PERCEPTION,
        "push_track",
        PushTrackReply,
        request,
        on_reply,
        cfg.timeouts.track_s,
        reads=(
            bbk.CONFIG,
            bbk.FRAME,
            bbk.PUSH_SESSION,
            bbk.PUSH_OUTCOME,
            bbk.PUSHES,
            bbk.MOST_SEGMENTS,
            bbk.PUSH_EVENTS,
            bbk.PUSH_TRACKED,
            bbk.VERIFIED,
        ),
        writes=(bbk.PUSH_ANALYSIS, bbk.PUSH_EVENTS, bbk.PUSH_TRACKED, bbk.VERIFIED),
    )


def stop_call(cfg: AppConfig) -> Call:
    """``arm/stop`` of every arm."""
    return Call(
        Node.ARM,
        "stop",
        Ack,
        lambda bb: ArmRequest("*"),
        lambda bb, ack: "every arm stopped",
        cfg.timeouts.stop_s,
    )


def _transcript(bb: Board, acts: list[DialogAct]) -> None:
    lines = list(_get(bb, bbk.TRANSCRIPT, []) or [])
    for a in acts:
        lines.append(
            {
                "t": time.time(),
                "speaker": a.speaker,
                "text": a.text,
                "act": a.kind.value,
                "args": a.args(),
            }
        )
    bb.set(bbk.TRANSCRIPT, lines, overwrite=True)


def _analysis_reply(bb: Board, reply: AnalyseReply) -> str:
    st = _state(bb)
    _transcript(bb, [a for a in reply.acts if a.speaker == "robot"])
    msg = ""
    seg = reply.segmentation
    changed = seg.labels.shape != st.labels.shape or not np.array_equal(
        seg.labels.astype(np.int32), st.labels
    )
    if changed:
        msg = adopt(bb, SceneState.of(st.frame, seg, "answer")) + "; "
    q = question_of(list(reply.acts))
    bb.set(bbk.QUESTION, q, overwrite=True)
    if reply.done:
        cur = _state(bb)
        bb.set(bbk.CONFIDENT, {i: "person" for i in cur.ids}, overwrite=True)
        return msg + "the person confirmed the scene"
    return msg + (f"next question: {q.kind.value}" if q is not None else "nothing to ask")


def start_dialog_call(cfg: AppConfig) -> Call:
    """``perception/analyse`` opening on the current scene → ``/ask/question``."""

    def request(bb: Board) -> AnalyseRequest:
        return AnalyseRequest(_state(bb).scene_id, None)

    def on_reply(bb: Board, reply: AnalyseReply) -> str:
        out = _analysis_reply(bb, reply)
        if _get(bb, bbk.QUESTION) is None:
            raise StepFailed("the scene analysis has nothing to ask")
        return out

    return Call(
        Node.PERCEPTION,
        "analyse",
        AnalyseReply,
        request,
        on_reply,
        cfg.timeouts.analyse_s,
        reads=(bbk.TRANSCRIPT, *SEG_WRITES),
        writes=(bbk.QUESTION, bbk.TRANSCRIPT, *SEG_WRITES),
    )


def answer_call(cfg: AppConfig) -> Call:
    """``perception/analyse`` with the person's answer: re-segments, asks the next question."""

    def request(bb: Board) -> AnalyseRequest:
        ans = _get(bb, bbk.ANSWER)
        if not isinstance(ans, DialogAct):
            raise StepFailed("no answer to use")
        return AnalyseRequest(_state(bb).scene_id, ans)

    return Call(
        Node.PERCEPTION,
        "analyse",
        AnalyseReply,
        request,
        _analysis_reply,
        cfg.timeouts.analyse_s,
        reads=(bbk.ANSWER, bbk.TRANSCRIPT, *SEG_WRITES),
        writes=(bbk.QUESTION, bbk.TRANSCRIPT, *SEG_WRITES),
    )


def ask_call(cfg: AppConfig) -> Call:
    """``dialog/ask`` the pending question → ``/ask/answer``; counts the question."""

    def request(bb: Board) -> AskRequest:
        q = _get(bb, bbk.QUESTION)
        if not isinstance(q, DialogAct):
            raise StepFailed("no question to ask")
        st = _state(bb)
        scene = [
            ObjectRef(id=s.id, color=s.color, place=s.place[0] if s.place else None)
            for s in st.segments
        ]
        return AskRequest(q, scene, cfg.timeouts.answer_s)

    def on_reply(bb: Board, act: DialogAct) -> str:
        bb.set(bbk.ANSWER, act, overwrite=True)
        bb.set(bbk.QUESTIONS, int(_get(bb, bbk.QUESTIONS, 0) or 0) + 1, overwrite=True)
        if act.kind is not ActKind.NO_ANSWER:
            _transcript(bb, [replace(act, speaker="user")])
        text = f" “{act.text}”" if act.text else ""
        return f"the person answered {act.kind.value}{text}"

    return Call(
        Node.DIALOG,
        "ask",
        DialogAct,
        request,
        on_reply,
        cfg.timeouts.ask_s,
        reads=(bbk.QUESTION, bbk.QUESTIONS, bbk.TRANSCRIPT, bbk.SEGMENTATION),
        writes=(bbk.ANSWER, bbk.QUESTIONS, bbk.TRANSCRIPT),
    )


# ------------------------------------------------------------------------------ pure steps


def start_run(bb: Board) -> str:
    """Reset the counters and start the clock."""
    bb.set(bbk.STARTED_S, time.monotonic(), overwrite=True)
    for k, v in (
        (bbk.ROUND, 0),
        (bbk.QUESTIONS, 0),
        (bbk.PUSHES, 0),
        (bbk.MOST_SEGMENTS, 0),
        (bbk.RANKER_TRUSTED, False),
        (bbk.VERDICT, ""),
        (bbk.CONFIDENT, {}),
        (bbk.GIVEN_UP, []),
        (bbk.PUSH_EVENTS, []),
        (bbk.TRANSCRIPT, []),
        (bbk.TARGET, None),
        (bbk.QUESTION, None),
        (bbk.STEP, 0),
    ):
        bb.set(k, v, overwrite=True)
    cfg = _cfg(bb)
    who = "with a person" if cfg.person else "autonomously"
    b = cfg.budget
    pushes = (
        f"≤ {b.max_pushes} pushes"
        if b.max_pushes is not None
        else f"≤ {b.pushes_per_segment} pushes a segment (≤ {b.push_cap})"
    )
    return (
        f"exploring {who}: {pushes}, "
        f"≤ {cfg.budget.max_questions} questions, ≤ {cfg.budget.max_seconds:.0f} s"
    )


def _uncertain(bb: Board) -> list[tuple[int, float]]:
    """Ranked segments that are neither confident nor given up."""
    confident = _get(bb, bbk.CONFIDENT, {}) or {}
    given_up = set(_get(bb, bbk.GIVEN_UP, []) or [])
    return [
        (i, p)
        for i, p in (_get(bb, bbk.RANKING, []) or [])
        if i not in confident and i not in given_up
    ]


def pick_target(bb: Board) -> str:
    """The most doubtful segment that is neither confident nor given up → ``/rank/target``."""
    bb.set(bbk.ROUND, int(_get(bb, bbk.ROUND, 0) or 0) + 1, overwrite=True)
    left = _uncertain(bb)
    if not left:
        raise StepFailed("no uncertain segment left")
    sid, p = left[0]
    bb.set(bbk.TARGET, sid, overwrite=True)
    return f"{_state(bb).describe(sid)}, p(wrong) = {p:.2f}"


def _target_p(bb: Board) -> float:
    sid = _get(bb, bbk.TARGET)
    for i, p in _get(bb, bbk.RANKING, []) or []:
        if i == sid:
            return float(p)
    return 0.0


def can_ask(bb: Board) -> tuple[bool, str]:
    """A person is in the loop and the target is doubtful enough to ask about."""
    cfg = _cfg(bb)
    if not cfg.person or not cfg.policy.ask_when_person:
        return False, "nobody to ask"
    p = _target_p(bb)
    if p < cfg.policy.ask_above:
        return False, f"p(wrong) {p:.2f} < {cfg.policy.ask_above:.2f}: not worth a question"
    return True, f"p(wrong) {p:.2f} ≥ {cfg.policy.ask_above:.2f}"


def questions_left(bb: Board) -> tuple[bool, str]:
    """The question budget is not spent."""
    cfg = _cfg(bb)
    n = int(_get(bb, bbk.QUESTIONS, 0) or 0)
    return n < cfg.budget.max_questions, f"{n} of {cfg.budget.max_questions} questions asked"


def has_question(bb: Board) -> tuple[bool, str]:
    """A question of the scene analysis is pending."""
    q = _get(bb, bbk.QUESTION)
    return (q is not None, f"pending: {q.kind.value}" if q is not None else "no question pending")


def answered(bb: Board) -> tuple[bool, str]:
    """Whether to use the answer: not after silence (push instead); not after "find out
    yourself" while a push is possible (push instead) — without pushes left the scene
    analysis finds out itself (it splits the doubtful segment)."""
    a = _get(bb, bbk.ANSWER)
    if not isinstance(a, DialogAct) or a.kind is ActKind.NO_ANSWER:
        return False, "nobody answered in time: push instead"
    if a.kind is ActKind.EXPLORE:
        if can_push(bb)[0]:
            return False, "the person said to find out by pushing"
        return True, "find out yourself, but no push is possible: the analysis splits it"
    return True, f"answer: {a.kind.value}"


def push_budget(bb: Board) -> int:
    """The run's push budget now (:meth:`BudgetConfig.pushes_allowed` of the most segments
    seen at once)."""
    return _cfg(bb).budget.pushes_allowed(int(_get(bb, bbk.MOST_SEGMENTS, 0) or 0))


def can_push(bb: Board) -> tuple[bool, str]:
    """Pushes are left and the target needs one: doubtful enough, or, when the ranker may not
    call a segment confident alone, any segment not yet confident."""
    cfg = _cfg(bb)
    n = int(_get(bb, bbk.PUSHES, 0) or 0)
    budget = push_budget(bb)
    if n >= budget:
        return False, f"push budget spent ({n} of {budget})"
    p = _target_p(bb)
    if _ranker_trusted(bb) and p < cfg.policy.push_above:
        return False, f"p(wrong) {p:.2f} < {cfg.policy.push_above:.2f}: not worth a push"
    why = f"p(wrong) {p:.2f}" if _ranker_trusted(bb) else "not verified yet"
    return True, f"push {n + 1} of {budget} so far ({why})"


def _ranker_trusted(bb: Board) -> bool:
    """Whether the last ranking's word alone counts (see ``PolicyConfig.ranker_trusted``)."""
    return bool(_get(bb, bbk.RANKER_TRUSTED, False))


def _moved_segment(st: SceneState, analysis: PushTrackReply) -> tuple[int, float]:
    """The segment holding most of the tracked object's pixels, and the share of it they
    cover."""
    held = holding_segment(st.labels, analysis.mask.astype(bool))
    if held is None:
        raise StepFailed("the moved object is not in the new segmentation")
    sid, n = held
    return sid, float(n) / float(max(int(np.count_nonzero(st.labels == sid)), 1))


def _note_segment(bb: Board, analysis: PushTrackReply, sid: int) -> None:
    """Record ``sid`` as the segment of the verified object of ``analysis``."""
    verified = dict(_get(bb, bbk.VERIFIED, {}) or {})
    obj = verified.get(analysis.session_id)
    if isinstance(obj, PushedObject):
        verified[analysis.session_id] = replace(obj, segment=sid)
        bb.set(bbk.VERIFIED, verified, overwrite=True)


def verify_push(bb: Board) -> str:
    """Trust the segment holding the object the push verified; note one that held more.

    The object's pixels after the push (its tracking session: verified by this push or an
    earlier one, ``/push/verified``) are compared with the new segmentation: the segment
    that holds most of them becomes confident ("pushed") when they cover at least half of it;
    when they cover less, the segment held more than the object and is marked for a split
    (``/push/split``).
    """
    analysis = _get(bb, bbk.PUSH_ANALYSIS)
    st = _state(bb)
    bb.set(bbk.SPLIT, None, overwrite=True)
    if not isinstance(analysis, PushTrackReply) or not analysis.verified:
        why = analysis.message if isinstance(analysis, PushTrackReply) else "no analysis"
        raise StepFailed(f"nothing verified: {why}")
    sid, share = _moved_segment(st, analysis)
    how = "moved as one object" if analysis.moved else "is the object an earlier push verified"
    if share >= 0.5:
        confident = dict(_get(bb, bbk.CONFIDENT, {}) or {})
        confident[sid] = "pushed"
        bb.set(bbk.CONFIDENT, confident, overwrite=True)
        _note_segment(bb, analysis, sid)
        return (
            f"{st.describe(sid)} {how} ({share:.0%} of it, {analysis.n_verified} points verified)"
        )
    bb.set(bbk.SPLIT, sid, overwrite=True)
    return f"only {share:.0%} of {st.describe(sid)} moved: it holds more than one object"


def nothing_to_split(bb: Board) -> tuple[bool, str]:
    """No segment was found to hold more than the moved object."""
    sid = _get(bb, bbk.SPLIT)
    return sid is None, "nothing to split" if sid is None else f"split segment {sid}"


def split_call(cfg: AppConfig) -> Call:
    """``perception/resegment`` split of ``/push/split``; the part that moved is trusted."""

    def request(bb: Board) -> ResegmentCommand:
        sid = _get(bb, bbk.SPLIT)
        if sid is None:
            raise StepFailed("no segment to split")
        return ResegmentCommand(ResegmentKind.SPLIT, _state(bb).scene_id, int(sid), 0, 2, None)

    def on_reply(bb: Board, reply: SegmentationMsg) -> str:
        st = _state(bb)
        msg = adopt(bb, SceneState.of(st.frame, reply, "split"))
        analysis = _get(bb, bbk.PUSH_ANALYSIS)
        if isinstance(analysis, PushTrackReply):
            new_sid, share = _moved_segment(_state(bb), analysis)
            confident = dict(_get(bb, bbk.CONFIDENT, {}) or {})
            confident[new_sid] = "pushed"
            bb.set(bbk.CONFIDENT, confident, overwrite=True)
            _note_segment(bb, analysis, new_sid)
            msg += f"; segment {new_sid} is the moved object ({share:.0%} moved)"
        bb.set(bbk.SPLIT, None, overwrite=True)
        return msg

    return Call(
        Node.PERCEPTION,
        "resegment",
        SegmentationMsg,
        request,
        on_reply,
        cfg.timeouts.segment_s,
        reads=(bbk.SPLIT, bbk.PUSH_ANALYSIS, bbk.VERIFIED, *SEG_WRITES),
        writes=(bbk.SPLIT, bbk.VERIFIED, *SEG_WRITES),
    )


def give_up(bb: Board) -> str:
    """Neither asking nor pushing resolved the target: leave it and try the next one — unless
    it was pushed this round and its tracking session has pushes left
    (``budget.pushes_per_segment``): then a later round pushes it again, from what this push
    taught (the session's push memory)."""
    sid = _get(bb, bbk.TARGET)
    events = list(_get(bb, bbk.PUSH_EVENTS, []) or [])
    obj = _pushed_object(bb)
    this_round = int(_get(bb, bbk.ROUND, 0) or 0)
    if (
        sid is not None
        and events
        and events[-1].get("round") == this_round
        and events[-1].get("status") == PushStatus.PUSHED.value
        and obj is not None
        and obj.pushes < _cfg(bb).budget.pushes_per_segment
    ):
        st = _state(bb)
        return f"{st.describe(int(sid))}: push {obj.pushes} did not settle it; it is pushed again"
    given = list(_get(bb, bbk.GIVEN_UP, []) or [])
    if sid is not None and sid not in given:
        given.append(int(sid))
    bb.set(bbk.GIVEN_UP, given, overwrite=True)
    st = _get(bb, bbk.SEGMENTATION)
    name = st.describe(int(sid)) if isinstance(st, SceneState) and sid else "the segment"
    return f"left {name} as it is"


def take_stock(bb: Board) -> str:
    """Decide whether the run is done → ``/loop/verdict`` ("" = go on); a ``stopped`` verdict
    (a push someone stopped) stands: nothing after it may turn the run back on."""
    stopped = str(bbk.get(bbk.VERDICT, "") or "")
    if stopped.startswith("stopped"):
        return stopped
    cfg = _cfg(bb)
    st = _get(bb, bbk.SEGMENTATION)
    verdict = ""
    elapsed = time.monotonic() - float(_get(bb, bbk.STARTED_S, time.monotonic()))
    pushes = int(_get(bb, bbk.PUSHES, 0) or 0)
    questions = int(_get(bb, bbk.QUESTIONS, 0) or 0)
    left = _uncertain(bb)
    can_still_ask = cfg.person and questions < cfg.budget.max_questions
    if isinstance(st, SceneState) and not st.segments:
        verdict = "nothing on the table"
    elif not [
        i
        for i, _ in (_get(bb, bbk.RANKING, []) or [])
        if i not in (_get(bb, bbk.CONFIDENT, {}) or {})
    ]:
        verdict = "every segment is confident"
    elif not left:
        verdict = "nothing left to try"
    elif pushes >= push_budget(bb) and not can_still_ask:
        verdict = f"budget spent: {pushes} pushes, {questions} questions"
    elif elapsed >= cfg.budget.max_seconds:
        verdict = f"out of time ({elapsed:.0f} s)"
    elif int(_get(bb, bbk.ROUND, 0) or 0) >= cfg.budget.max_rounds:
        verdict = f"{cfg.budget.max_rounds} rounds done"
    bb.set(bbk.VERDICT, verdict, overwrite=True)
    return verdict or f"{len(left)} uncertain segments left"


def done(bb: Board) -> tuple[bool, str]:
    """The verdict says stop, or the time budget is spent (checked every tick)."""
    v = str(_get(bb, bbk.VERDICT, "") or "")
    if v:
        return True, v
    cfg = _cfg(bb)
    elapsed = time.monotonic() - float(_get(bb, bbk.STARTED_S, time.monotonic()))
    if elapsed >= cfg.budget.max_seconds:
        return True, f"out of time ({elapsed:.0f} s)"
    return False, "going on"


def check_done(bb: Board) -> str:
    """:func:`done` as a step: fails (go on) when not done; records why it stopped."""
    ok, why = done(bb)
    if not ok:
        raise StepFailed(why)
    if not _get(bb, bbk.VERDICT):
        bb.set(bbk.VERDICT, why, overwrite=True)
    return why


def home_call(cfg: AppConfig) -> Call:
    """``arm/home`` of the arm that pushed: out of the camera's view."""

    def request(bb: Board) -> ArmRequest:
        out = _get(bb, bbk.PUSH_OUTCOME)
        arm = out.arm_id if isinstance(out, PushOutcome) and out.arm_id else "arm0"
        return ArmRequest(arm)

    def on_reply(bb: Board, out: MoveOutcome) -> str:
        if out.status is not MoveStatus.REACHED:
            raise StepFailed(f"arm/home: {out.status.value}: {out.reason}")
        return "the arm is home, out of view"

    return Call(
        Node.ARM,
        "home",
        MoveOutcome,
        request,
        on_reply,
        cfg.timeouts.push_s,
        reads=(bbk.PUSH_OUTCOME,),
    )
