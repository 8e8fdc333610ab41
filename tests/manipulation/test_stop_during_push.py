"""A stop ends a push at once, in every stage, on the twin over the bus: nothing retries it,
the arm holds within a control period, and a move that outlived its caller never runs."""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable

import numpy as np
import pytest

from bus.keys import Node, key
from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus
from bus.messages import Ack, ArmRequest, CartesianMove, MoveOutcome, MoveStatus
from bus.node import NodeHandle, wait_for
from bus.rpc import Client
from bus.session import open_loopback_group
from manipulation.planner import PushConfig
from manipulation.service import ManipulationServiceConfig, run_manipulation_service

pytestmark = pytest.mark.sim

STAGES = ("approach", "lower", "push", "retreat")
CRAWL_MPS = 0.01  # the stopped move's speed: seconds of motion for the stop to land in


def _push_request(twin: object, centre: np.ndarray) -> PushRequest:
    from sim.scene import TABLE_TOP_Z_M

    z = TABLE_TOP_Z_M
    head = twin.head  # type: ignore[attr-defined]
    return PushRequest(
        workspace_min_world=np.array([0.2, -0.5, z]),
        workspace_max_world=np.array([0.9, 0.5, z + 0.5]),
        target_centroid_world=centre,
        target_extent_m=np.array([0.08, 0.08, 0.08]),
        K=head.K.copy(),
        T_world_cam=head.T_world_cam.copy(),
        image_width=640,
        image_height=480,
    )


@pytest.fixture(scope="module")
def rig():  # type: ignore[no-untyped-def]
    """A twin with one box behind the driver node, the manipulation service, a client."""
    from hw.node import DriverNode
    from sim.scene import ObjectSpec, Scene
    from sim.twin import Twin

    scene = Scene((ObjectSpec("pybullet_data:cube_small.urdf", (0.55, 0.05), scale=1.2),), seed=3)
    sessions = open_loopback_group(3)
    drv, man, cli = sessions
    twin = Twin(scene)
    twin.start()
    started: list[tuple[float, CartesianMove | None]] = []
    slow_move = [0]  # the move (1-based) that runs at a crawl, so the stop meets it in motion
    move, home = twin.arm.move, twin.arm.home

    def recording_move(req: CartesianMove) -> MoveOutcome:
        if len(started) + 1 == slow_move[0]:
            req = dataclasses.replace(req, speed_mps=CRAWL_MPS)
        started.append((time.monotonic(), req))
        return move(req)

    def recording_home() -> MoveOutcome:
        started.append((time.monotonic(), None))
        return home()

    twin.arm.move = recording_move  # type: ignore[method-assign]
    twin.arm.home = recording_home  # type: ignore[method-assign]
    node = DriverNode(drv, head=twin.head, arms=[twin.arm], ft=twin.ft, wrench_rate_hz=100.0)
    handle = NodeHandle(man, Node.MANIPULATION)
    # slow stages (a quarter of the default speeds), so every stage is still in motion when
    # the stop comes, however late a loaded machine schedules the thread that sends it
    slow = PushConfig(approach_speed_mps=0.05, guarded_speed_mps=0.0125)
    run_manipulation_service(handle, ManipulationServiceConfig(push=slow))
    wait_for(cli, [Node.ARM, Node.FT, Node.MANIPULATION], 10.0)
    try:
        yield twin, cli, started, scene, slow_move, node
    finally:
        handle.close()
        node.close()
        twin.close()
        for s in sessions:
            s.close()


def _stop_when(
    twin: object, started: list[object], n: int, after_s: float, stop: Callable[[], None]
) -> None:
    """Call ``stop`` ``after_s`` seconds after the ``n``-th move the arm starts is in motion."""
    arm = twin.arm  # type: ignore[attr-defined]

    def watch() -> None:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not (len(started) >= n and arm.state().moving):
            time.sleep(0.001)
        time.sleep(after_s)
        stop()

    threading.Thread(target=watch, daemon=True).start()


def _moves(started: list[tuple[float, CartesianMove | None]]) -> list[str]:
    return [
        "home"
        if m is None
        else f"{len(m.waypoints_world)} wp at {m.speed_mps} m/s" + " guarded" * m.guarded
        for _, m in started
    ]


