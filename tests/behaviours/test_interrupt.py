"""Ctrl-C during a push of `interseg explore`: the console says the run was interrupted and
the arm stopped, the push ended there, and nothing reads as a failure of the push."""

from __future__ import annotations

import dataclasses
import logging
import os
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from behaviours.cli import main

pytestmark = [pytest.mark.sim, pytest.mark.slow]

HERE = Path(__file__).parent
CRAWL_MPS = 0.03  # the moves' speed in these runs, m/s
MISLEADING = ("failed", "session closed", "no service answered", "going home")


def _explore_interrupted(
    tmp_path: Path,
    capsys: Any,
    caplog: Any,
    monkeypatch: Any,
    when: Callable[[Any, threading.Event], bool],
    planning_s: float = 0.0,
    sig: int = signal.SIGINT,
) -> tuple[int, str, str]:
    """Run ``interseg explore`` on the tiny scene; Ctrl-C (SIGINT in the main thread) once
    ``when(twin, push_started)`` holds; the exit code, the console (stdout, stderr and the
    log) and stdout alone. ``planning_s``: the push's planning takes this much longer."""
    import manipulation.retry as retry
    import manipulation.service as service
    from sim.arm import TwinArm
    from sim.twin import Twin

    twins: list[Twin] = []
    start = Twin.start

    def start_and_keep(self: Twin) -> None:
        twins.append(self)
        start(self)

    monkeypatch.setattr(Twin, "start", start_and_keep)
    move = TwinArm.move

    def crawling(self: TwinArm, req: Any) -> Any:
        # every move at a crawl, so the arm is still moving away from home when the signal
        # lands, however late a loaded machine runs the thread that sends it
        return move(self, dataclasses.replace(req, speed_mps=min(req.speed_mps, CRAWL_MPS)))

    monkeypatch.setattr(TwinArm, "move", crawling)
    push_started, push_done = threading.Event(), threading.Event()
    push, plan = service.push_with_retries, retry.plan_push

    def pushing(*args: Any, **kwargs: Any) -> Any:
        try:
            return push(*args, **kwargs)
        finally:
            push_done.set()

    def slow_planning(*args: Any, **kwargs: Any) -> Any:
        push_started.set()
        time.sleep(planning_s)
        return plan(*args, **kwargs)

    monkeypatch.setattr(service, "push_with_retries", pushing)
    monkeypatch.setattr(retry, "plan_push", slow_planning)

    def interrupt() -> None:
        end = time.monotonic() + 120.0
        while time.monotonic() < end and not (twins and when(twins[0], push_started)):
            time.sleep(0.005)
        os.kill(os.getpid(), sig)  # a real signal: it also wakes a blocked wait

    caplog.set_level(logging.INFO)
    # Python's own Ctrl-C handler, whatever this process inherited: started in the background
    # without job control (nohup, CI), SIGINT is ignored and Python installs no handler
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    t = threading.Thread(target=interrupt, daemon=True)
    t.start()
    try:
        code = main(
            [
                "explore",
                "--scene",
                str(HERE / "tiny_scene.yaml"),
                "--pushes",
                "1",
                "--seconds",
                "90",
                "--report",
                str(tmp_path / "report"),
                "--quiet",
            ]
        )
        t.join()
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert push_done.wait(20.0)  # the manipulation node has ended the push
    out = capsys.readouterr()
    console = "\n".join(
        [
            out.out,
            out.err,
            *(r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING),
        ]
    )
    return code, console, out.out


def _moving_away(twin: Any, push_started: threading.Event) -> bool:
    from sim.panda import HOME_Q

    st = twin.arm.state()
    return bool(push_started.is_set() and st.moving and not np.allclose(st.q, HOME_Q, atol=0.1))


def test_ctrl_c_while_the_push_moves_the_arm_says_interrupted_and_stopped(
    tmp_path, capsys, caplog, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    code, console, stdout = _explore_interrupted(
        tmp_path, capsys, caplog, monkeypatch, _moving_away
    )
    assert code == 130, console
    assert "interrupted (Ctrl-C): every arm stopped" in console, console
    # the stop's reply can reach the push leaf before the tree is torn down (a loaded
    # machine): then no push is left under way and the executor's warning says it instead
    said = ("the push under way was stopped during its", "push stopped during ")
    assert any(s in console for s in said), console
    assert "verdict: interrupted (Ctrl-C): every arm stopped" in stdout, stdout
    bad = [ln for ln in console.splitlines() if any(w in ln.lower() for w in MISLEADING)]
    assert not bad, console


def test_ctrl_c_while_the_push_is_planned_says_interrupted_and_stopped(
    tmp_path, capsys, caplog, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    """Ctrl-C while manipulation still plans the push (before: the sessions closed under it
    and the console said "approach failed: … request not sent: session closed")."""
    code, console, stdout = _explore_interrupted(
        tmp_path, capsys, caplog, monkeypatch, lambda twin, started: started.is_set(), 2.5
    )
    assert code == 130, console
    assert "interrupted (Ctrl-C): every arm stopped" in console, console
    assert "verdict: interrupted (Ctrl-C): every arm stopped" in stdout, stdout
    bad = [ln for ln in console.splitlines() if any(w in ln.lower() for w in MISLEADING)]
    assert not bad, console


def test_sigterm_while_the_push_moves_the_arm_ends_the_run_as_ctrl_c_does(
    tmp_path, capsys, caplog, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    """``kill`` (a service manager's stop, a closed terminal) during a push: before, the tree
    died at once without stopping the arm, and manipulation finished the push."""
    code, console, _ = _explore_interrupted(
        tmp_path, capsys, caplog, monkeypatch, _moving_away, sig=signal.SIGTERM
    )
    assert code == 130, console
    assert "interrupted (SIGTERM): every arm stopped" in console, console
    assert "the push under way was stopped during its" in console, console
    assert (tmp_path / "report" / "report.html").is_file()
