"""Where an exploration run's time goes: wall and CPU seconds of every service call, with a profile.

Runs ``interseg eval explore`` with the given arguments (everything after ``--``) in this
process and wraps, before the services start, the handlers the tree calls: the perception
node's ``segment``, ``rank``, ``push_track`` (and, inside them, the segmentation itself, the
known objects imposed on it, the followed sessions and each session's analysis of a frame),
the manipulation node's ``push`` (its planning and each arm move), and the twin's camera.
Each of the twin's arm moves is also summed by its kind (the lowering, the push, the lift,
the moves above the table, the home move): its simulated seconds, its wall seconds (its
planning, by IK every 5 mm, and its physics steps), its path length and the physics
thread's CPU seconds meanwhile.
Each call's wall seconds and the CPU seconds of the thread that served it are summed per
handler; every handler call runs under :mod:`cProfile` and the top functions by cumulative
time are printed. The process's CPU seconds over the whole run are printed too (the twin's
physics thread runs beside the handlers).

Run::

    .venv/bin/python bench/bench_explore_steps.py [--top 25] [--out FILE.json] -- \\
        --random 2 --seed K --models DIR --objects 8 --json RESULTS.json

Counts and seconds are per run of the command (divide by its scenes and objects).
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import io
import json
import os
import pstats
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

_lock = threading.Lock()
_wall: dict[str, float] = defaultdict(float)
_cpu: dict[str, float] = defaultdict(float)
_calls: dict[str, int] = defaultdict(int)
_stats: pstats.Stats | None = None
#: per kind of arm move: [moves, simulated s, wall s, path m, the physics thread's CPU s,
#: the moves' planned physics steps]
_moves: dict[str, list[float]] = defaultdict(lambda: [0, 0.0, 0.0, 0.0, 0.0, 0])


def _thread_cpu(name: str) -> float:
    """CPU seconds so far of this process's thread called ``name`` (0 when there is none)."""
    for t in threading.enumerate():
        if t.name == name and t.native_id is not None:
            try:
                with open(f"/proc/self/task/{t.native_id}/stat", encoding="ascii") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                return 0.0
            return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return 0.0


_active = threading.local()


def _add_profile(prof: cProfile.Profile) -> None:
    global _stats
    with _lock:
        if _stats is None:
            _stats = pstats.Stats(prof, stream=io.StringIO())
        else:
            _stats.add(prof)


