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
import pytest
from bh_fakes import FakeWorld, publish_wrench

from behaviours.commands.explore import exit_status
from behaviours.config import AppConfig, BudgetConfig, PolicyConfig, TimeoutConfig
from behaviours.leaves import WrenchMonitor
from behaviours.recorder import load_run
from behaviours.run_watch import send_arm_home
from behaviours.wiring import RunResult, run_tree
from bus.errors import InputError
from bus.keys import Node
from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus
from bus.messages import Ack, ArmRequest, CaptureRequest, CartesianMove, MoveOutcome, MoveStatus
from bus.node import NodeHandle
from bus.perception_msgs import (
    PushTrackPhase,
    PushTrackRequest,
    RankRequest,
    ResegmentCommand,
    SegmentRequest,
)
from bus.session import BusConfig, free_loopback_endpoint, open_session

pytestmark = pytest.mark.usefixtures("clean_blackboard")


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


@pytest.mark.slow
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
    # it failed on the lost node, not at the end of the time budget (a wall-clock bound
    # closer than that fails at load: 6.5 s against 4.5 at load 19 on 2 cores)
    assert seconds < _cfg(1.5).budget.max_seconds
    assert exit_status(result) == 1
    end = load_run(tmp_path / "run.jsonl")[-1]
    assert end["kind"] == "end" and end["verdict"] == result.verdict
    assert end["metrics"]["verdict"] == result.verdict  # the report says so too


@pytest.mark.slow
def test_manipulation_back_after_dying_mid_push_the_arm_went_home_and_the_run_goes_on(
    tmp_path: Path,
) -> None:
    # both segments doubtful: the second push waits for the node and goes to the new one
    result, after, _ = _run_killing_manipulation(tmp_path, True, 5.0, p_wrong=(0.9, 0.8))
    assert "manipulation node" not in result.verdict, result
    assert after[:3] == ["stop", "resume", "home arm0"], after
    assert not result.failure and not result.verdict.startswith("failed"), result
    assert exit_status(result) == 0


@pytest.mark.slow
def test_after_a_guard_trip_the_arm_stays_stopped_even_when_manipulation_dies(
    tmp_path: Path,
) -> None:
    result, after, _ = _run_killing_manipulation(tmp_path, False, 5.0, trip=True)
    assert "stop" in after and "resume" not in after, after
    assert not [c for c in after if c.startswith("home")], after
    assert result.verdict.startswith("stopped: unexpected wrench"), result.verdict
    assert exit_status(result) == 1


@pytest.mark.slow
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


@pytest.mark.slow
def test_a_push_stopped_by_someone_else_ends_the_run_and_nothing_pushes_again(
    tmp_path: Path,
) -> None:
    """An operator's ``arm/stop`` ends a push ``STOPPED``: the run ends there, with a verdict
    saying so (before: the verdict could not be written, the push counted as failed and the
    tree pushed the next segment, its request releasing the operator's stop)."""
    bus = Bus()
    arm = Arm()
    world = FakeWorld(p_wrong=[[0.9, 0.8]])
    pushes: list[PushRequest] = []

    def stopped_push(req: PushRequest) -> PushOutcome:
        pushes.append(req)
        # as the manipulation service's retry layer used to pass it on: the prefix stacked
        return PushOutcome(
            PushStatus.STOPPED,
            "stopped: stopped during push",
            np.zeros(3),
            np.zeros(3),
            "arm0",
            "push",
        )

    try:
        with world_without_manipulation(bus.hub, world, arm):
            man = serve_manipulation(bus.hub, stopped_push)
            result = run_tree(bus.peer(), _cfg(5.0), tmp_path)
            man.close()
    finally:
        bus.close()
    assert len(pushes) == 1
    assert result.verdict.startswith("stopped: push of segment"), result.verdict
    assert "stopped during push" in result.verdict
    assert result.verdict.count("stopped:") == 1, result.verdict  # said once
    assert exit_status(result) == 1
    assert load_run(tmp_path / "run.jsonl")[-1]["verdict"] == result.verdict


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
    from sim.panda import HOME_Q
    from sim.scene_file import load_scene
    from sim.twin import Twin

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


# ------------------------------------------------------------------ every node, on the twin


