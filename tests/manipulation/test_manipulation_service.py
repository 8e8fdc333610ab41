"""manipulation/push over zenoh loopback, executed by hw.fakes.FakeArm behind the driver node."""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any, cast

import manip_scene
import numpy as np
import pytest

from bus.errors import InputError, RemoteError
from bus.keys import Node, key
from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus
from bus.messages import CartesianMove
from bus.node import NodeHandle, wait_for
from bus.rpc import Client
from bus.session import open_loopback_group
from hw.fakes import FakeArm, FakeForceTorque
from hw.node import DriverNode
from manipulation.push_types import PushConfig
from manipulation.service import ManipulationServiceConfig, run_manipulation_service

WS = manip_scene.table()
CAM = manip_scene.camera()


class Rig:
    def __init__(self, arm: FakeArm, base_x: float = 0.0) -> None:
        self.sessions = open_loopback_group(3)
        drv, man, self.client_session = self.sessions
        self.arm = arm
        self.driver = DriverNode(drv, arms=[arm], ft=arm.ft, wrench_rate_hz=100.0)
        self.node = NodeHandle(man, Node.MANIPULATION)
        T = np.eye(4)
        T[0, 3] = base_x
        cfg = ManipulationServiceConfig(base_poses={"arm0": T}, move_timeout_s=10.0)
        self.servers = run_manipulation_service(self.node, cfg)
        wait_for(self.client_session, [Node.ARM, Node.FT, Node.MANIPULATION], 5.0)
        self.push = Client(self.client_session, key(Node.MANIPULATION, "push"), PushOutcome)

    def close(self) -> None:
        self.node.close()
        self.driver.close()
        for s in self.sessions:
            s.close()


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = Rig(FakeArm(ft=FakeForceTorque(), time_scale=200.0))
    yield r
    r.close()


def request(centroid: tuple[float, float, float] = (0.45, 0.2, 0.04)) -> PushRequest:
    return PushRequest(
        workspace_min_world=WS.min_world.copy(),
        workspace_max_world=WS.max_world.copy(),
        target_centroid_world=np.array(centroid),
        target_extent_m=np.array([0.06, 0.06, 0.08]),
        K=CAM.K.copy(),
        T_world_cam=CAM.T_world_cam.copy(),
        image_width=640,
        image_height=480,
    )


@pytest.mark.slow
def test_push_is_planned_and_executed_through_the_driver(rig: Rig) -> None:
    out = rig.push.call(request(), timeout_s=20.0)
    assert out.status is PushStatus.PUSHED, out.reason
    assert out.arm_id == "arm0" and out.stage == "retreat"
    assert np.linalg.norm(out.push_vector_world) == pytest.approx(0.15)
    assert len(rig.arm.moves) >= 4
    for m in rig.arm.moves:
        assert WS.check_move(m) is None
    guarded = [m for m in rig.arm.moves if m.guarded]
    assert {m.force_limit_N for m in guarded} == {20.0, 8.0, 30.0}  # approach, lower, push


@pytest.mark.slow
def test_points_target_works_too(rig: Rig) -> None:
    rng = np.random.default_rng(0)
    pts = np.array([0.55, -0.2, 0.0]) + rng.random((300, 3)) * [0.05, 0.05, 0.07]
    req = request()
    req.target_points_world = pts
    req.target_centroid_world = None
    req.target_extent_m = None
    out = rig.push.call(req, timeout_s=20.0)
    assert out.status is PushStatus.PUSHED, out.reason


@pytest.mark.slow
def test_contact_while_lowering_is_reported_and_the_push_never_starts() -> None:
    # an unseen surface 7 cm above the table (the 8 cm object is pushed at 5 cm): the guarded
    # lowering meets it
    rig = Rig(FakeArm(contact_z=0.07, ft=FakeForceTorque(), time_scale=200.0))
    try:
        out = rig.push.call(request(), timeout_s=20.0)
        assert out.status is PushStatus.CONTACT, out.reason
        assert out.stage == "lower"
        # planned again from other sides (the retry policy's tries), which met it too: the
        # reason is said once and the other two counted
        assert out.reason.count("contact during lower") == 1 and out.tries == 3
        assert "(and 2 more like it)" in out.reason
        assert out.wrench is not None and out.wrench.force_magnitude_N > 8.0
        assert out.wrench.force_magnitude_N < 30.0
        assert not any(
            m.force_limit_N == 30.0 and m.guarded and m.waypoints_world[0, 2] < 0.07
            for m in rig.arm.moves
        )
    finally:
        rig.close()


class _PostArm(FakeArm):
    """A fake arm with an unseen post: a surface at ``contact_z`` only within ``radius_m``
    (x-y) of ``post_xy``."""

    def __init__(self, post_xy: np.ndarray, radius_m: float, **kw: Any) -> None:
        super().__init__(**kw)
        self.post_xy = np.asarray(post_xy, dtype=np.float64)
        self.radius_m = radius_m

    def contact_force(self, position_world: np.ndarray) -> np.ndarray:
        if np.linalg.norm(position_world[:2] - self.post_xy) > self.radius_m:
            return np.zeros(3)
        return super().contact_force(position_world)


