"""Fake services for the behaviour tests: tiny, scripted, served over zenoh loopback."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Status

from behaviours.leaves import BusContext
from bus.keys import Node
from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus
from bus.messages import (
    Ack,
    ArmRequest,
    CaptureRequest,
    MoveOutcome,
    MoveStatus,
    RgbdFrame,
    Wrench,
)
from bus.node import NodeHandle
from bus.perception_msgs import (
    PushTrackPhase,
    PushTrackReply,
    PushTrackRequest,
    RankReply,
    RankRequest,
    ResegmentCommand,
    SegmentationMsg,
    SegmentInfo,
    SegmentRequest,
)
from hw.fakes import synthetic_frame


def box_mask(r0: int, r1: int, c0: int, c1: int, shape: tuple[int, int] = (48, 64)) -> np.ndarray:
    """A boolean image of ``shape`` true on rows ``r0:r1`` and columns ``c0:c1``."""
    m = np.zeros(shape, bool)
    m[r0:r1, c0:c1] = True
    return m


def seg_msg(labels: np.ndarray, scene_id: str) -> SegmentationMsg:
    """A SegmentationMsg of a label image (ids made contiguous)."""
    out = np.zeros(labels.shape, np.uint16)
    infos = []
    for new, old in enumerate([int(i) for i in np.unique(labels) if i > 0], start=1):
        out[labels == old] = new
        infos.append(
            SegmentInfo(
                new,
                ["red", "blue", "green"][(new - 1) % 3],
                np.zeros(3),
                np.zeros(3),
                np.eye(3),
                np.full(3, 0.05),
                1e-4,
                ["middle"],
                int(np.count_nonzero(labels == old)),
            )
        )
    return SegmentationMsg(scene_id, out, infos)


@dataclass
class FakeWorld:
    """Scripted perception, manipulation and tracker.

    Attributes:
        p_wrong: per-call list of the ranking's probabilities (segment 1, segment 2, …); the
            last entry repeats.
        segment_delay_s: how long ``perception/segment`` takes.
        merged_scenes: the first this many segmentations put both boxes into one segment.
    """

    p_wrong: list[list[float]] = field(default_factory=lambda: [[0.9, 0.2], [0.1, 0.1]])
    segment_delay_s: float = 0.0
    merged_scenes: int = 0
    _n: dict[str, int] = field(default_factory=dict)
    calls: dict[str, int] = field(default_factory=dict)
    pushes: list[PushRequest] = field(default_factory=list)
    tracks: list[PushTrackRequest] = field(default_factory=list)
    _box_of: dict[str, int] = field(default_factory=dict)
    stops: int = 0
    _scenes: int = 0
    _ranks: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def _count(self, name: str) -> None:
        with self._lock:
            self.calls[name] = self.calls.get(name, 0) + 1

    def capture(self, req: CaptureRequest) -> RgbdFrame:
        self._count("capture")
        return synthetic_frame(stamp_s=time.time())

    def stop(self, req: ArmRequest) -> Ack:
        self._count("stop")
        self.stops += 1
        return Ack(True, "stopped")

    def resume(self, req: ArmRequest) -> Ack:
        self._count("resume")
        return Ack(True, "resumed")

    def home(self, req: ArmRequest) -> MoveOutcome:
        self._count("home")
        return MoveOutcome(MoveStatus.REACHED)

    def segment(self, req: SegmentRequest) -> SegmentationMsg:
        self._count("segment")
        time.sleep(self.segment_delay_s)
        self._scenes += 1
        labels = req.frame.labels
        assert labels is not None
        if self._scenes <= self.merged_scenes:
            labels = np.where(labels > 0, 1, 0).astype(np.int32)
        msg = seg_msg(labels, f"scene-{self._scenes}")
        self._n[msg.scene_id] = msg.n_segments
        return msg

    def rank(self, req: RankRequest) -> RankReply:
        self._count("rank")
        probs = self.p_wrong[min(self._ranks, len(self.p_wrong) - 1)]
        self._ranks += 1
        sid = req.scene_id or f"scene-{self._scenes}"
        n = self._n.get(sid, 2)
        pairs = sorted(zip(range(1, n + 1), probs[:n], strict=False), key=lambda t: -t[1])
        return RankReply(sid, [i for i, _ in pairs], [p for _, p in pairs])

    def resegment(self, cmd: ResegmentCommand) -> SegmentationMsg:
        self._count("resegment")
        msg = seg_msg(synthetic_frame().labels, cmd.scene_id)  # type: ignore[arg-type]
        self._n[cmd.scene_id] = msg.n_segments
        return msg

    def push(self, req: PushRequest) -> PushOutcome:
        self._count("push")
        self.pushes.append(req)
        return PushOutcome(
            PushStatus.PUSHED, "", np.array([0.0, 0.1, 0.0]), np.zeros(3), "arm0", "retreat"
        )

    def track(self, req: PushTrackRequest) -> PushTrackReply:
        """``push_track``: a session begun on the target; after a push, the box the session
        began on moved and is verified (box 1 when the target held no box)."""
        self._count("track" if req.phase is PushTrackPhase.AFTER else f"track_{req.phase.value}")
        self.tracks.append(req)
        if req.phase is PushTrackPhase.BEGIN:
            assert req.frame is not None and req.target_mask is not None
            sid = f"push-{self.calls['track_begin']}"
            on = req.frame.labels[req.target_mask > 0] if req.frame.labels is not None else []
            on = [int(v) for v in on if v > 0]
            self._box_of[sid] = min(on) if on else 1  # of several boxes, box 1 moves
            pts = np.tile([[0.5, 0.0, 0.65]], (20, 1)) + 0.001 * np.arange(20)[:, None]
            return PushTrackReply(sid, req.phase, "2 hypotheses", req.target_mask, pts)
        assert req.frame is not None and req.frame.labels is not None
        moved = (req.frame.labels == self._box_of.get(req.session_id, 1)).astype(np.uint8)
        return PushTrackReply(
            req.session_id, req.phase, "1 object moved", moved, np.zeros((30, 3)), True, True,
            True, 0.1, 30, 1, 3, 1, 1, ended=req.end,
        )  # fmt: skip


@contextmanager
def serve_world(
    session: Any, world: FakeWorld, with_tracker: bool = True, with_perception: bool = True
) -> Iterator[dict[str, NodeHandle]]:
    """Serve the fake world's services on ``session``; yields the node handles by node."""
    with ExitStack() as stack:
        nodes: dict[str, NodeHandle] = {}
        head = stack.enter_context(NodeHandle(session, Node.HEAD))
        head.serve("capture", world.capture, CaptureRequest)
        arm = stack.enter_context(NodeHandle(session, Node.ARM))
        arm.serve("stop", world.stop, ArmRequest)
        arm.serve("resume", world.resume, ArmRequest)
        arm.serve("home", world.home, ArmRequest)
        if with_perception:
            perc = stack.enter_context(NodeHandle(session, Node.PERCEPTION))
            perc.serve("segment", world.segment, SegmentRequest)
            perc.serve("rank", world.rank, RankRequest)
            perc.serve("resegment", world.resegment, ResegmentCommand)
            nodes["perception"] = perc
        man = stack.enter_context(NodeHandle(session, Node.MANIPULATION))
        man.serve("push", world.push, PushRequest)
        nodes.update(head=head, arm=arm, manipulation=man)
        if with_tracker and with_perception:
            nodes["perception"].serve("push_track", world.track, PushTrackRequest)
        ft = stack.enter_context(NodeHandle(session, Node.FT))
        nodes["ft"] = ft
        ft.publisher("wrench")
        time.sleep(0.3)
        yield nodes