class TwinRig:
    """The twin behind the real driver node, perception, manipulation and (with ``person``)
    the dialog service with a scripted person, each node on its own session so that a test
    can kill one (close its session: its process died) and start it again."""

    def __init__(self, cfg: AppConfig, person: bool = False) -> None:
        from sim.scene_file import load_scene
        from sim.twin import Twin

        self.twin = Twin(load_scene(Path(__file__).parent / "tiny_scene.yaml"))
        self.twin.start()
        self.bus = Bus()
        self.cfg = dataclasses.replace(
            cfg,
            person=person,
            workspace=cfg.workspace.on_table(float(self.twin.config.table_top_z_m)),
        )
        self._stack = ExitStack()
        self.drivers: list[Any] = []
        self.driver_session: Any = None
        self.people: list[Person] = []
        self.dialog_session: Any = None
        self.start_driver()
        from behaviours.wiring import serve_manipulation as serve_manip
        from behaviours.wiring import serve_perception

        self._stack.enter_context(serve_perception(self.bus.peer(), cfg=self.cfg))
        if self.cfg.budget.may_push():
            self._stack.enter_context(serve_manip(self.bus.peer(), cfg=self.cfg))
        if person:
            self.start_dialog(Person())

    def start_driver(self) -> Any:
        """The driver node (head, arm, force-torque sensor of the twin) on a new session."""
        from hw.node import DriverNode

        self.driver_session = self.bus.peer()
        twin = self.twin
        node = DriverNode(self.driver_session, twin.head, [twin.arm], twin.ft)
        self.drivers.append(node)
        return node

    def kill_driver(self) -> None:
        """The driver's process dies: its session drops (no reply leaves it any more) and the
        arm halts where it is, as a Panda does when its controller is gone."""
        self.driver_session.close()
        self.twin.arm.stop()
        self.drivers[-1].close()

    def start_dialog(self, person: Person) -> None:
        """The dialog service, typed, with ``person`` at its terminal, on a new session."""
        from behaviours.wiring import serve_dialog

        self.people.append(person)
        self.dialog_session = self.bus.peer()
        self._stack.enter_context(
            serve_dialog(
                self.dialog_session, self.cfg.robot, stdin=person.keys, stdout=person.screen
            )
        )

    def run(self, report_dir: Path, lines: list[str] | None = None) -> RunResult:
        return run_tree(
            self.bus.peer(), self.cfg, report_dir, None if lines is None else lines.append
        )

    def close(self) -> None:
        try:
            self._stack.close()
            for d in self.drivers:
                d.close()
            for p in self.people:
                p.close()
        finally:
            self.bus.close()
            self.twin.close()


class Person:
    """A scripted person at a terminal: what they type (``type``), what the robot printed."""

    def __init__(self, *lines: str) -> None:
        import io
        import os

        r, w = os.pipe()
        self.keys = os.fdopen(r, "r")
        self._typing = os.fdopen(w, "w")
        self.screen = io.StringIO()
        for line in lines:
            self.type(line)

    def type(self, line: str) -> None:
        self._typing.write(line + "\n")
        self._typing.flush()

    def asked(self) -> bool:
        """Whether the robot has asked something."""
        return "robot: " in self.screen.getvalue()

    def close(self) -> None:
        for f in (self._typing, self.keys):
            try:
                f.close()
            except OSError:
                pass


def _wait(condition: Callable[[], bool], timeout_s: float = 60.0, what: str = "") -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what or condition}")
        time.sleep(0.01)


def _session_cfg(service_wait_s: float) -> AppConfig:
    """A session that asks the person at once (every segment doubtful), with no pushes."""
    return AppConfig(
        budget=BudgetConfig(max_seconds=90.0, max_pushes=0, max_questions=4),
        policy=PolicyConfig(confident_below=0.0, ask_above=0.0),
        timeouts=TimeoutConfig(service_wait_s=service_wait_s),
        tick_period_s=0.01,
    )


def _run_killing_dialog(
    tmp_path: Path, restart: bool, service_wait_s: float
) -> tuple[RunResult, TwinRig, list[str]]:
    """A session whose dialog node dies while it waits for the person's answer (and, with
    ``restart``, comes back with a person who says "yes")."""
    rig = TwinRig(_session_cfg(service_wait_s), person=True)
    first = rig.people[0]
    lines: list[str] = []

    def kill() -> None:
        _wait(first.asked, what="the first question")  # asked: the ask is in flight
        rig.dialog_session.close()  # the dialog process dies while the person thinks
        if restart:
            time.sleep(1.0)
            rig.start_dialog(Person("yes"))

    t = threading.Thread(target=kill)
    t.start()
    try:
        result = rig.run(tmp_path, lines)
    finally:
        t.join()
    return result, rig, lines


