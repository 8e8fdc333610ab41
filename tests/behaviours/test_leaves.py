"""The generic service leaf against fake servers over zenoh loopback."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import py_trees
import pytest
import zenoh
from bh_fakes import bus_context, run_board, tick_until_done
from py_trees.common import Status

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
from behaviours.leaves import BusContext, Call, ServiceCall, StepFailed
from behaviours.steps import capture_call
from bus.keys import Node, key
from bus.messages import CaptureRequest, RgbdFrame
from bus.node import NodeHandle
from hw.fakes import synthetic_frame

_CONTEXTS: list[BusContext] = []


@pytest.fixture(autouse=True)
def _clean_blackboard() -> Iterator[None]:
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()
    while _CONTEXTS:
        _CONTEXTS.pop().close()


def _bus(session: zenoh.Session) -> BusContext:
    ctx = bus_context(session)
    _CONTEXTS.append(ctx)
    return ctx


def _capture_leaf(
    session: zenoh.Session, timeout_s: float = 3.0, wait_s: float = 5.0, on_reply=None
) -> ServiceCall:  # type: ignore[no-untyped-def]
    call = capture_call(AppConfig())
    call = Call(
        call.node,
        call.name,
        call.reply_type,
        call.request,
        on_reply or call.on_reply,
        timeout_s,
        call.reads,
        call.writes,
    )
    leaf = ServiceCall("Look", call, service_wait_s=wait_s)
    leaf.setup(bus=_bus(session))
    return leaf


def _slow_head(session: zenoh.Session, delay_s: float, served: list[float]) -> NodeHandle:
    node = NodeHandle(session, Node.HEAD)

    def capture(req: CaptureRequest) -> RgbdFrame:
        time.sleep(delay_s)
        served.append(time.monotonic())
        return synthetic_frame()

    node.serve("capture", capture, CaptureRequest)
    time.sleep(0.3)
    return node


def test_request_in_initialise_poll_in_update_reply_on_blackboard(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    served: list[float] = []
    with _slow_head(a, 0.3, served):
        leaf = _capture_leaf(b)
        seen = tick_until_done(leaf)
    assert seen[0] == Status.RUNNING  # the tick did not wait for the reply
    assert seen[-1] == Status.SUCCESS, leaf.feedback_message
    assert "frame 64×48" in leaf.feedback_message
    frame = bbk.get(bbk.FRAME)
    assert isinstance(frame, RgbdFrame) and frame.shape == (48, 64)


def test_timeout_fails_with_the_service_named(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    with _slow_head(a, 1.5, []):
        leaf = _capture_leaf(b, timeout_s=0.3)
        seen = tick_until_done(leaf)
    assert seen[-1] == Status.FAILURE
    assert "head/capture" in leaf.feedback_message and "no reply" in leaf.feedback_message
    assert bbk.get(bbk.FRAME) is None


@pytest.mark.slow
def test_terminate_cancels_and_late_reply_is_ignored(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    served: list[float] = []
    with _slow_head(a, 0.5, served):
        leaf = _capture_leaf(b)
        leaf.tick_once()
        # on a loaded machine the head node's liveliness can reach the leaf a few ticks late:
        # it waits for the node (RUNNING, nothing asked yet) and asks as soon as it is seen
        seen_by = time.monotonic() + 3.0
        while leaf.in_flight is None and time.monotonic() < seen_by:
            assert leaf.status == Status.RUNNING, leaf.feedback_message
            time.sleep(0.01)
            leaf.tick_once()
        assert leaf.status == Status.RUNNING
        pending = leaf.in_flight
        assert pending is not None
        leaf.stop(Status.INVALID)
        assert "cancelled" in leaf.feedback_message
        deadline = time.monotonic() + 3.0
        while not served and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.2)
    assert served, "the server never answered"
    assert bbk.get(bbk.FRAME) is None  # the late reply went nowhere
    assert pending.poll()
    with pytest.raises(Exception, match="cancelled"):
        pending.result()


def test_malformed_reply_fails_the_leaf_not_the_process(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions

    def garbage(query: zenoh.Query) -> None:
        query.reply(query.key_expr, b"not a message at all")
        query.drop()

    with NodeHandle(a, Node.HEAD):
        q = a.declare_queryable(
            key(Node.HEAD, "capture"), zenoh.handlers.Callback(garbage), complete=True
        )
        time.sleep(0.3)
        leaf = _capture_leaf(b)
        seen = tick_until_done(leaf)
        q.undeclare()
    assert seen[-1] == Status.FAILURE
    assert "malformed reply" in leaf.feedback_message


def test_error_reply_fails_with_its_message(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions

    def broken(req: CaptureRequest) -> RgbdFrame:
        raise ValueError("lens cap on")

    with NodeHandle(a, Node.HEAD) as node:
        node.serve("capture", broken, CaptureRequest)
        time.sleep(0.3)
        leaf = _capture_leaf(b)
        seen = tick_until_done(leaf)
    assert seen[-1] == Status.FAILURE
    assert "head/capture failed" in leaf.feedback_message
    assert "lens cap on" in leaf.feedback_message


def test_unusable_reply_fails_the_leaf(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions

    def reject(bb, frame):  # type: ignore[no-untyped-def]
        raise StepFailed(f"frame {frame.shape} is too small to use")

    def crash(bb, frame):  # type: ignore[no-untyped-def]
        return str(1 / 0)

    with _slow_head(a, 0.0, []):
        leaf = _capture_leaf(b, on_reply=reject)
        assert tick_until_done(leaf)[-1] == Status.FAILURE
        assert leaf.feedback_message == "frame (48, 64) is too small to use"
        leaf = _capture_leaf(b, on_reply=crash)
        assert tick_until_done(leaf)[-1] == Status.FAILURE
        assert "head/capture: unusable reply: division by zero" in leaf.feedback_message


@pytest.mark.slow
def test_missing_service_waits_then_carries_on_when_it_comes_back(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    leaf = _capture_leaf(b)
    leaf.tick_once()
    assert leaf.status == Status.RUNNING
    assert "waiting for the head node to come back" in leaf.feedback_message
    holder: list[NodeHandle] = []

    def come_back() -> None:
        time.sleep(0.4)
        holder.append(_slow_head(a, 0.0, []))

    t = threading.Thread(target=come_back)
    t.start()
    seen = tick_until_done(leaf)
    t.join()
    holder[0].close()
    assert seen[-1] == Status.SUCCESS, leaf.feedback_message
    assert leaf.calls == 1


def test_missing_service_fails_naming_the_node_after_the_wait(sessions) -> None:  # type: ignore[no-untyped-def]
    _, b = sessions
    leaf = _capture_leaf(b, wait_s=0.2)
    seen = tick_until_done(leaf)
    assert seen[-1] == Status.FAILURE
    assert "the head node is not on the bus" in leaf.feedback_message


@pytest.mark.slow
def test_service_killed_mid_request_fails_naming_the_service(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    node = _slow_head(a, 0.8, [])
    leaf = _capture_leaf(b, timeout_s=5.0)
    leaf.tick_once()
    assert leaf.status == Status.RUNNING
    node.close()  # the service process dies while the request is in flight:
    a.close()  # its queryable and its session go away, so no reply can still leave
    seen = tick_until_done(leaf)
    assert seen[-1] == Status.FAILURE
    assert "head/capture" in leaf.feedback_message


def test_leaf_without_setup_fails_readably() -> None:
    leaf = ServiceCall("Look", capture_call(AppConfig()))
    leaf.tick_once()
    assert leaf.status == Status.FAILURE
    assert "not set up" in leaf.feedback_message


def test_request_that_cannot_be_built_fails_with_the_reason(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions

    def no_request(bb):  # type: ignore[no-untyped-def]
        raise StepFailed("nothing to look at")

    with _slow_head(a, 0.0, []):
        call = Call(Node.HEAD, "capture", RgbdFrame, no_request, lambda bb, r: "ok")
        leaf = ServiceCall("Look", call)
        leaf.setup(bus=_bus(b))
        assert tick_until_done(leaf)[-1] == Status.FAILURE
    assert leaf.feedback_message == "nothing to look at"
    assert np.isfinite(leaf.service_wait_s)


def test_the_push_step_sends_the_scene_points_for_an_obstacle_aware_push(sessions) -> None:  # type: ignore[no-untyped-def]
    from bh_fakes import FakeWorld, seg_msg, serve_world

    from behaviours import steps

    a, b = sessions
    cfg = AppConfig()
    lo, hi = cfg.workspace.arrays()
    # the synthetic boxes seen from 1 m straight above the table (top at lo[2]): table at
    # depth 1.0, both boxes 10 cm high
    f = synthetic_frame()
    T = np.eye(4)
    T[:3, :3] = [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]
    T[:3, 3] = [0.55, 0.0, lo[2] + 1.0]
    frame = RgbdFrame(f.rgb, f.depth, f.K, T, f.stamp_s, f.labels, f.frame_id)
    assert frame.labels is not None
    state = steps.SceneState.of(frame, seg_msg(frame.labels, "scene-1"), "segment")
    bb = py_trees.blackboard.Client(name="test")
    for k in bbk.ALL_KEYS:
        bb.register_key(k, access=py_trees.common.Access.WRITE)
    bb.set(bbk.CONFIG, cfg)
    steps.start_run(bb)
    bb.set(bbk.SEGMENTATION, state, overwrite=True)
    bb.set(bbk.TARGET, 1, overwrite=True)
    world = FakeWorld()
    with serve_world(a, world):
        leaf = ServiceCall("Push", steps.push_call(cfg), service_wait_s=5.0)
        leaf.setup(bus=_bus(b))
        assert tick_until_done(leaf)[-1] == Status.SUCCESS, leaf.feedback_message
    assert len(world.pushes) == 1
    scene = world.pushes[0].scene_points_world
    assert scene is not None and scene.dtype == np.float32 and scene.shape[1] == 3
    # only what stands on the table inside the workspace: the two boxes' tops, no table
    assert np.all((scene[:, :2] >= lo[:2]) & (scene[:, :2] <= hi[:2]))
    np.testing.assert_allclose(scene[:, 2], lo[2] + 0.1, atol=1e-4)
    # the neighbour (segment 2) is among them, not only the target (every second pixel)
    whole = steps.points_of(frame, np.ones(frame.shape, bool))
    for sid in (1, 2):
        on = steps.points_of(frame, frame.labels == sid)
        near = np.min(np.linalg.norm(scene[:, None, :2] - on[None, :, :2], axis=2), axis=0)
        assert np.mean(near < 1e-4) == pytest.approx(0.25, abs=0.1)
    assert len(scene) < len(whole) / 4
    assert world.pushes[0].turn_from_world is None  # no hypothesis open on the segment


def test_a_segment_that_took_another_under_one_push_is_pushed_turning_from_it() -> None:
    """``/segment/joined``: the object's last push direction is the one to turn from."""
    from behaviours import steps

    bb = py_trees.blackboard.Client(name="test")
    for k in bbk.ALL_KEYS:
        bb.register_key(k, access=py_trees.common.Access.WRITE)
    events = [
        {"session": "push-5", "vector_m": [0.0, 0.15, 0.0]},
        {"session": "push-2", "vector_m": [-0.059, 0.138, 0.0]},
        {"session": "push-5", "vector_m": [0.0, 0.0, 0.0]},  # it met something at once
    ]
    bb.set(bbk.PUSH_EVENTS, events, overwrite=True)
    bb.set(bbk.JOINED, {3: ["push-2", "push-5"]}, overwrite=True)
    np.testing.assert_allclose(steps.turn_from(bb, 3), [[-0.393, 0.920]], atol=1e-3)
    assert steps.turn_from(bb, 1) is None
    bb.set(bbk.JOINED, {}, overwrite=True)
    assert steps.turn_from(bb, 3) is None


