"""The perception node: segment, rank, re-segment and the scene analysis on the bus.

:class:`PerceptionService` holds the pure handlers (message in, message out) and the scenes
it has segmented (their clouds are needed to re-segment; the latest ``max_scenes`` are
kept). :func:`run_perception_service` serves them on ``perception/segment``,
``perception/rank``, ``perception/resegment`` and ``perception/analyse`` of a
:class:`bus.node.NodeHandle`. Handlers raise :class:`bus.errors.IntersegError` subclasses for
bad requests, which the RPC layer turns into error replies.
"""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bus.errors import InputError
from bus.node import NodeHandle
from bus.perception_msgs import (
    AnalyseReply,
    AnalyseRequest,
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
from perception.types import Segmentation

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
    """

    def __init__(
        self,
        segment: Callable[..., Segmentation] | None = None,
        rank: RankFn | None = None,
        max_scenes: int = 8,
    ) -> None:
        self._segment = segment
        self._rank = rank
        self._scenes: OrderedDict[str, _Scene] = OrderedDict()
        self._counter = 0
        self._max = max_scenes
        self._lock = threading.RLock()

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
        """``perception/segment``: segment a frame, remember it as a new scene."""
        if self._segment is None:
            from perception.segment import segment_frame

            self._segment = segment_frame
        seg = self._segment(req.frame)
        with self._lock:
            self._counter += 1
            scene_id = f"scene-{self._counter}"
            self._scenes[scene_id] = _Scene(seg, req.frame.frame_id)
            while len(self._scenes) > self._max:
                self._scenes.popitem(last=False)
            return self._reply(scene_id, self._scenes[scene_id], rank=req.rank)

    def rank(self, req: RankRequest) -> RankReply:
        """``perception/rank``: the scene's segments, most doubtful first."""
        with self._lock:
            scene_id, scene = self._scene(req.scene_id)
            ranking = self._ranking(scene)
        return RankReply(scene_id, [i for i, _ in ranking], [p for _, p in ranking])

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


def push_analyse(req: PushTrackRequest) -> PushTrackReply:
    """``perception/push_analyse``: what the push between the two frames moved."""
    from perception.push.tracker import analyse_push

    if req.before.shape != req.after.shape:
        raise InputError(f"before {req.before.shape} and after {req.after.shape} frames differ")
    analysis = analyse_push(
        req.before, req.after, target_mask=req.target_mask, push_vector=req.push_vector_world
    )
    h, w = req.after.shape
    mask = analysis.segment_mask
    moved = (
        np.zeros((h, w), np.uint8)
        if mask is None
        else np.asarray(mask, bool).reshape(h, w).astype(np.uint8)
    )
    accepted = analysis.accepted
    motion = max((o.motion_m for o in accepted), default=0.0)
    return PushTrackReply(
        changed=bool(analysis.changed),
        message=analysis.message,
        moved_mask=moved,
        n_objects=len(analysis.objects),
        accepted=len(accepted),
        motion_m=float(motion),
        seconds=float(analysis.seconds),
    )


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
        node.serve("push_analyse", push_analyse, PushTrackRequest),
    ]