@pytest.mark.slow
def test_after_a_contact_the_push_is_planned_again_from_another_side(rig: Rig) -> None:
    plain = rig.push.call(request(), timeout_s=20.0)
    assert plain.status is PushStatus.PUSHED, plain.reason
    spot = _lowering_xy(rig.arm.moves)
    # an unseen post 7 cm high just where the hand was lowered
    post = _PostArm(spot, 0.02, contact_z=0.07, ft=FakeForceTorque(), time_scale=200.0)
    other = Rig(post)
    try:
        out = other.push.call(request(), timeout_s=30.0)
        assert out.status is PushStatus.PUSHED, out.reason
        assert out.reason == "pushed (try 2)" and out.tries == 2
        assert out.planned_directions_world.shape == (2, 2)
        lowered = _lowerings(post.moves)
        assert len(lowered) == 2
        assert np.linalg.norm(lowered[1].waypoints_world[0, :2] - spot) > 0.03
        d0 = plain.push_vector_world[:2] / np.linalg.norm(plain.push_vector_world[:2])
        d1 = out.push_vector_world[:2] / np.linalg.norm(out.push_vector_world[:2])
        assert float(d0 @ d1) < np.cos(np.pi / 6)  # another side
    finally:
        other.close()


def test_unreachable_target_is_refused_before_the_arm_moves() -> None:
    rig = Rig(FakeArm(ft=FakeForceTorque(), time_scale=200.0), base_x=-0.9)
    try:
        out = rig.push.call(request((0.8, 0.0, 0.04)), timeout_s=20.0)
        assert out.status is PushStatus.UNREACHABLE
        assert "not reachable" in out.reason
        assert rig.arm.moves == []
    finally:
        rig.close()


@pytest.mark.slow
def test_malformed_requests_get_error_replies_and_the_service_keeps_serving(rig: Rig) -> None:
    bad_cam = request()
    bad_cam.image_width = 0  # a camera without an image size is malformed
    with pytest.raises(RemoteError, match="image size"):
        rig.push.call(bad_cam, timeout_s=10.0)
    replies = list(
        rig.client_session.get(key(Node.MANIPULATION, "push"), payload=b"junk", timeout=5.0)
    )
    assert len(replies) == 1 and replies[0].err is not None
    bad = request()
    bad.workspace_max_world = np.array([0.1, 0.1, 0.1])  # below the minimum corner
    with pytest.raises(RemoteError, match="workspace max"):
        rig.push.call(bad, timeout_s=10.0)
    far = request()
    far.push_distance_m = 0.5
    with pytest.raises(RemoteError, match="push_distance_m"):
        rig.push.call(far, timeout_s=10.0)
    assert rig.arm.moves == []
    time.sleep(0.05)
    assert rig.push.call(request(), timeout_s=20.0).status is PushStatus.PUSHED


def _lowerings(moves: list[CartesianMove]) -> list[CartesianMove]:
    """The slow parts of the lowerings beside the object (the 8 N guarded moves at the
    guarded speed; above what the hand could meet, a lowering is a fast move first)."""
    return [
        m
        for m in moves
        if m.guarded and m.force_limit_N == 8.0 and m.speed_mps == PushConfig().guarded_speed_mps
    ]


def _lowering_xy(moves: list[CartesianMove]) -> np.ndarray:
    """Where the hand was lowered beside the object."""
    lower = _lowerings(moves)
    assert len(lower) == 1
    return np.asarray(lower[0].waypoints_world[0, :2])


@pytest.mark.slow
def test_scene_points_make_the_push_keep_clear_of_the_other_objects(rig: Rig) -> None:
    # without the scene, the hand is lowered behind the target, towards the table's corner
    plain = rig.push.call(request(), timeout_s=20.0)
    assert plain.status is PushStatus.PUSHED, plain.reason
    spot = _lowering_xy(rig.arm.moves)
    # a 10 cm block stands just there; the scene cloud also holds the target and the table
    rng = np.random.default_rng(2)
    block = np.column_stack([spot + rng.uniform(-0.025, 0.025, (400, 2)), np.full(400, 0.10)])
    target = np.array([0.45, 0.2, 0.0]) + rng.uniform(-0.03, 0.03, (400, 3)) * [1, 1, 0]
    target[:, 2] = 0.08
    table = np.column_stack([rng.uniform(0.2, 0.9, 2000), rng.uniform(-0.45, 0.45, 2000)])
    scene = np.vstack([block, target, np.column_stack([table, np.zeros(2000)])])
    req = request()
    req.scene_points_world = scene.astype(np.float32)
    rig.arm.moves.clear()
    out = rig.push.call(req, timeout_s=20.0)
    assert out.status is PushStatus.PUSHED, out.reason
    lowered = _lowering_xy(rig.arm.moves)
    # lowered elsewhere: clear of the block's footprint (and of the hand's clearance)
    assert np.max(np.abs(lowered - spot)) > 0.025 + 0.03
    assert not np.allclose(out.push_vector_world, plain.push_vector_world)
    # the target's own points are not obstacles: the push still meets it from behind
    assert np.linalg.norm(out.push_vector_world) == pytest.approx(0.15, abs=0.051)


