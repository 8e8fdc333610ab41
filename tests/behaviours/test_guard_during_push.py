"""The tree's wrench guard during every stage of a push, on the twin, through the whole run:
a spoofed 120 N reading on ``ft/wrench`` while the n-th move of the push is in motion ends
the push in that stage — the arm holds within a control period of the stop, nothing more is
sent to it, no push is counted, and the run fails saying why (the bus-level stop of each
stage is ``tests/manipulation/test_stop_during_push.py``)."""

from __future__ import annotations

import dataclasses
import re
import threading
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from behaviours.commands.explore import exit_status
from behaviours.config import AppConfig, BudgetConfig, PolicyConfig, TimeoutConfig
from behaviours.recorder import load_run
from behaviours.wiring import run_tree, serve_perception
from bus.keys import Node, key
from bus.messages import CartesianMove, MoveOutcome, Wrench
from bus.node import NodeHandle, Publisher
from bus.session import open_loopback_group
from manipulation.service import ManipulationServiceConfig, run_manipulation_service

pytestmark = [pytest.mark.sim, pytest.mark.slow, pytest.mark.usefixtures("clean_blackboard")]

HERE = Path(__file__).parent
STAGES = ("approach", "lower", "push", "lift", "retreat")
CRAWL_MPS = 0.01  # the n-th move's speed: seconds of motion for the trip to land in
SPOOFED_N = 120.0


def _trip_during_move(tmp_path: Path, n: int) -> dict[str, Any]:
    """A run on the tiny scene whose guard is tripped (a spoofed reading) once the n-th
    move of the first push is in motion; what was seen."""
    from hw.node import DriverNode
    from sim.scene_file import load_scene
    from sim.twin import Twin

    twin = Twin(load_scene(HERE / "tiny_scene.yaml"))
    twin.start()
    started: list[tuple[float, CartesianMove | None]] = []
    stops: list[tuple[float, np.ndarray]] = []
    move, home, stop = twin.arm.move, twin.arm.home, twin.arm.stop

    def recording_move(req: CartesianMove) -> MoveOutcome:
        if len(started) + 1 == n:
            req = dataclasses.replace(req, speed_mps=CRAWL_MPS)
        started.append((time.monotonic(), req))
        return move(req)

    def recording_home() -> MoveOutcome:
        started.append((time.monotonic(), None))
        return home()

    def recording_stop() -> None:
        stop()
        stops.append((time.monotonic(), twin.arm.state().T_world_ee[:3, 3].copy()))

    twin.arm.move = recording_move  # type: ignore[method-assign]
    twin.arm.home = recording_home  # type: ignore[method-assign]
    twin.arm.stop = recording_stop  # type: ignore[method-assign]
    cfg = AppConfig(
        budget=BudgetConfig(max_seconds=120.0, max_pushes=1),
        policy=PolicyConfig(),  # the ranker alone is not trusted: the doubtful box is pushed
        timeouts=TimeoutConfig(service_wait_s=30.0),
        tick_period_s=0.01,
    )
    cfg = dataclasses.replace(
        cfg, workspace=cfg.workspace.on_table(float(twin.config.table_top_z_m))
    )
    seen: dict[str, Any] = {"started": started, "stops": stops, "dt_s": twin.dt_s}
    sessions = open_loopback_group(5)
    drv, perc, man, spoof, tree = sessions
    try:
        with ExitStack() as stack:
            stack.enter_context(DriverNode(drv, twin.head, [twin.arm], twin.ft))
            stack.enter_context(serve_perception(perc, cfg=cfg))
            handle = stack.enter_context(NodeHandle(man, Node.MANIPULATION))
            run_manipulation_service(
                handle, ManipulationServiceConfig(retry=cfg.manipulation.retry)
            )
            liar = Publisher(spoof, key(Node.FT, "wrench"))
            stack.callback(liar.close)

            def trip() -> None:
                end = time.monotonic() + 90.0
                while time.monotonic() < end and not (
                    len(started) >= n and twin.arm.state().moving
                ):
                    time.sleep(0.001)
                seen["tripped_at"] = time.monotonic()
                liar.put(Wrench(np.array([0.0, 0.0, SPOOFED_N]), np.zeros(3), time.time()))

            t = threading.Thread(target=trip, daemon=True)
            t.start()
            seen["result"] = run_tree(tree, cfg, tmp_path)
            t.join()
            twin.run_for(0.5)  # settling included
            seen["after"] = twin.arm.state().T_world_ee[:3, 3].copy()
    finally:
        for s in sessions:
            s.close()
        twin.close()
    return seen


def _moves(started: list[tuple[float, CartesianMove | None]]) -> list[str]:
    return [
        "home"
        if m is None
        else f"{len(m.waypoints_world)} wp at {m.speed_mps} m/s" + " guarded" * m.guarded
        for _, m in started
    ]


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_a_guard_trip_ends_the_push_in_every_stage(tmp_path: Path, n: int) -> None:
    """The trip comes while the n-th move of the push is in motion (on the tiny scene a push
    is approach, lower, push, lift, retreat; the planner may fold the lowering into the
    approach, so the stage is read from what the run says, not assumed from n)."""
    seen = _trip_during_move(tmp_path, n)
    result, started, stops = seen["result"], seen["started"], seen["stops"]
    assert "tripped_at" in seen and len(started) >= n, _moves(started)
    # the run stopped on the wrench and says so, naming the stage the push was in
    assert result.verdict.startswith(f"stopped: unexpected wrench: |F| = {SPOOFED_N:.1f} N")
    stage = re.search(r"the push under way was stopped during its (\w+)", result.verdict)
    assert stage and stage.group(1) in STAGES, result.verdict
    assert exit_status(result) == 1
    assert result.metrics["pushes"] == 0  # no push completed, none counted
    end = load_run(tmp_path / "run.jsonl")[-1]
    assert end["verdict"] == result.verdict
    # nothing was sent to the arm after the trip: no retry, no lift, no home
    # (a guarded move may end on contact just before the stop lands: the next one has
    # started then, and is the one stopped)
    assert len(started) in (n, n + 1), f"moves sent after the trip: {_moves(started)}"
    # the arm got its stop, and held: once stopped it moved less than one physics step (the
    # control period) at its speed, settling included
    (t_stop, at_stop), *_ = [(t, p) for t, p in stops if t >= seen["tripped_at"]]
    speed = max(float(m.speed_mps) for _, m in started if m is not None)
    moved = float(np.linalg.norm(seen["after"] - at_stop))
    # (pytest -s shows the figures docs/safety.md quotes)
    print(
        f"guard trip in the {stage.group(1)}: arm stopped "
        f"{(t_stop - seen['tripped_at']) * 1e3:.0f} ms after the reading was sent, "
        f"moved {moved * 1e3:.3f} mm after it (bound {speed * seen['dt_s'] * 1e3:.2f} mm)"
    )
    assert moved <= speed * seen["dt_s"]