@pytest.mark.sim
@pytest.mark.slow
def test_a_session_whose_dialog_node_comes_back_asks_again_and_ends_well(tmp_path) -> None:  # type: ignore[no-untyped-def]
    result, rig, lines = _run_killing_dialog(tmp_path, restart=True, service_wait_s=30.0)
    try:
        second = rig.people[1]
        assert second.asked(), lines  # the new dialog node asked the question again
        assert "user: yes" in second.screen.getvalue()
        assert any("the person confirmed the scene" in ln for ln in lines), lines
        said = "the person confirmed the scene (every segment is confident)"
        assert result.verdict == said, (result, lines)  # the terminal's last line prints it
        assert result.metrics["verdict"] == said  # metrics.json: the same words
        assert not result.failure and exit_status(result) == 0
        assert result.metrics["questions"] >= 1
    finally:
        rig.close()


@pytest.mark.sim
@pytest.mark.slow
def test_a_session_whose_dialog_node_dies_for_good_fails_with_the_arm_stopped(tmp_path) -> None:  # type: ignore[no-untyped-def]
    result, rig, lines = _run_killing_dialog(tmp_path, restart=False, service_wait_s=2.0)
    try:
        assert "the dialog node left the bus" in result.failure, (result, lines)
        assert "dialog node" in result.verdict and result.verdict.startswith("failed"), result
        assert exit_status(result) == 1
        # the run stopped every arm on its way out: the driver holds it stopped, not moving
        assert rig.drivers[-1].stopped("arm0")
        assert not rig.twin.arm.state().moving
        end = load_run(tmp_path / "run.jsonl")[-1]
        assert end["kind"] == "end" and "dialog node" in end["verdict"]
    finally:
        rig.close()


def _push_cfg(service_wait_s: float, max_pushes: int = 2) -> AppConfig:
    base = _cfg(service_wait_s=service_wait_s, max_seconds=120.0)
    return dataclasses.replace(
        base,
        budget=BudgetConfig(max_seconds=120.0, max_pushes=max_pushes),
        policy=PolicyConfig(),  # the ranker alone is not trusted: every box is pushed
    )


def _crawl(twin: Any, mps: float = 0.03) -> None:
    """Every move of ``twin``'s arm at ``mps`` at most, so that the arm is still moving away
    when a test's thread acts on it, however late a loaded machine runs that thread."""
    move = twin.arm.move
    twin.in_move = threading.Event()  # set while a (crawling) Cartesian move runs
    twin.near_table = threading.Event()  # set while that move's waypoints are all near the table
    top = twin.config.table_top_z_m

    def crawling(req: CartesianMove) -> MoveOutcome:
        twin.in_move.set()
        if float(np.max(req.waypoints_world[:, 2])) < top + 0.10:  # a push's lower or push stage
            twin.near_table.set()
        try:
            return move(dataclasses.replace(req, speed_mps=min(req.speed_mps, mps)))
        finally:
            twin.in_move.clear()
            twin.near_table.clear()

    twin.arm.move = crawling


def _away_and_moving(twin: Any) -> bool:
    from sim.panda import HOME_Q

    st = twin.arm.state()
    in_move = getattr(twin, "in_move", None)  # with _crawl: in a Cartesian move, not going home
    crawling = in_move is None or in_move.is_set()
    return bool(crawling and st.moving and not np.allclose(st.q, HOME_Q, atol=0.1))


@pytest.mark.sim
@pytest.mark.slow
def test_a_driver_node_back_after_dying_mid_push_gets_the_arm_home_and_the_run_goes_on(
    tmp_path: Path,
) -> None:
    """The driver node dies while a push moves the arm (the arm halts above the table, the
    push fails) and comes back 3 s later: the tree sends the arm home, the next push waits
    for the driver, and the run ends well."""
    from sim.panda import HOME_Q

    rig = TwinRig(_push_cfg(service_wait_s=30.0))
    _crawl(rig.twin)
    seen: dict[str, Any] = {}
    homes: list[float] = []
    home = rig.twin.arm.home

    def counted_home() -> MoveOutcome:
        homes.append(time.monotonic())
        return home()

    rig.twin.arm.home = counted_home  # type: ignore[method-assign]
    lines: list[str] = []

    def kill() -> None:
        # in the push's lower or push stage: a kill during the lift or retreat comes after
        # the objects moved, and the push is then done, not failed
        _wait(
            lambda: rig.twin.near_table.is_set() and _away_and_moving(rig.twin),
            what="the arm moving near the table in a push",
        )
        rig.kill_driver()
        _wait(lambda: not rig.twin.arm.state().moving, what="the arm to halt")
        seen["halted"] = rig.twin.arm.state().T_world_ee[:3, 3].copy()
        seen["q_halted"] = rig.twin.arm.state().q.copy()
        time.sleep(3.0)
        seen["before_restart"] = rig.twin.arm.state().T_world_ee[:3, 3].copy()
        seen["restart"] = time.monotonic()
        rig.start_driver()

    t = threading.Thread(target=kill)
    t.start()
    try:
        result = rig.run(tmp_path, lines)
        t.join()
        q_end = rig.twin.arm.state().q
    finally:
        t.join()
        rig.close()
    # nothing moved the arm while its driver was away
    np.testing.assert_allclose(seen["before_restart"], seen["halted"], atol=1e-3)
    assert not np.allclose(seen["q_halted"], HOME_Q, atol=0.05)  # it halted away from home
    assert any("FAIL Push" in ln for ln in lines), lines
    # back: the tree sent the arm home (before any new push moved it)
    assert any("driver node is back" in ln and "sent arm0 home" in ln for ln in lines), "\n".join(
        lines
    )
    assert [h for h in homes if h > seen["restart"]], "the arm was never sent home"
    assert not result.failure and exit_status(result) == 0, (result, lines)
    np.testing.assert_allclose(q_end, HOME_Q, atol=0.02)