@pytest.mark.slow
@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_a_stop_ends_the_push_in_every_stage_and_nothing_retries(rig, n: int) -> None:  # type: ignore[no-untyped-def]
    """The stop is sent while the n-th move of the push is in motion (on an empty table a push
    is approach, lower, push, lift, retreat; the planner may fold the lowering into the
    approach, so the stage is read from the outcome, not assumed from n)."""
    twin, cli, started, scene, slow_move, _ = rig
    twin.reset(scene)
    Client(cli, key(Node.ARM, "resume"), Ack).call(ArmRequest("*"), 5.0)  # the last test's stop
    twin.arm.home()
    twin.run_for(0.3)
    T0 = twin.ground_truth().objects[0].T_world_obj
    started.clear()
    slow_move[0] = n
    stopped_at: list[np.ndarray] = []

    stop_acked: list[float] = []

    def stop() -> None:
        Client(cli, key(Node.ARM, "stop"), Ack).call(ArmRequest("*"), 5.0)
        stop_acked.append(time.monotonic())
        stopped_at.append(twin.arm.state().T_world_ee[:3, 3].copy())

    _stop_when(twin, started, n, 0.0, stop)
    out = Client(cli, key(Node.MANIPULATION, "push"), PushOutcome).call(
        _push_request(twin, T0[:3, 3].copy()), 120.0
    )
    assert out.status is PushStatus.STOPPED, out
    assert out.stage in STAGES or out.stage == "lift", out
    assert out.reason.startswith("stopped during") and "stopped: stopped" not in out.reason, out
    # a loaded machine may deliver the stop after the n-th move ended; whatever stage it meets,
    # no move starts once the driver has acknowledged it
    (acked,) = stop_acked
    assert len(started) >= n, _moves(started)
    assert all(t <= acked for t, _ in started), (
        f"a move was sent after the stop: {out}, moves {_moves(started)}"
    )
    n = len(started)
    # the arm holds: once the stop is answered it moves less than one physics step (the
    # control period) at its speed, settling included
    twin.run_for(0.5)
    after = twin.arm.state().T_world_ee[:3, 3]
    (at_stop,) = stopped_at
    speed = max(float(m.speed_mps) for _, m in started if m is not None)
    assert np.linalg.norm(after - at_stop) <= speed * twin.dt_s
    # and anything later is refused while the stop holds
    late = Client(cli, key(Node.ARM, "move"), MoveOutcome).call(
        CartesianMove(np.array([[0.5, 0.0, 0.9]])), 10.0
    )
    assert late.status is MoveStatus.STOPPED
    assert len(started) == n


@pytest.mark.slow
def test_a_push_stopped_in_its_approach_never_reaches_the_object(rig) -> None:  # type: ignore[no-untyped-def]
    twin, cli, started, scene, slow_move, _ = rig
    twin.reset(scene)
    Client(cli, key(Node.ARM, "resume"), Ack).call(ArmRequest("*"), 5.0)  # the last test's stop
    twin.arm.home()
    twin.run_for(0.3)
    T0 = twin.ground_truth().objects[0].T_world_obj
    started.clear()
    slow_move[0] = 1
    _stop_when(
        twin,
        started,
        1,
        0.1,
        lambda: Client(cli, key(Node.ARM, "stop"), Ack).call(ArmRequest("*"), 5.0),
    )
    out = Client(cli, key(Node.MANIPULATION, "push"), PushOutcome).call(
        _push_request(twin, T0[:3, 3].copy()), 120.0
    )
    twin.run_for(0.5)
    T1 = twin.ground_truth().objects[0].T_world_obj
    assert out.status is PushStatus.STOPPED
    assert np.linalg.norm(T1[:3, 3] - T0[:3, 3]) < 0.002  # the box did not move


@pytest.mark.slow
def test_a_stop_while_a_move_is_planned_preempts_it(rig) -> None:  # type: ignore[no-untyped-def]
    twin, _, _, scene, slow_move, _ = rig
    slow_move[0] = 0
    twin.reset(scene)
    twin.arm.home()
    plan = twin.arm.plan
    planning = threading.Event()

    def slow_plan(*args: object) -> object:
        planning.set()
        time.sleep(0.3)
        return plan(*args)

    twin.arm.plan = slow_plan  # type: ignore[method-assign]
    try:
        T0 = twin.arm.state().T_world_ee.copy()
        out: list[MoveOutcome] = []
        t = threading.Thread(
            target=lambda: out.append(twin.arm.move(CartesianMove(np.array([[0.5, 0.1, 0.9]]))))
        )
        t.start()
        assert planning.wait(5.0)
        twin.arm.stop()
        t.join()
    finally:
        twin.arm.plan = plan  # type: ignore[method-assign]
    assert out[0].status is MoveStatus.STOPPED
    twin.run_for(0.3)
    assert np.linalg.norm(twin.arm.state().T_world_ee[:3, 3] - T0[:3, 3]) < 1e-3


@pytest.mark.slow
def test_a_stop_between_pushes_holds_the_next_push(rig) -> None:  # type: ignore[no-untyped-def]
    """Someone stops the arm while no push is under way: the next push does not release it;
    it comes back STOPPED without a move, until whoever stopped the arm resumes it."""
    twin, cli, started, scene, slow_move, node = rig
    twin.reset(scene)
    Client(cli, key(Node.ARM, "resume"), Ack).call(ArmRequest("*"), 5.0)
    twin.arm.home()
    twin.run_for(0.3)
    T0 = twin.ground_truth().objects[0].T_world_obj
    started.clear()
    slow_move[0] = 0
    assert Client(cli, key(Node.ARM, "stop"), Ack).call(ArmRequest("*"), 5.0).ok
    out = Client(cli, key(Node.MANIPULATION, "push"), PushOutcome).call(
        _push_request(twin, T0[:3, 3].copy()), 120.0
    )
    assert out.status is PushStatus.STOPPED, out
    assert started == [] and node.stopped("arm0")
    twin.run_for(0.3)
    assert np.linalg.norm(twin.ground_truth().objects[0].T_world_obj[:3, 3] - T0[:3, 3]) < 0.002