def _pushed_red() -> list[RgbdFrame]:
    """A red box pushed twice beside two others (frames before, after 1, after 2; 240×180)."""
    from perception.push.synthetic import SyntheticBox, render

    red = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40))
    blue = SyntheticBox((0.12, 0.05), (0.06, 0.06, 0.06), 0.5, (40, 60, 200), striped=True)
    green = SyntheticBox((-0.11, 0.07), (0.05, 0.09, 0.05), 0.2, (40, 180, 60))
    b1 = red.moved(0.07, 0.03, 0.4)
    return [render([b, blue, green], 240, 180) for b in (red, b1, b1.moved(-0.05, 0.06, -0.3))]


@pytest.mark.slow
def test_the_track_leaves_follow_the_pushed_segment_in_one_session_and_mark_it_verified(
    sessions,  # type: ignore[no-untyped-def]
) -> None:
    """Start tracking → push → track what moved → verify, twice, against the real
    perception service: one session, the object verified on the blackboard with its mask."""
    from bh_fakes import seg_msg

    from behaviours import steps
    from bus.manipulation_msgs import PushOutcome, PushStatus
    from perception.push.session import PushTrackingConfig
    from perception.service import PerceptionService, run_perception_service

    a, b = sessions
    cfg = AppConfig()
    frames = _pushed_red()
    bb = run_board(cfg)

    def segmented(frame: RgbdFrame, source: str) -> None:
        assert frame.labels is not None
        steps.adopt(bb, steps.SceneState.of(frame, seg_msg(frame.labels, source), source))
        bb.set(bbk.FRAME, frame, overwrite=True)

    def run(leaf_call: Any, name: str) -> str:
        leaf = ServiceCall(name, leaf_call, service_wait_s=5.0)
        leaf.setup(bus=_bus(b))
        assert tick_until_done(leaf, limit_s=60.0)[-1] == Status.SUCCESS, leaf.feedback_message
        return str(leaf.feedback_message)

    svc = PerceptionService(push=PushTrackingConfig(pixel_stride=1))
    with NodeHandle(a, Node.PERCEPTION) as node:
        run_perception_service(node, svc)
        time.sleep(0.3)
        segmented(frames[0], "segment")
        bb.set(bbk.TARGET, 1, overwrite=True)
        with pytest.raises(StepFailed, match="no tracking session follows"):
            steps.track_target(bb)
        began = run(steps.begin_track_call(cfg), "Start tracking it")
        assert began.startswith("push-1 on segment 1 (")  # the session named with its segment
        sid = bb.get(bbk.PUSH_SESSION)
        assert sid == "push-1" and list(bb.get(bbk.PUSH_TRACKED)) == [sid]
        for k, frame in enumerate(frames[1:]):
            if k:  # the re-segmented red box (picked again) is the object the session follows
                bb.set(bbk.TARGET, 1, overwrite=True)
                assert "push-1 follows segment 1" in steps.track_target(bb)
            push = np.array([0.07, 0.03, 0.0])
            bb.set(bbk.PUSH_OUTCOME, PushOutcome(PushStatus.PUSHED, "", push), overwrite=True)
            bb.set(bbk.PUSHES, k + 1, overwrite=True)
            bb.set(bbk.FRAME, frame, overwrite=True)
            run(steps.track_call(cfg), "Track what moved")
            reply = bb.get(bbk.PUSH_ANALYSIS)
            assert reply.session_id == sid and reply.moved and reply.verified
            segmented(frame, "push")
            assert "moved as one object" in steps.verify_push(bb)
            assert bb.get(bbk.CONFIDENT) == {1: "pushed"}
            verified = bb.get(bbk.VERIFIED)
            assert list(verified) == [sid]
            obj = verified[sid]
            assert obj.segment == 1 and obj.frame is frame and obj.pushes == k + 1
            on_red = obj.mask & (frame.labels == 1)
            assert on_red.sum() > 0.85 * (frame.labels == 1).sum()
            assert steps.verified_segments(bb.get(bbk.SEGMENTATION), verified) == {1: sid}
    assert svc.learned_objects() == {}  # the session is still open: the budget is not spent


