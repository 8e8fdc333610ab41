"""A run whose services die: it fails non-zero with the reason, and the arm a dead manipulation
node left above the table is sent home (or left stopped after a guard trip)."""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
import pytest
from bh_fakes import FakeWorld, publish_wrench

from behaviours.commands.explore import exit_status
from behaviours.config import AppConfig, BudgetConfig, PolicyConfig, TimeoutConfig
from behaviours.leaves import WrenchMonitor
from behaviours.recorder import load_run
from behaviours.run_watch import send_arm_home
from behaviours.wiring import RunResult, run_tree
from bus.keys import Node
from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus
from bus.messages import Ack, ArmRequest, CaptureRequest, MoveOutcome, MoveStatus
from bus.node import NodeHandle
from bus.perception_msgs import PushTrackRequest, RankRequest, ResegmentCommand, SegmentRequest
from bus.session import BusConfig, free_loopback_endpoint, open_session


@pytest.fixture(autouse=True)
def _clean_blackboard() -> Iterator[None]:
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


class Bus:
    """A hub session and peers on a private loopback port; every session closed at the end."""

    def __init__(self) -> None:
        self._ep = free_loopback_endpoint()
        self.hub = open_session(BusConfig(listen=(self._ep,)))
        self.opened: list[Any] = [self.hub]

    def peer(self) -> Any:
        s = open_session(BusConfig(connect=(self._ep,), listen=("tcp/127.0.0.1:0",)))
        self.opened.append(s)
        return s

    def close(self) -> None:
        for s in reversed(self.opened):
            try:
                s.close()
            except Exception:
                pass


class Arm:
    """The arm node's stop / resume / home, logged in the order they came."""

    def __init__(self) -> None:
        self.log: list[str] = []

    def stop(self, req: ArmRequest) -> Ack:
        self.log.append("stop")
        return Ack(True, "stopped")

    def resume(self, req: ArmRequest) -> Ack:
        self.log.append("resume")
        return Ack(True, "resumed")

    def home(self, req: ArmRequest) -> MoveOutcome:
        self.log.append(f"home {req.arm_id}")
        return MoveOutcome(MoveStatus.REACHED)


@contextmanager
def world_without_manipulation(
    session: Any, world: FakeWorld, arm: Arm, perception_session: Any = None
) -> Iterator[NodeHandle]:
    """The fake head, arm, perception (on ``perception_session`` when given) and force-torque
    sensor; yields the sensor's node."""
    with ExitStack() as stack:
        head = stack.enter_context(NodeHandle(session, Node.HEAD))
        head.serve("capture", world.capture, CaptureRequest)
        arm_node = stack.enter_context(NodeHandle(session, Node.ARM))
        arm_node.serve("stop", arm.stop, ArmRequest)
        arm_node.serve("resume", arm.resume, ArmRequest)
        arm_node.serve("home", arm.home, ArmRequest)
        perc = stack.enter_context(NodeHandle(perception_session or session, Node.PERCEPTION))
        perc.serve("segment", world.segment, SegmentRequest)
        perc.serve("rank", world.rank, RankRequest)
        perc.serve("resegment", world.resegment, ResegmentCommand)
        perc.serve("push_track", world.track, PushTrackRequest)
        ft = stack.enter_context(NodeHandle(session, Node.FT))
        ft.publisher("wrench")
        time.sleep(0.3)
        yield ft


def serve_manipulation(session: Any, push: Callable[[PushRequest], PushOutcome]) -> NodeHandle:
    node = NodeHandle(session, Node.MANIPULATION)
    node.serve("push", push, PushRequest)
    return node


def slow_push(started: threading.Event, seconds: float) -> Callable[[PushRequest], PushOutcome]:
    """A push under way for ``seconds`` (``started`` set when it begins)."""

    def push(req: PushRequest) -> PushOutcome:
        started.set()
        time.sleep(seconds)
        return PushOutcome(
            PushStatus.PUSHED, "", np.array([0.0, 0.1, 0.0]), np.zeros(3), "arm0", "retreat"
        )

    return push


def _cfg(service_wait_s: float, max_seconds: float = 30.0) -> AppConfig:
    return AppConfig(
        budget=BudgetConfig(max_seconds=max_seconds, max_pushes=2),
        policy=PolicyConfig(ranker_alone="always"),
        timeouts=TimeoutConfig(service_wait_s=service_wait_s),
        tick_period_s=0.005,
    )


