from __future__ import annotations

import time

import numpy as np
import pytest

from bus.errors import RemoteError, RequestTimeout
from bus.keys import Node, key
from bus.messages import (
    Ack,
    ArmRequest,
    ArmState,
    CaptureRequest,
    CartesianMove,
    Empty,
    MoveOutcome,
    MoveStatus,
    RgbdFrame,
    Wrench,
)
from bus.node import NodeHandle, wait_for
from bus.rpc import Client
from hw.fakes import FakeArm, FakeForceTorque, FakeHead
from hw.node import DriverNode


@pytest.mark.slow
def test_driver_node_serves_devices(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    ft = FakeForceTorque()
    arm = FakeArm(ft=ft, time_scale=1.0)
    with DriverNode(a, FakeHead(), [arm], ft, wrench_rate_hz=200.0) as node:
        wait_for(b, [Node.HEAD, Node.ARM, Node.FT], timeout_s=5.0)
        got: list[Wrench] = []
        frames: list[RgbdFrame] = []
        with NodeHandle(b, Node.TREE) as tree:
            tree.subscribe(Node.FT, "wrench", Wrench, got.append)
            tree.subscribe(Node.HEAD, "frame", RgbdFrame, frames.append)
            time.sleep(0.3)
            frame = Client(b, key(Node.HEAD, "capture"), RgbdFrame).call(CaptureRequest(), 5.0)
            assert frame.labels is not None
            no_labels = Client(b, key(Node.HEAD, "capture"), RgbdFrame).call(
                CaptureRequest(with_labels=False), 5.0
            )
            assert no_labels.labels is None
            n0 = len(got)
            time.sleep(1.0)
            assert len(got) - n0 >= 100  # >= 100 Hz
            assert len(frames) == 2
        state = Client(b, key(Node.ARM, "state"), ArmState).call(ArmRequest(), 5.0)
        assert state.arm_id == "arm0"
        # stop is answered while a long move runs
        move = Client(b, key(Node.ARM, "move"), MoveOutcome).request(
            CartesianMove(np.array([[0.8, 0.3, 0.3]]), speed_mps=0.05), timeout_s=20.0
        )
        time.sleep(0.3)
        t0 = time.monotonic()
        assert Client(b, key(Node.ARM, "stop"), Ack).call(ArmRequest(), 5.0).ok
        assert time.monotonic() - t0 < 1.0
        out = move.wait()
        assert out.status is MoveStatus.STOPPED and "stopped" in out.reason
        with pytest.raises(RemoteError, match="no arm"):
            Client(b, key(Node.ARM, "state"), ArmState).call(ArmRequest("arm9"), 5.0)
        assert Client(b, key(Node.FT, "bias"), Ack).call(Empty(), 5.0).ok
        assert node.published_wrenches > 0


def test_a_stop_latches_until_resume_and_refuses_queued_moves(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    arm = FakeArm(time_scale=1.0)
    with DriverNode(a, None, [arm], None) as node:
        wait_for(b, [Node.ARM], timeout_s=5.0)
        move = Client(b, key(Node.ARM, "move"), MoveOutcome)
        long = move.request(CartesianMove(np.array([[0.8, 0.3, 0.3]]), speed_mps=0.05), 20.0)
        time.sleep(0.2)
        queued = move.request(CartesianMove(np.array([[0.3, 0.0, 0.5]])), 20.0)
        time.sleep(0.1)
        assert Client(b, key(Node.ARM, "stop"), Ack).call(ArmRequest(), 5.0).ok
        assert long.wait().status is MoveStatus.STOPPED
        out = queued.wait()
        assert out.status is MoveStatus.STOPPED and "arm/resume" in out.reason
        assert len(arm.moves) == 1 and node.stopped("arm0")
        home = Client(b, key(Node.ARM, "home"), MoveOutcome).call(ArmRequest(), 5.0)
        assert home.status is MoveStatus.STOPPED and len(arm.moves) == 1
        assert Client(b, key(Node.ARM, "resume"), Ack).call(ArmRequest(), 5.0).ok
        again = move.call(CartesianMove(np.array([[0.3, 0.0, 0.5]])), 20.0)
        assert again.status is MoveStatus.REACHED and len(arm.moves) == 2


def test_a_resume_releases_only_the_stops_from_before_its_command(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    arm = FakeArm(time_scale=1.0)
    with DriverNode(a, None, [arm], None) as node:
        wait_for(b, [Node.ARM], timeout_s=5.0)
        resume = Client(b, key(Node.ARM, "resume"), Ack)
        assert Client(b, key(Node.ARM, "stop"), Ack).call(ArmRequest(), 5.0).ok
        # a command sent before the stop: its resume leaves the stop holding
        held = resume.call(ArmRequest("arm0", time.time() - 5.0), 5.0)
        assert not held.ok and "stay stopped" in held.message and node.stopped("arm0")
        out = Client(b, key(Node.ARM, "move"), MoveOutcome).call(
            CartesianMove(np.array([[0.3, 0.0, 0.5]])), 5.0
        )
        assert out.status is MoveStatus.STOPPED and not arm.moves
        # one sent after it releases it; so does a resume without a time
        assert resume.call(ArmRequest("arm0", time.time() + 1.0), 5.0).ok
        assert not node.stopped("arm0")
        assert Client(b, key(Node.ARM, "stop"), Ack).call(ArmRequest(), 5.0).ok
        assert resume.call(ArmRequest(), 5.0).ok and not node.stopped("arm0")
        # a resume from a command dated far ahead of this clock is refused: the stop holds
        assert Client(b, key(Node.ARM, "stop"), Ack).call(ArmRequest(), 5.0).ok
        future = resume.call(ArmRequest("arm0", time.time() + 3600.0), 5.0)
        assert not future.ok and "ahead of this node's clock" in future.message
        assert node.stopped("arm0")
    with pytest.raises(ValueError, match="stops_before_unix_s"):
        ArmRequest("arm0", float("nan"))


@pytest.mark.slow
def test_no_move_outlives_its_caller_in_100_seeded_trials(sessions) -> None:  # type: ignore[no-untyped-def]
    """A move queued behind another, whose caller gives up (timeout, then ``arm/stop`` as the
    manipulation service does) or whose deadline passes while it waits, never runs."""
    a, b = sessions
    rng = np.random.default_rng(20261224)
    arm = FakeArm(time_scale=1.0)
    stale_run = 0
    with DriverNode(a, None, [arm], None):
        wait_for(b, [Node.ARM], timeout_s=5.0)
        move = Client(b, key(Node.ARM, "move"), MoveOutcome)
        stop = Client(b, key(Node.ARM, "stop"), Ack)
        resume = Client(b, key(Node.ARM, "resume"), Ack)
        for trial in range(100):
            resume.call(ArmRequest(), 5.0)
            arm.position = arm.home_world.copy()
            n0 = len(arm.moves)
            # a blocking move of 40-120 ms, then a stale one with a 5-30 ms timeout
            far = arm.home_world + np.array([0.0, float(rng.uniform(0.02, 0.06)), 0.0])
            blocking = move.request(CartesianMove(far[None, :], speed_mps=0.5), 5.0)
            time.sleep(0.005)
            stale_target = np.array([[0.5, 0.0, 0.4]])
            stale = move.request(CartesianMove(stale_target), float(rng.uniform(0.005, 0.03)))
            with pytest.raises(RequestTimeout):
                stale.wait()
            if trial % 2 == 0:  # the caller gives up and stops the arm
                stop.call(ArmRequest(), 5.0)
            blocking.wait()
            time.sleep(0.01)
            stale_run += sum(
                1 for m in arm.moves[n0:] if np.allclose(m.waypoints_world, stale_target)
            )
    assert stale_run == 0


def test_a_move_stopped_at_its_callers_deadline_is_failed_and_a_stop_is_stopped(sessions) -> None:  # type: ignore[no-untyped-def]
    """The driver's own stop at its caller's deadline is the arm's time-out (FAILED), and so
    is a move dropped because its deadline passed; a move someone stops with ``arm/stop``
    (the latch) is STOPPED."""
    from bus.rpc import handling

    a, _b = sessions
    arm = FakeArm(time_scale=0.5)  # a 20 cm move takes about 2 s
    with DriverNode(a, None, [arm], None) as node:
        far = CartesianMove((arm.home_world + np.array([0.0, 0.2, 0.0]))[None, :])
        try:
            with handling(0.4):  # as a handler of a 0.4 s call
                out = node.arm_move(far)
            assert out.status is MoveStatus.FAILED and "deadline" in out.reason, out
            with handling(-0.1):
                out = node.arm_move(far)
            assert out.status is MoveStatus.FAILED and "dropped" in out.reason, out
            with handling(0.6):
                node.arm_stop(ArmRequest())  # the latch holds: refused as stopped
                out = node.arm_move(far)
            assert out.status is MoveStatus.STOPPED, out
        finally:
            node.arm_resume(ArmRequest())