def _timed(name: str, fn: Callable[..., Any], profile: bool) -> Callable[..., Any]:
    """``fn`` with its wall and thread-CPU seconds summed under ``name``; a handler
    (``profile``) also runs under cProfile (not nested: one profiler per thread)."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0, c0 = time.perf_counter(), time.thread_time()
        prof = None
        if profile and not getattr(_active, "on", False):
            prof = cProfile.Profile()
            _active.on = True
            prof.enable()
        try:
            return fn(*args, **kwargs)
        finally:
            if prof is not None:
                prof.disable()
                _active.on = False
                _add_profile(prof)
            with _lock:
                _wall[name] += time.perf_counter() - t0
                _cpu[name] += time.thread_time() - c0
                _calls[name] += 1

    return wrapper


def move_kind(start: Any, end: Any, speed_mps: float) -> str:
    """A Cartesian move's kind from its first and last points (3,) m and its speed: mostly
    down is the lowering, mostly up the lift, the rest slow (guarded speed, ≤ 0.1 m/s) the
    push and fast the moves above the table."""
    import numpy as np

    d = np.asarray(end, float) - np.asarray(start, float)
    dz, dxy = float(d[2]), float(np.linalg.norm(d[:2]))
    if abs(dz) > 2.0 * dxy:
        return "lower" if dz < 0 else "lift"
    return "push" if speed_mps <= 0.1 else "above the table"


def _simulated(kind_of: Callable[..., str], fn: Callable[..., Any]) -> Callable[..., Any]:
    """A twin arm's ``fn`` (``move`` or ``home``) with its simulated and wall seconds and its
    path summed under its kind (``kind_of(self, *args)``, read before the move); a move
    inside another (the home move's lift) counts only in the outer one."""

    @functools.wraps(fn)
    def wrapper(self: Any, *args: Any) -> Any:
        if getattr(_active, "move", False):
            return fn(self, *args)
        _active.move = True
        _active.steps = 0
        twin = self._twin
        kind = kind_of(self, *args)
        p0 = twin.arm.state().T_world_ee[:3, 3]
        s0, t0, c0 = twin.sim_time_s, time.perf_counter(), _thread_cpu("twin-physics")
        try:
            return fn(self, *args)
        finally:
            import numpy as np

            _active.move = False
            p1 = twin.arm.state().T_world_ee[:3, 3]
            with _lock:
                row = _moves[kind]
                row[0] += 1
                row[1] += twin.sim_time_s - s0
                row[2] += time.perf_counter() - t0
                row[3] += float(np.linalg.norm(p1 - p0))
                row[4] += _thread_cpu("twin-physics") - c0
                row[5] += getattr(_active, "steps", 0)

    return wrapper


def _counted_plan(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``TwinArm.plan`` with the physics steps of each plan it returns added to the thread's
    count (the motion's own steps; the twin's idle real-time steps while a move is being
    planned, and the settling after its last target, are not in it)."""

    @functools.wraps(fn)
    def wrapper(self: Any, *args: Any) -> Any:
        plan = fn(self, *args)
        if not isinstance(plan, str):
            _active.steps = getattr(_active, "steps", 0) + len(plan[0])
        return plan

    return wrapper


def _move_kind_of(arm: Any, request: Any) -> str:
    start = arm.state().T_world_ee[:3, 3]
    return move_kind(start, request.waypoints_world[-1], float(request.speed_mps))


class ThreadCpu:
    """CPU seconds of every OS thread of this process (``/proc/self/task``), sampled every
    ``period_s`` so threads that end are counted too; named by their Python thread where
    there is one (the rest are native: zenoh, OpenMP, BLAS)."""

    def __init__(self, period_s: float = 1.0) -> None:
        self.period_s = period_s
        self.cpu: dict[int, float] = {}
        self.names: dict[int, str] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bench-thread-cpu", daemon=True)
        self._tick = os.sysconf("SC_CLK_TCK")

    def _sample(self) -> None:
        for t in threading.enumerate():
            if t.native_id is not None:
                self.names[t.native_id] = t.name
        for tid_s in os.listdir("/proc/self/task"):
            try:
                with open(f"/proc/self/task/{tid_s}/stat", encoding="ascii") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            self.cpu[int(tid_s)] = (int(fields[11]) + int(fields[12])) / self._tick

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            self._sample()

    def __enter__(self) -> ThreadCpu:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self._sample()

    def by_name(self) -> dict[str, float]:
        """CPU seconds summed by thread name (digits dropped: one row per kind of thread)."""
        out: dict[str, float] = defaultdict(float)
        for tid, cpu in self.cpu.items():
            name = self.names.get(tid, "(native)")
            out["".join(c for c in name if not c.isdigit()).rstrip("-_ ")] += cpu
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def _patch(profile: bool = True) -> None:
    """Wrap the handlers and the functions inside them (before any service starts)."""
    import manipulation.retry as retry
    import manipulation.service as msvc
    import perception.segment as pseg
    import perception.service as psvc
    import sim.arm as sarm
    import sim.head as shead
    from perception.push import session as psession

    svc = psvc.PerceptionService
    for meth in ("segment", "rank", "push_track", "resegment"):
        setattr(svc, meth, _timed(f"perception/{meth}", getattr(svc, meth), profile))
    svc._follow = _timed("  segment: follow a lost object", svc._follow, False)  # type: ignore[method-assign]
    pseg.segment_frame = _timed("  segment: segment_frame", pseg.segment_frame, False)  # type: ignore[assignment]
    pseg.impose_known = _timed("  segment: impose_known", pseg.impose_known, False)  # type: ignore[assignment]
    ps = psession.PushSession
    ps.after_push = _timed("  PushSession.after_push", ps.after_push, False)  # type: ignore[method-assign]
    ps.__init__ = _timed("  PushSession.__init__ (hypotheses)", ps.__init__, False)  # type: ignore[method-assign]
    msvc.PushService.handle = _timed("manipulation/push", msvc.PushService.handle, profile)  # type: ignore[method-assign]
    msvc.push_with_retries = _timed("  push: push_with_retries", retry.push_with_retries, False)  # type: ignore[attr-defined]
    for name in ("plan_push", "plan_pushes", "obstacle_map"):
        if hasattr(retry, name):
            setattr(retry, name, _timed(f"  push: {name}", getattr(retry, name), False))
    msvc.execute_plan = _timed("  push: execute_plan", msvc.execute_plan, False)  # type: ignore[attr-defined]
    sarm.TwinArm.plan = _counted_plan(sarm.TwinArm.plan)  # type: ignore[method-assign]
    home = _simulated(lambda arm: "home (lift and fold)", sarm.TwinArm.home)
    sarm.TwinArm.move = _timed(  # type: ignore[method-assign]
        "  arm: move (twin)", _simulated(_move_kind_of, sarm.TwinArm.move), False
    )
    sarm.TwinArm.home = _timed("  arm: home (twin)", home, False)  # type: ignore[method-assign]
    for cls_name in dir(shead):
        cls = getattr(shead, cls_name)
        if isinstance(cls, type) and hasattr(cls, "capture") and cls.__module__ == shead.__name__:
            cls.capture = _timed(f"head/capture ({cls_name})", cls.capture, False)


def main() -> int:
    """Run the command with the handlers wrapped; print the table and the profile."""
    argv = sys.argv[1:]
    ours, rest = (
        (argv[: argv.index("--")], argv[argv.index("--") + 1 :]) if "--" in argv else (argv, [])
    )
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--top", type=int, default=25, help="functions of the profile printed")
    p.add_argument("--out", help="the table as JSON")
    p.add_argument("--no-profile", action="store_true", help="time the calls without cProfile")
    args = p.parse_args(ours)
    _patch(profile=not args.no_profile)
    from behaviours.cli import main as cli_main

    c0, t0 = time.process_time(), time.perf_counter()
    with ThreadCpu() as threads:
        code = cli_main(["eval", "explore", *rest])
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    print(f"\nprocess: {wall:.1f} s wall, {cpu:.1f} s CPU (every thread)")
    print("CPU s by thread:")
    for name, secs in threads.by_name().items():
        if secs >= 0.5:
            print(f"  {name:43s} {secs:8.1f}")
    print(f"{'call':45s} {'calls':>6s} {'wall s':>8s} {'CPU s':>8s}")
    rows = []
    for name in sorted(_wall, key=lambda n: (n.startswith("  "), -_wall[n])):
        print(f"{name:45s} {_calls[name]:6d} {_wall[name]:8.1f} {_cpu[name]:8.1f}")
        rows.append(
            {
                "call": name.strip(),
                "calls": _calls[name],
                "wall_s": _wall[name],
                "cpu_s": _cpu[name],
            }
        )
    if _moves:
        print(
            f"{'arm moves by kind':30s} {'moves':>6s} {'sim s':>8s} {'wall s':>8s} "
            f"{'path m':>8s} {'physics CPU s':>14s} {'motion steps':>13s}"
        )
        for kind, (n, sim_s, wall_s, path_m, cpu_s, steps) in sorted(
            _moves.items(), key=lambda kv: -kv[1][1]
        ):
            print(
                f"  {kind:28s} {int(n):6d} {sim_s:8.1f} {wall_s:8.1f} {path_m:8.2f} {cpu_s:14.2f}"
                f" {int(steps):13d}"
            )
        print(
            "  (sim s: from the request to the outcome, the idle real time of its planning in it;"
        )
        print("   motion steps: the planned Cartesian motion's, 240 a simulated second; the home")
        print("   move's joint motion is not counted)")
    if _stats is not None:
        out = io.StringIO()
        _stats.stream = out  # type: ignore[attr-defined]
        _stats.sort_stats("cumulative").print_stats(args.top)
        print(out.getvalue())
        out = io.StringIO()
        _stats.stream = out  # type: ignore[attr-defined]
        _stats.sort_stats("tottime").print_stats(args.top)
        print(out.getvalue())
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            json.dump(
                {
                    "wall_s": wall,
                    "cpu_s": cpu,
                    "calls": rows,
                    "threads": threads.by_name(),
                    "moves": {
                        k: dict(
                            zip(
                                (
                                    "moves",
                                    "sim_s",
                                    "wall_s",
                                    "path_m",
                                    "physics_cpu_s",
                                    "motion_steps",
                                ),
                                v,
                                strict=True,
                            )
                        )
                        for k, v in _moves.items()
                    },
                },
                f,
                indent=1,
            )
    return code


if __name__ == "__main__":
    raise SystemExit(main())