def _run_killing_manipulation(
    tmp_path: Path,
    restart: bool,
    service_wait_s: float,
    trip: bool = False,
    p_wrong: tuple[float, ...] = (0.9, 0.2),
) -> tuple[RunResult, list[str], float]:
    """A run whose manipulation node dies 0.3 s into the first push (and, with ``restart``,
    comes back 0.5 s later); the arm's calls after the death; the run's seconds after it."""
    bus = Bus()
    arm, started = Arm(), threading.Event()
    world = FakeWorld(p_wrong=[list(p_wrong)])
    marks: dict[str, Any] = {}
    try:
        with world_without_manipulation(bus.hub, world, arm) as ft:
            man_s = bus.peer()
            nodes = [serve_manipulation(man_s, slow_push(started, 3.0))]

            def kill() -> None:
                assert started.wait(20.0)
                time.sleep(0.3)
                if trip:
                    publish_wrench(ft, 80.0)
                marks["log"], marks["t"] = len(arm.log), time.monotonic()
                man_s.close()  # the manipulation process dies mid-push
                if restart:
                    time.sleep(0.5)
                    nodes.append(serve_manipulation(bus.peer(), slow_push(threading.Event(), 0.0)))

            t = threading.Thread(target=kill)
            t.start()
            result = run_tree(bus.peer(), _cfg(service_wait_s), tmp_path)
            ended = time.monotonic()
            t.join()
            for n in nodes:
                n.close()
    finally:
        bus.close()
    return result, arm.log[marks["log"] :], ended - marks["t"]