@pytest.mark.sim
@pytest.mark.slow
def test_a_driver_node_dead_for_good_mid_push_fails_the_run_naming_it(tmp_path: Path) -> None:
    """The driver node dies while a push moves the arm and stays away: the run fails, exit 1,
    the verdict names its nodes; the arm halted where it was and nothing moved it since."""
    rig = TwinRig(_push_cfg(service_wait_s=2.0))
    _crawl(rig.twin)
    seen: dict[str, Any] = {}
    lines: list[str] = []

    def kill() -> None:
        _wait(lambda: _away_and_moving(rig.twin), what="the arm moving in a push")
        rig.kill_driver()
        _wait(lambda: not rig.twin.arm.state().moving, what="the arm to halt")
        seen["halted"] = rig.twin.arm.state().T_world_ee[:3, 3].copy()

    t = threading.Thread(target=kill)
    t.start()
    try:
        result = rig.run(tmp_path, lines)
        t.join()
        rig.twin.run_for(0.5)  # time passes: nothing moves it
        at_end = rig.twin.arm.state()
    finally:
        t.join()
        rig.close()
    assert "head, arm and ft nodes left the bus" in result.failure, (result, lines)
    assert "were not back within 2 s" in result.failure
    assert result.verdict.startswith("failed: the head, arm and ft nodes"), result.verdict
    assert exit_status(result) == 1
    assert not at_end.moving
    np.testing.assert_allclose(at_end.T_world_ee[:3, 3], seen["halted"], atol=1e-3)
    end = load_run(tmp_path / "run.jsonl")[-1]
    assert end["kind"] == "end" and "arm" in end["verdict"]


@pytest.mark.sim
@pytest.mark.slow
def test_a_time_budget_that_ends_mid_push_sends_the_arm_home(tmp_path: Path) -> None:
    """The run's time runs out while a push moves the arm: the push leaf's cancel stops the
    arm (the stop latches), the tree waits for manipulation to end the push, releases its own
    stop and sends the arm home (before: the arm was left where the stop caught it, above the
    table, held stopped)."""
    import py_trees as pt

    from behaviours import blackboard as bbk
    from sim.panda import HOME_Q

    rig = TwinRig(_push_cfg(service_wait_s=30.0))
    _crawl(rig.twin)
    seen: dict[str, Any] = {}
    lines: list[str] = []

    def spend_the_budget() -> None:
        _wait(lambda: _away_and_moving(rig.twin), what="the arm moving in a push")
        seen["q"] = rig.twin.arm.state().q.copy()
        # the run started long enough ago for its time to be up at the next tick
        pt.blackboard.Blackboard.set(
            bbk.STARTED_S, time.monotonic() - rig.cfg.budget.max_seconds - 1.0
        )

    t = threading.Thread(target=spend_the_budget)
    t.start()
    try:
        result = rig.run(tmp_path, lines)
        t.join()
        q_end = rig.twin.arm.state().q
        latched = rig.drivers[-1].stopped("arm0")
    finally:
        t.join()
        rig.close()
    assert not np.allclose(seen["q"], HOME_Q, atol=0.05)  # the push had the arm away
    np.testing.assert_allclose(q_end, HOME_Q, atol=0.02)  # and it is home, out of view
    assert not latched  # the tree released its own stop
    assert result.verdict.startswith("out of time"), result.verdict
    assert "the push under way was stopped during its" in result.verdict, result.verdict
    assert "sent arm0 home" in result.verdict
    assert not result.failure and exit_status(result) == 0
    end = load_run(tmp_path / "run.jsonl")[-1]
    assert end["verdict"] == result.verdict == end["metrics"]["verdict"]