@pytest.mark.slow
def test_bad_scene_points_get_an_error_reply_and_the_service_keeps_serving(rig: Rig) -> None:
    bad = request()
    bad.scene_points_world = np.zeros((20, 2), np.float32)
    with pytest.raises(RemoteError, match="scene_points_world must have shape"):
        rig.push.call(bad, timeout_s=10.0)
    assert rig.arm.moves == []
    assert rig.push.call(request(), timeout_s=20.0).status is PushStatus.PUSHED


def test_bad_scene_points_in_process_are_an_input_error() -> None:
    from manipulation.service import PushService

    cfg = ManipulationServiceConfig(base_poses={"arm0": np.eye(4)})
    never = cast("Client[Any]", None)  # the request is refused before any call
    service = PushService(cfg, never, never, never)
    req = request()
    req.scene_points_world = np.zeros((20, 4), np.float32)  # built right, then spoiled
    with pytest.raises(InputError, match=r"manipulation/push: scene_points_world must be"):
        service.handle(req)


def test_choose_ranks_hypotheses_over_the_bus(rig: Rig) -> None:
    from bus.manipulation_msgs import ChoosePushReply, ChoosePushRequest, PushHypothesis

    rng = np.random.default_rng(1)

    def hyp(i: int, x: float, y: float, size: float, height: float) -> PushHypothesis:
        pts = np.array([x, y, 0.0]) + rng.random((200, 3)) * [size, size, height]
        return PushHypothesis(pts, rng.integers(0, 255, (200, 3), dtype=np.uint8), None, i)

    req = ChoosePushRequest(
        hypotheses=[
            hyp(1, 0.62, 0.25, 0.06, 0.08),  # fine, farther from the centre
            hyp(2, 0.52, 0.0, 0.06, 0.08),  # fine, at the centre
            hyp(3, 0.5, 0.1, 0.01, 0.02),  # too small
            hyp(4, 1.3, 0.0, 0.06, 0.08),  # beyond the table
        ],
        workspace_min_world=WS.min_world.copy(),
        workspace_max_world=WS.max_world.copy(),
    )
    client = Client(rig.client_session, key(Node.MANIPULATION, "choose"), ChoosePushReply)
    reply = client.call(req, timeout_s=20.0)
    assert [c.hypothesis_id for c in reply.candidates if c.accepted] == [2, 1]
    assert reply.best is not None and reply.best.hypothesis_id == 2
    by_id = {c.hypothesis_id: c for c in reply.candidates}
    assert any("too small" in r for r in by_id[3].reasons)
    assert "not on the table" in by_id[4].reasons
    assert rig.arm.moves == []


@pytest.mark.slow
def test_a_move_that_overruns_its_timeout_fails_the_push_and_leaves_the_arm_free() -> None:
    """The arm's own time-out is a failure, never a stop: the push ends FAILED (the tree goes
    on), the approach is not tried again, and this node's own stop is released at once, so the
    arm is not held stopped for the tree's next move."""
    slow = FakeArm(ft=FakeForceTorque(), time_scale=0.2)  # 5× slower than real time
    rig = Rig(slow)
    try:
        rig.node.close()  # replace the service by one with a short move timeout
        rig.node = NodeHandle(rig.sessions[1], Node.MANIPULATION)
        cfg = ManipulationServiceConfig(base_poses={"arm0": np.eye(4)}, move_timeout_s=0.5)
        run_manipulation_service(rig.node, cfg)
        wait_for(rig.client_session, [Node.MANIPULATION], 5.0)
        time.sleep(0.2)
        out = rig.push.call(request(), timeout_s=20.0)
        # the driver stops the move at its caller's deadline, or the caller's timeout comes
        # first (then it sends arm/stop): either way the push fails in its approach
        assert out.status is PushStatus.FAILED, out.reason
        assert "approach" in out.reason
        assert "deadline" in out.reason or "no reply" in out.reason
        # the approach is not tried again; the recovery sends the arm home
        assert len(slow.moves) == 2
        np.testing.assert_allclose(slow.moves[1].waypoints_world[-1], slow.home_world)
        assert not rig.driver.stopped("arm0")  # this node's own stop was released
        deadline = time.monotonic() + 5.0
        while slow.state().moving and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not slow.state().moving  # arm/stop reached the arm
    finally:
        rig.close()