def test_manipulation_dead_mid_push_sends_the_arm_home_and_fails_the_run(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # both segments doubtful: after the first push is lost the tree waits to push the second
    result, after, seconds = _run_killing_manipulation(tmp_path, False, 1.5, p_wrong=(0.9, 0.8))
    # the tree stopped what the dead service may have left moving, released its own stop,
    # sent the arm home; then the run failed (every arm stopped, at home)
    assert after[:3] == ["stop", "resume", "home arm0"], after
    assert "resume" not in after[3:]
    assert "manipulation node left the bus" in result.failure, result
    assert "not back within 1.5 s" in result.failure
    assert result.verdict.startswith("failed: the manipulation node")
    assert seconds < 1.5 + 3.0  # it fails once the node has been away service_wait_s
    assert exit_status(result) == 1
    end = load_run(tmp_path / "run.jsonl")[-1]
    assert end["kind"] == "end" and end["verdict"] == result.verdict
    assert end["metrics"]["verdict"] == result.verdict  # the report says so too


def test_manipulation_back_after_dying_mid_push_the_arm_went_home_and_the_run_goes_on(
    tmp_path: Path,
) -> None:
    # both segments doubtful: the second push waits for the node and goes to the new one
    result, after, _ = _run_killing_manipulation(tmp_path, True, 5.0, p_wrong=(0.9, 0.8))
    assert "manipulation node" not in result.verdict, result
    assert after[:3] == ["stop", "resume", "home arm0"], after
    assert not result.failure and not result.verdict.startswith("failed"), result
    assert exit_status(result) == 0


def test_after_a_guard_trip_the_arm_stays_stopped_even_when_manipulation_dies(
    tmp_path: Path,
) -> None:
    result, after, _ = _run_killing_manipulation(tmp_path, False, 5.0, trip=True)
    assert "stop" in after and "resume" not in after, after
    assert not [c for c in after if c.startswith("home")], after
    assert result.verdict.startswith("stopped: unexpected wrench"), result.verdict
    assert exit_status(result) == 1


def test_a_run_that_ends_while_a_service_is_gone_fails(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Perception dies during a push and does not come back; the time budget ends the tree
    (before a leaf gives up waiting for it), so the tree's own verdict is "out of time"."""
    bus = Bus()
    arm, started = Arm(), threading.Event()
    world = FakeWorld(p_wrong=[[0.9, 0.2]])
    try:
        perc_s = bus.peer()
        with world_without_manipulation(bus.hub, world, arm, perc_s):
            man = serve_manipulation(bus.hub, slow_push(started, 0.3))

            def kill() -> None:
                assert started.wait(20.0)
                perc_s.close()

            t = threading.Thread(target=kill)
            t.start()
            cfg = _cfg(service_wait_s=60.0, max_seconds=3.0)
            result = run_tree(bus.peer(), cfg, tmp_path)
            t.join()
            man.close()
    finally:
        bus.close()
    assert result.failure.startswith("the perception node left the bus"), result
    assert "(the tree ended: out of time" in result.verdict
    assert exit_status(result) == 1


def test_send_arm_home_after_a_trip_only_stops(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    arm = Arm()
    node = NodeHandle(a, Node.ARM)
    for name, fn in (("stop", arm.stop), ("resume", arm.resume), ("home", arm.home)):
        node.serve(name, fn, ArmRequest)
    time.sleep(0.3)
    cfg = _cfg(1.0)
    monitor = WrenchMonitor(40.0)
    monitor.update(120.0)
    assert "left stopped" in send_arm_home(b, cfg, monitor, ["arm0"])
    assert arm.log == ["stop"]
    fine = dataclasses.replace(monitor, tripped="", force_N=0.0)
    assert "sent arm0, arm1 home" in send_arm_home(b, cfg, fine, ["arm0", "arm1"])
    assert arm.log == ["stop", "stop", "resume", "home arm0", "home arm1"]
    node.close()


def test_exit_status() -> None:
    ok = RunResult("every segment is confident", {}, None, None, "SUCCESS")
    assert exit_status(ok) == 0
    assert exit_status(dataclasses.replace(ok, failure="the perception node left")) == 1
    assert exit_status(dataclasses.replace(ok, interrupted=True, failure="x")) == 130


@pytest.mark.sim
@pytest.mark.slow
def test_in_the_twin_an_arm_left_mid_push_by_a_dead_manipulation_node_goes_home(
    tmp_path: Path,
) -> None:
    """The real driver node (its stop latch) and the twin's arm: the manipulation node dies
    while its push moves the arm; the tree stops the arm, resumes it and sends it home."""
    from behaviours.wiring import serve_manipulation as serve_manip
    from behaviours.wiring import serve_perception
    from hw.node import DriverNode
    from sim.scene import load_scene
    from sim.twin import HOME_Q, Twin

    twin = Twin(load_scene(Path(__file__).parent / "tiny_scene.yaml"))
    twin.start()
    bus = Bus()
    base = _cfg(service_wait_s=2.0, max_seconds=60.0)
    cfg = dataclasses.replace(
        base,
        budget=BudgetConfig(max_seconds=60.0, max_pushes=1),
        policy=PolicyConfig(),  # the ranker alone is not trusted: the doubtful box is pushed
        workspace=base.workspace.on_table(float(twin.config.table_top_z_m)),
    )
    seen: dict[str, Any] = {}
    try:
        with ExitStack() as stack:
            stack.enter_context(DriverNode(bus.hub, twin.head, [twin.arm], twin.ft))
            stack.enter_context(serve_perception(bus.peer(), cfg=cfg))
            man_s = bus.peer()
            stack.enter_context(serve_manip(man_s, cfg=cfg))

            def kill_mid_push() -> None:
                # kill it once the push has the arm moving away from home (not after a fixed
                # delay: on a loaded machine the arm may still be at home then)
                end = time.monotonic() + 50.0
                while time.monotonic() < end:
                    st = twin.arm.state()
                    if st.moving and not np.allclose(st.q, HOME_Q, atol=0.1):
                        break
                    time.sleep(0.01)
                seen["q"] = twin.arm.state().q.copy()
                man_s.close()

            t = threading.Thread(target=kill_mid_push)
            t.start()
            result = run_tree(bus.peer(), cfg, tmp_path)
            t.join()
            q_end = twin.arm.state().q
    finally:
        bus.close()
        twin.close()
    assert "q" in seen, "the arm never moved"
    assert not np.allclose(seen["q"], HOME_Q, atol=0.05)  # it was away when the node died
    np.testing.assert_allclose(q_end, HOME_Q, atol=0.02)  # and is home now
    assert "manipulation node left the bus" in result.failure, result
    assert exit_status(result) == 1