class Perception:
    """One perception process: it knows only the scenes and push sessions it made itself, as
    the real service does (a process that comes back has lost them)."""

    def __init__(self, world: FakeWorld) -> None:
        self.world, self.known, self.calls = world, set[str](), list[str]()

    def segment(self, req: SegmentRequest) -> Any:
        msg = self.world.segment(req)
        self.known.add(msg.scene_id)
        self.calls.append(f"segment {msg.scene_id}")
        return msg

    def rank(self, req: RankRequest) -> Any:
        self.calls.append(f"rank {req.scene_id}")
        if req.scene_id not in self.known:
            raise InputError(f"unknown scene_id {req.scene_id!r}; known: {sorted(self.known)}")
        return self.world.rank(req)

    def resegment(self, cmd: ResegmentCommand) -> Any:
        if cmd.scene_id not in self.known:
            raise InputError(f"unknown scene_id {cmd.scene_id!r}")
        return self.world.resegment(cmd)

    def track(self, req: PushTrackRequest) -> Any:
        self.calls.append(f"track {req.phase.value}")
        reply = self.world.track(req)
        if req.phase is PushTrackPhase.BEGIN:
            self.known.add(reply.session_id)
        elif req.session_id not in self.known:
            raise InputError(f"unknown push session {req.session_id!r}")
        return reply

    def serve(self, session: Any) -> NodeHandle:
        node = NodeHandle(session, Node.PERCEPTION)
        node.serve("segment", self.segment, SegmentRequest)
        node.serve("rank", self.rank, RankRequest)
        node.serve("resegment", self.resegment, ResegmentCommand)
        node.serve("push_track", self.track, PushTrackRequest)
        return node


@pytest.mark.slow
def test_a_perception_node_that_comes_back_mid_run_has_the_view_segmented_again(
    tmp_path: Path,
) -> None:
    """Perception dies while the arm pushes and a new process takes its place before the push
    ends (no timing race: the push itself waits for the new node). The new node knows none of
    the old scenes: the round's 'Rank again' fails on the old scene, 'Segment the view again'
    segments and ranks a new one, and the run ends well on it."""
    bus = Bus()
    world = FakeWorld(p_wrong=[[0.9, 0.2], [0.1, 0.1]])
    first = Perception(world)
    first_s = bus.peer()
    nodes = [first.serve(first_s)]
    second = Perception(world)
    try:
        with ExitStack() as stack:
            head = stack.enter_context(NodeHandle(bus.hub, Node.HEAD))
            head.serve("capture", world.capture, CaptureRequest)
            arm = stack.enter_context(NodeHandle(bus.hub, Node.ARM))
            for name, fn in (("stop", world.stop), ("resume", world.resume), ("home", world.home)):
                arm.serve(name, fn, ArmRequest)
            stack.enter_context(NodeHandle(bus.hub, Node.FT)).publisher("wrench")

            def push(req: PushRequest) -> PushOutcome:
                first_s.close()  # the perception process dies while the arm moves …
                nodes.append(second.serve(bus.peer()))  # … and another takes its place
                return world.push(req)

            stack.enter_context(serve_manipulation(bus.hub, push))
            time.sleep(0.3)
            cfg = dataclasses.replace(
                _cfg(service_wait_s=10.0), budget=BudgetConfig(max_seconds=30.0, max_pushes=1)
            )
            result = run_tree(bus.peer(), cfg, tmp_path)
    finally:
        for n in nodes:
            n.close()
        bus.close()

    assert len(world.pushes) == 1
    assert first.calls == ["segment scene-1", "rank scene-1", "track begin"], first.calls
    # the new node: the push's tracking session is lost, then the round ranks the old scene
    # (tried again, as every perception call is), then segments the view and ranks that
    tries = TimeoutConfig().retries + 1
    assert second.calls == [
        "track after",
        *["rank scene-1"] * tries,
        "segment scene-2",
        "rank scene-2",
    ], second.calls
    assert not result.failure and not result.verdict.startswith("failed"), result
    names = {n["id"]: n["name"] for n in load_run(tmp_path / "run.jsonl")[0]["nodes"]}
    ended = {}  # last status of each node that finished
    for rec in load_run(tmp_path / "run.jsonl"):
        for node_id, (status, _) in rec.get("status", {}).items():
            if status in ("S", "F"):
                ended[names[int(node_id)]] = status
    assert ended["Rank again"] == "F" and ended["Segment again"] == "S"
    assert ended["Rank the new segments"] == "S" and ended["Ranked again"] == "S"
