"""The perception node: segment, rank, re-segment, the scene analysis and push tracking on the bus.

:class:`PerceptionService` holds the pure handlers (message in, message out), the scenes it
has segmented (their clouds are needed to re-segment; the latest ``max_scenes`` are kept),
the push tracking sessions (one :class:`~perception.push.session.PushSession` per pushed
object; the latest ``max_push_sessions`` are kept) and the descriptors learned of pushed
objects. :func:`run_perception_service` serves them on ``perception/segment``,
``perception/rank``, ``perception/resegment``, ``perception/analyse`` and
``perception/push_track`` of a :class:`bus.node.NodeHandle`. Handlers raise
:class:`bus.errors.IntersegError` subclasses for bad requests, which the RPC layer turns into
error replies.

Over 500 lines because the handlers share the service's state (the scenes, the push sessions,
their locks and the follows of verified objects across re-segmentations); the algorithms are
in the modules they call.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from bus.errors import InputError
from bus.messages import RgbdFrame
from bus.node import NodeHandle
from bus.perception_msgs import (
    AnalyseReply,
    AnalyseRequest,
    LearnedObjectInfo,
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
from bus.rpc import Server
from perception.analysis import SceneAnalysis, guess_relation
from perception.comoving import JoinRecord, MotionEvidence, join_hypotheses
from perception.push.descriptor import ObjectModel
from perception.push.session import (
    PushSession,
    PushStep,
    PushTrackingConfig,
    disturbed_words,
    subsample,
    subsample_mask,
    upsample_mask,
)
from perception.push.tracking.relocalisation import AfterView, after_view
from perception.types import Segmentation

if TYPE_CHECKING:
    from perception.known_objects import MergeBook
    from perception.segment import SegmentConfig

log = logging.getLogger(__name__)

RankFn = Callable[[Segmentation], list[tuple[int, float]]]


def to_message(
    seg: Segmentation,
    scene_id: str,
    uncertainty: dict[int, float] | None = None,
    frame_id: str = "",
) -> SegmentationMsg:
    """A :class:`SegmentationMsg` of a segmentation (label image on the input grid)."""
    unc = uncertainty or {}
    infos = [
        SegmentInfo(
            id=int(s.id),
            color=s.color,
            centroid_world=np.asarray(s.centroid_world, dtype=np.float64),
            box_center=np.asarray(s.box_center, dtype=np.float64),
            box_R=np.asarray(s.box_R, dtype=np.float64),
            box_extent=np.asarray(s.box_extent, dtype=np.float64),
            volume_m3=float(s.volume_m3),
            place=list(s.place),
            n_points=int(s.n_points),
            uncertainty=float(unc.get(s.id, -1.0)),
        )
        for s in seg.segments
    ]
    return SegmentationMsg(
        scene_id=scene_id,
        labels=seg.label_image().astype(np.uint16),
        segments=infos,
        view_dir_world=np.asarray(seg.view_dir_world, dtype=np.float64),
        plane=np.asarray(seg.cloud.plane, dtype=np.float64),
        frame_id=frame_id,
    )


@dataclass
class _Tracking:
    """A push tracking session and the full-resolution grid of its frames."""

    session: PushSession
    shape: tuple[int, int]
    lock: threading.Lock = field(default_factory=threading.Lock)
    joins: JoinRecord = field(default_factory=JoinRecord)
    #: the last full-resolution frame the session saw the scene in (begin, after, follow)
    seen: RgbdFrame | None = None


class _SharedFrame:
    """A frame subsampled for the push tracking and organised with its colour tree, built
    when first asked for and then shared by every follow of one segmentation request."""

    def __init__(self, frame: RgbdFrame, config: PushTrackingConfig) -> None:
        self._frame = frame
        self._config = config
        self._built: tuple[RgbdFrame, AfterView] | None = None

    def get(self) -> tuple[RgbdFrame, AfterView]:
        if self._built is None:
            sub = subsample(self._frame, self._config.pixel_stride)
            self._built = (sub, after_view(sub, self._config.tracker.icp.colour_weight_m))
        return self._built


@dataclass
class _Scene:
    seg: Segmentation
    frame_id: str
    analysis: SceneAnalysis | None = None
    ranking: list[tuple[int, float]] | None = None


class PerceptionService:
    """The handlers of the perception node.

    Args:
        segment: frame → segmentation (default :func:`perception.segment.segment_frame`).
        rank: segmentation → ranking (default: the shipped ranker, loaded on first use).
        max_scenes: scenes kept for later requests.
        push: how pushed objects are tracked, verified and learned.
        segment_config: how the default ``segment`` segments, and the smallest segment kept
            when known objects are imposed on it.
        max_push_sessions: push tracking sessions kept open; a new one ends the oldest (32:
            above a run's push cap, so no verified object of a run loses its session).
        max_learned: descriptors of pushed objects kept; a new one drops the oldest.
    """

    def __init__(
        self,
        segment: Callable[..., Segmentation] | None = None,
        rank: RankFn | None = None,
        max_scenes: int = 8,
        push: PushTrackingConfig | None = None,
        segment_config: SegmentConfig | None = None,
        max_push_sessions: int = 32,
        max_learned: int = 32,
    ) -> None:
        self._segment = segment
        self._rank = rank
        self._scenes: OrderedDict[str, _Scene] = OrderedDict()
        self._counter = 0
        self._max = max_scenes
        self._lock = threading.RLock()
        self.push_config = push or PushTrackingConfig()
        if segment_config is None:
            from perception.segment import SegmentConfig

            segment_config = SegmentConfig()
        self.segment_config = segment_config
        self._tracking: OrderedDict[str, _Tracking] = OrderedDict()
        self._learned: OrderedDict[str, tuple[ObjectModel, LearnedObjectInfo]] = OrderedDict()
        self._push_counter = 0
        self._merges: MergeBook | None = None  # built on first use (imports scipy)
        self._merge_seen: dict[str, MotionEvidence] = {}
        self._max_push = max(1, max_push_sessions)
        self._max_learned = max(1, max_learned)

    # ------------------------------------------------------------------ helpers

    def _rank_fn(self) -> RankFn:
        if self._rank is None:
            from perception.ranker import load_default

            self._rank = load_default().rank
        return self._rank

    def _scene(self, scene_id: str) -> tuple[str, _Scene]:
        if not self._scenes:
            raise InputError("no scene has been segmented yet: call perception/segment first")
        if not scene_id:
            scene_id = next(reversed(self._scenes))
        if scene_id not in self._scenes:
            raise InputError(f"unknown scene_id {scene_id!r}; known: {list(self._scenes)}")
        return scene_id, self._scenes[scene_id]

    def _ranking(self, scene: _Scene) -> list[tuple[int, float]]:
        if scene.ranking is None:
            scene.ranking = self._rank_fn()(scene.seg) if scene.seg.n_segments else []
        return scene.ranking

    def _reply(self, scene_id: str, scene: _Scene, rank: bool = True) -> SegmentationMsg:
        unc = dict(self._ranking(scene)) if rank else None
        return to_message(scene.seg, scene_id, unc, scene.frame_id)

    def _replace(self, scene: _Scene, seg: Segmentation) -> None:
        scene.seg = seg
        scene.ranking = None

    # ------------------------------------------------------------------ handlers

    def segment(self, req: SegmentRequest) -> SegmentationMsg:
        """``perception/segment``: segment a frame, remember it as a new scene; the known
        objects and the followed sessions' objects found in the frame are segments of their
        own."""
        if self._segment is None:
            from perception.segment import segment_frame

            self._segment = functools.partial(segment_frame, cfg=self.segment_config)
        seg = self._segment(req.frame)
        known = [m > 0 for m in req.known_masks] if req.known_masks is not None else []
        sessions = list(req.known_sessions) or [""] * len(known)
        shared = _SharedFrame(req.frame, self.push_config)
        followed = [
            (sid, m)
            for sid in req.follow_sessions
            if (m := self._follow(sid, req.frame, shared)) is not None
        ]
        known += [m for _, m in followed]
        sessions += [sid for sid, _ in followed]
        joined: list[str] = []
        merged: dict[str, str] = {}
        extended: list[str] = []
        if known:
            from perception.segment import impose_known, join_moved

            motions = [self._motion(sid) for sid in sessions]
            n_min = self.segment_config.min_segment_points
            seg = impose_known(seg, known, n_min, motions=motions)
            with self._lock:
                records = [t.joins if (t := self._tracking.get(i)) else None for i in sessions]
            pairs = zip(records, motions, strict=True)
            fresh = [ev if r and ev and r.may_join(ev) else None for r, ev in pairs]
            seg, took = join_moved(seg, known, fresh, n_min)
            pts = [seg.cloud.points_world[m.ravel()[seg.cloud.pixel_index]] for m in known]
            joined = [sessions[k] for k in join_hypotheses(records, motions, pts, took)]
            seg, merged, doubtful = self._merge_known(seg, known, sessions, motions)
            joined += [s for s in doubtful if s not in joined]
            seg, extended = self._extend_known(
                seg, known, sessions[: len(sessions) - len(followed)], req
            )
            seg, absorbed = self._absorb_known(seg, known, sessions, motions, req.frame)
            extended += [s for s in absorbed if s not in extended]
        with self._lock:
            self._counter += 1
            scene_id = f"scene-{self._counter}"
            self._scenes[scene_id] = _Scene(seg, req.frame.frame_id)
            while len(self._scenes) > self._max:
                self._scenes.popitem(last=False)
            reply = self._reply(scene_id, self._scenes[scene_id], rank=req.rank)
        if followed:
            reply.followed_sessions = [sid for sid, _ in followed]
            reply.followed_masks = np.stack([m for _, m in followed]).astype(np.uint8)
        reply.joined_sessions = joined
        reply.merged_sessions = merged
        reply.extended_sessions = extended
        return reply

    def _merge_known(
        self,
        seg: Segmentation,
        known: list[np.ndarray],
        sessions: list[str],
        motions: list[MotionEvidence | None],
    ) -> tuple[Segmentation, dict[str, str], list[str]]:
        """Known objects that moved as one made one segment (:mod:`perception.known_objects`):
        the segmentation, each merged session → the first of its object, and the sessions of
        merges not confirmed by a second push direction. Only a motion not yet noted here
        (the push that made it was just analysed) is evidence."""
        from perception.known_objects import MergeBook, merge_known, moved_with

        with self._lock:
            book = self._merges = self._merges or MergeBook()
            fresh = [
                ev if ev is not None and sid and self._merge_seen.get(sid) is not ev else None
                for sid, ev in zip(sessions, motions, strict=True)
            ]
            for sid, ev in zip(sessions, fresh, strict=True):
                if ev is not None:
                    self._merge_seen[sid] = ev
        seen = moved_with(seg, known, fresh)
        with self._lock:
            for p in seen:
                book.note(sessions[p.mover], sessions[p.other], p.said, p.direction)
            groups = book.groups(sessions)
            doubtful = [
                sessions[i]
                for g in groups
                if not book.group_confirmed([sessions[i] for i in g])
                for i in g
            ]
        merged = {sessions[i]: sessions[g[0]] for g in groups for i in g}
        if groups:
            log.info("known objects moved as one: %s", merged)
        n_min = self.segment_config.min_segment_points
        return merge_known(seg, known, groups, n_min), merged, doubtful

    def _extend_known(
        self, seg: Segmentation, known: list[np.ndarray], sessions: list[str], req: SegmentRequest
    ) -> tuple[Segmentation, list[str]]:
        """Each known object (``sessions``: theirs, the first of ``known``) extended over the
        segments newly seen of it since its session last saw the scene
        (:func:`perception.known_objects.extend_known`); and the sessions so extended."""
        from perception.known_objects import extend_known, uncovered_pixels

        frame = req.frame
        uncovered: list[np.ndarray | None] = []
        for sid in sessions:
            with self._lock:
                tracking = self._tracking.get(sid)
            seen = None if tracking is None else tracking.seen
            same = seen is not None and seen.shape == frame.shape
            if (
                seen is None
                or not same
                or not np.allclose(seen.T_world_cam, frame.T_world_cam, atol=1e-4)
            ):
                uncovered.append(None)
                continue
            uncovered.append(uncovered_pixels(frame.depth, seen.depth))
        n_min = self.segment_config.min_segment_points
        seg, extended = extend_known(seg, known, uncovered, n_min)
        return seg, [sessions[k] for k in extended]

    def _absorb_known(
        self,
        seg: Segmentation,
        known: list[np.ndarray],
        sessions: list[str],
        motions: list[MotionEvidence | None],
        frame: RgbdFrame,
    ) -> tuple[Segmentation, list[str]]:
        """Each verified object (a known mask whose session a push verified) joined by the
        segments lying on it (:func:`perception.known_objects.absorb_on_footprint`; its points
        are its mask's and those its session follows that the frame does not see through); and
        the sessions whose object took one. A known mask without a verified session has no
        evidence of where the object ends, and takes nothing."""
        from perception.known_objects import absorb_on_footprint, not_seen_through

        ks: list[int] = []
        extra: list[np.ndarray | None] = []
        for k, sid in enumerate(sessions):
            with self._lock:
                tracking = self._tracking.get(sid) if sid else None
            if tracking is None or not tracking.session.verified:
                continue
            ks.append(k)
            pts = tracking.session.target_points
            extra.append(
                None
                if pts is None
                else not_seen_through(pts, frame.depth, frame.K, frame.T_world_cam)
            )
        if not ks:
            return seg, []
        n_min = self.segment_config.min_segment_points
        seg, absorbed = absorb_on_footprint(
            seg, [known[k] for k in ks], [motions[k] for k in ks], n_min, extra
        )
        took = [sessions[ks[j]] for j in absorbed]
        if took:
            log.info("segments on known objects joined them: %s", took)
        return seg, took

    def _motion(self, sid: str) -> MotionEvidence | None:
        """The last accepted motion of session ``sid``'s object and the scene before it (None:
        no such session, or no motion accepted yet)."""
        with self._lock:
            tracking = self._tracking.get(sid)
        return None if tracking is None else tracking.session.motion

    def _follow(
        self, sid: str, frame: RgbdFrame, shared: _SharedFrame | None = None
    ) -> np.ndarray | None:
        """(H, W) bool pixels of the verified object of session ``sid`` in ``frame``, looked
        for as the session looks after a push (its last frame against this one; the hand did
        not push it); None when the session is unknown, not verified or does not find it.
        ``shared``: the frame subsampled and organised once for every follow of a request."""
        with self._lock:
            tracking = self._tracking.get(sid)
        if tracking is None or frame.shape != tracking.shape or not tracking.session.verified:
            return None
        shared = shared or _SharedFrame(frame, self.push_config)
        sub, view = shared.get()
        with tracking.lock:
            step = tracking.session.after_push(sub, None, pushed=False, counted=False, view=view)
            tracking.seen = frame
        if not step.verified or not step.mask.any():
            return None
        stride = self.push_config.pixel_stride
        return np.asarray(upsample_mask(step.mask, stride, tracking.shape), dtype=bool)

    def rank(self, req: RankRequest) -> RankReply:
        """``perception/rank``: the scene's segments, most doubtful first, and whether the
        ranker's calibration was shown (a ranking function that is a :class:`Ranker`'s
        ``rank``, with its recorded held-out figures; any other function: not shown)."""
        from perception.ranker import Ranker

        with self._lock:
            scene_id, scene = self._scene(req.scene_id)
            ranking = self._ranking(scene)
            ranker = getattr(self._rank_fn(), "__self__", None)
        shown = isinstance(ranker, Ranker) and ranker.calibration_shown()
        return RankReply(scene_id, [i for i, _ in ranking], [p for _, p in ranking], shown)

    def resegment(self, cmd: ResegmentCommand) -> SegmentationMsg:
        """``perception/resegment``: split, merge or add, then the new segmentation."""
        from perception import resegment as rs

        with self._lock:
            scene_id, scene = self._scene(cmd.scene_id)
            seg = scene.seg
            ids = {s.id for s in seg.segments}
            if cmd.kind == ResegmentKind.SPLIT:
                if cmd.segment_id not in ids:
                    raise InputError(f"split: no segment {cmd.segment_id} in {scene_id}")
                if cmd.nobjects < 2:
                    raise InputError(f"split: nobjects must be ≥ 2, got {cmd.nobjects}")
                rel = cmd.relation or guess_relation(seg, cmd.segment_id)
                new = rs.split_segment(seg, cmd.segment_id, cmd.nobjects, rel)
            elif cmd.kind == ResegmentKind.MERGE:
                if cmd.segment_id not in ids or cmd.other_id not in ids:
                    raise InputError(
                        f"merge: segments {cmd.segment_id} and {cmd.other_id} must both exist "
                        f"in {scene_id} (ids {sorted(ids)})"
                    )
                if cmd.segment_id == cmd.other_id:
                    raise InputError(f"merge: a segment cannot merge with itself ({cmd.other_id})")
                new = rs.merge_segments(seg, cmd.segment_id, cmd.other_id)
            else:
                if cmd.nobjects < 1:
                    raise InputError(f"add: nobjects must be ≥ 1, got {cmd.nobjects}")
                new = rs.add_object(seg, cmd.nobjects)
            self._replace(scene, new)
            if scene.analysis is not None:
                scene.analysis = None  # the dialog's model is stale now
            return self._reply(scene_id, scene)

    def analyse(self, req: AnalyseRequest) -> AnalyseReply:
        """``perception/analyse``: one dialog turn (act None = start about the scene)."""
        with self._lock:
            scene_id, scene = self._scene(req.scene_id)
            if req.act is None or scene.analysis is None:
                scene.analysis = SceneAnalysis(scene.seg, self._rank_fn())
                acts = scene.analysis.start()
                if req.act is not None:
                    acts = scene.analysis.handle(req.act)
            else:
                acts = scene.analysis.handle(req.act)
            if scene.analysis.seg is not scene.seg:
                self._replace(scene, scene.analysis.seg)
            return AnalyseReply(acts, self._reply(scene_id, scene), scene.analysis.done)

    # ------------------------------------------------------------------ push tracking

    def push_track(self, req: PushTrackRequest) -> PushTrackReply:
        """``perception/push_track``: begin a session, analyse a push, or end it.

        Raises:
            InputError: a request without the frame its phase needs, an unknown session id,
                a frame or mask that does not fit the session, an unusable frame.
        """
        t0 = time.perf_counter()
        if req.phase is PushTrackPhase.BEGIN:
            return self._begin(req, t0)
        with self._lock:
            tracking = self._tracking.get(req.session_id)
            if tracking is None:
                raise InputError(
                    f"push_track {req.phase.value}: unknown session_id {req.session_id!r}; "
                    f"open: {list(self._tracking)}"
                )
        with tracking.lock:
            if req.phase is PushTrackPhase.END:
                return self._end(req.session_id, tracking, "session ended", t0)
            if req.frame is None:
                raise InputError("push_track after: needs the frame after the push")
            if req.frame.shape != tracking.shape:
                raise InputError(
                    f"push_track after: the frame {req.frame.shape} is not the size of the "
                    f"session's frames {tracking.shape}"
                )
            stride = self.push_config.pixel_stride
            step = tracking.session.after_push(
                subsample(req.frame, stride), req.push_vector_world, req.pushed
            )
            tracking.seen = req.frame
            said = step.analysis.message + disturbed_words(step.disturbed)
            if req.end:
                return self._end(req.session_id, tracking, said, t0, step)
            return self._track_reply(req, tracking, said, t0, step)

    def learned_objects(self) -> dict[str, ObjectModel]:
        """The descriptors learned of pushed objects, by object id, oldest first."""
        with self._lock:
            return {k: model for k, (model, _) in self._learned.items()}

    def _begin(self, req: PushTrackRequest, t0: float) -> PushTrackReply:
        if req.session_id:
            raise InputError(
                f"push_track begin starts a new session: no session_id, got {req.session_id!r}"
            )
        if req.frame is None:
            raise InputError("push_track begin: needs the frame before the push")
        stride = self.push_config.pixel_stride
        mask = None
        if req.target_mask is not None:
            if req.target_mask.shape != req.frame.shape:
                raise InputError(
                    f"push_track begin: target mask {req.target_mask.shape} does not fit the "
                    f"frame {req.frame.shape}"
                )
            mask = subsample_mask(req.target_mask, stride).astype(bool)
        session = PushSession(subsample(req.frame, stride), mask, self.push_config)
        tracking = _Tracking(session, req.frame.shape, seen=req.frame)
        with self._lock:
            self._push_counter += 1
            sid = f"push-{self._push_counter}"
            self._tracking[sid] = tracking
            while len(self._tracking) > self._max_push:
                old, dropped = self._tracking.popitem(last=False)
                self._keep_learned(old, dropped.session)
        n = len(session.hypotheses)
        found = (
            "a hypothesis stands for the target"
            if session.target is not None
            else (
                "no hypothesis stands for the target"
                if req.target_mask is not None
                else "no target"
            )
        )
        return self._track_reply(
            PushTrackRequest(PushTrackPhase.BEGIN, sid), tracking, f"{n} hypotheses; {found}", t0
        )

    def _keep_learned(self, sid: str, session: PushSession) -> LearnedObjectInfo | None:
        """Keep a closing session's descriptor (if it learned one) for recognition."""
        model = session.model
        if model is None:
            return None
        info = LearnedObjectInfo(
            sid,
            len(model.points_world),
            (int(model.window_px[0]), int(model.window_px[1])),
            session.pushes,
        )
        with self._lock:
            self._learned[sid] = (model, info)
            while len(self._learned) > self._max_learned:
                self._learned.popitem(last=False)
        return info

    def _end(
        self,
        sid: str,
        tracking: _Tracking,
        message: str,
        t0: float,
        step: PushStep | None = None,
    ) -> PushTrackReply:
        with self._lock:
            self._tracking.pop(sid, None)
        info = self._keep_learned(sid, tracking.session)
        req = PushTrackRequest(PushTrackPhase.AFTER if step else PushTrackPhase.END, sid)
        learned = f"; descriptor of {info.n_points} points kept" if info else "; nothing learned"
        reply = self._track_reply(req, tracking, message + learned, t0, step)
        reply.ended = True
        reply.descriptor = info
        return reply

    def _track_reply(
        self,
        req: PushTrackRequest,
        tracking: _Tracking,
        message: str,
        t0: float,
        step: PushStep | None = None,
    ) -> PushTrackReply:
        session = tracking.session
        stride = self.push_config.pixel_stride
        mask = upsample_mask(session.target_mask, stride, tracking.shape).astype(np.uint8)
        points = session.target_points
        reply = PushTrackReply(
            session_id=req.session_id,
            phase=req.phase,
            message=message,
            mask=mask,
            points_world=np.zeros((0, 3)) if points is None else np.asarray(points, np.float64),
            verified=session.verified,
            pushes=session.pushes,
            n_hypotheses=len(session.hypotheses),
            learned=session.model is not None,
            seconds=time.perf_counter() - t0,
        )
        if step is not None:
            a = step.analysis
            reply.changed = bool(a.changed)
            reply.moved = step.moved
            reply.motion_m = step.motion_m
            reply.n_verified = step.n_verified
            reply.points_world = np.asarray(step.points_world, np.float64)
            reply.n_hypotheses = len(a.outcomes)
            reply.n_objects = len(a.objects)
            reply.accepted = len(a.accepted)
        elif session.tracker.tracked:
            reply.n_verified = session.tracker.tracked[0].n_confirmed
        return reply


def run_perception_service(
    node: NodeHandle, service: PerceptionService | None = None
) -> list[Server]:
    """Serve the perception handlers on ``node`` (a ``NodeHandle`` of ``Node.PERCEPTION``).

    Returns:
        The servers (closed with the node handle, or one by one).
    """
    svc = service or PerceptionService()
    return [
        node.serve("segment", svc.segment, SegmentRequest),
        node.serve("rank", svc.rank, RankRequest),
        node.serve("resegment", svc.resegment, ResegmentCommand),
        node.serve("analyse", svc.analyse, AnalyseRequest),
        node.serve("push_track", svc.push_track, PushTrackRequest),
    ]