def test_verification_needs_a_verified_object_and_verified_segments_need_its_frame() -> None:
    from bh_fakes import seg_msg

    from behaviours import steps
    from bus.perception_msgs import PushTrackPhase, PushTrackReply

    cfg = AppConfig()
    bb = run_board(cfg)
    frame = synthetic_frame()
    assert frame.labels is not None
    st = steps.SceneState.of(frame, seg_msg(frame.labels, "s"), "push")
    steps.adopt(bb, st)
    lost = PushTrackReply("push-1", PushTrackPhase.AFTER, "lost it", np.zeros((48, 64), np.uint8))
    bb.set(bbk.PUSH_ANALYSIS, lost, overwrite=True)
    with pytest.raises(StepFailed, match="nothing verified: lost it"):
        steps.verify_push(bb)
    mask = frame.labels == 2
    obj = steps.PushedObject("push-1", mask, frame, np.zeros((0, 3)), verified=True)
    st = bb.get(bbk.SEGMENTATION)
    assert steps.verified_segments(st, {"push-1": obj}) == {2: "push-1"}
    other = steps.PushedObject("push-1", mask, synthetic_frame(), np.zeros((0, 3)), verified=True)
    assert steps.verified_segments(st, {"push-1": other}) == {}  # a mask of another frame
    # a segment the verified object is less than half of holds something the push did not verify
    part = mask & (np.cumsum(mask, axis=1) <= np.maximum(mask.sum(axis=1, keepdims=True) // 3, 1))
    small = steps.PushedObject("push-1", part, frame, np.zeros((0, 3)), verified=True)
    assert part.any() and 3 * part.sum() < mask.sum()
    assert steps.verified_segments(st, {"push-1": small}) == {}
    with pytest.raises(StepFailed, match="does not fit"):
        steps.PushedObject.of(lost, synthetic_frame(32, 24))


def test_the_push_leaf_tells_the_retry_policy_what_the_objects_pushes_so_far_were(
    sessions,  # type: ignore[no-untyped-def]
) -> None:
    """The second push of the same points (the tracker did not update them) is a repeat that
    avoids the directions tried; the push the budget ends with need not keep it pushable."""
    from bh_fakes import seg_msg

    from behaviours import steps
    from behaviours.config import BudgetConfig
    from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus

    a, b = sessions
    cfg = AppConfig(budget=BudgetConfig(max_pushes=3))
    bb = run_board(cfg)
    frame = synthetic_frame()
    assert frame.labels is not None
    steps.adopt(bb, steps.SceneState.of(frame, seg_msg(frame.labels, "s"), "segment"))
    bb.set(bbk.TARGET, 1, overwrite=True)
    pts = steps.points_of(frame, frame.labels == 1)
    obj = steps.PushedObject("push-1", frame.labels == 1, frame, pts)
    bb.set(bbk.PUSH_TRACKED, {"push-1": obj}, overwrite=True)
    bb.set(bbk.PUSH_SESSION, "push-1", overwrite=True)
    asked: list[PushRequest] = []

    def push(req: PushRequest) -> PushOutcome:
        asked.append(req)
        d = [[0.0, 0.15]]
        return PushOutcome(
            PushStatus.PUSHED,
            "pushed",
            np.array([0.0, 0.15, 0.0]),
            planned_directions_world=np.array(d),
            tried_directions_world=np.array(d),
            tries=1,
        )

    # (a push waits for the arm's driver: its arm and force-torque nodes are on the bus)
    with NodeHandle(a, Node.MANIPULATION) as node, NodeHandle(a, Node.ARM), NodeHandle(a, Node.FT):
        node.serve("push", push, PushRequest)
        time.sleep(0.3)
        for _ in range(3):
            leaf = ServiceCall("Push", steps.push_call(cfg), service_wait_s=5.0)
            leaf.setup(bus=_bus(b))
            assert tick_until_done(leaf)[-1] == Status.SUCCESS, leaf.feedback_message
    first, second, third = asked
    assert first.push_index == 0 and first.keep_pushable and not first.repeat
    assert first.avoid_directions_world is None
    assert second.push_index == 1 and second.repeat and second.keep_pushable
    assert second.avoid_directions_world is not None
    np.testing.assert_allclose(second.avoid_directions_world, [[0.0, 0.15]])
    assert third.push_index == 2 and not third.keep_pushable  # the budget's last push
    assert obj.memory.pushes == 3