def publish_wrench(node: NodeHandle, force_N: float) -> None:
    """Publish one wrench of |force| ``force_N`` on ``ft/wrench``."""
    node.publisher("wrench").put(Wrench(np.array([0.0, 0.0, force_N]), np.zeros(3), time.time()))


def bus_context(session: Any) -> BusContext:
    """A bus context with a liveliness watch."""
    return BusContext.open(session, "twin")


def tick_until_done(
    behaviour: py_trees.behaviour.Behaviour, limit_s: float = 10.0, period_s: float = 0.01
) -> list[Status]:
    """Tick ``behaviour`` until it leaves RUNNING (or ``limit_s``); the statuses seen."""
    seen: list[Status] = []
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        behaviour.tick_once()
        seen.append(behaviour.status)
        if behaviour.status in (Status.SUCCESS, Status.FAILURE):
            break
        time.sleep(period_s)
    return seen


def run_board(cfg: Any = None, **values: object) -> py_trees.blackboard.Client:
    """A blackboard client that may write every key, with ``cfg`` (default: ``AppConfig()``)
    and a started run, and the given keys (by their ``behaviours.blackboard`` names) set."""
    from behaviours import blackboard as bbk
    from behaviours import steps
    from behaviours.config import AppConfig

    bb = py_trees.blackboard.Client(name="test")
    for k in bbk.ALL_KEYS:
        bb.register_key(k, access=py_trees.common.Access.WRITE)
    bb.set(bbk.CONFIG, AppConfig() if cfg is None else cfg)
    steps.start_run(bb)
    for k, v in values.items():
        bb.set(getattr(bbk, k), v, overwrite=True)
    return bb
