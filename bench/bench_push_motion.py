"""What a push costs on the twin, per stage: physics steps, the physics thread's CPU, planning.

Pushes every object of random scenes once, in a twin in this process, as the manipulation
service pushes (:func:`manipulation.retry.push_with_retries` with the configuration's planner,
workspace and retry policy; the hand kept clear of the other objects the head camera sees; the
object's points from the frame's ground-truth labels) — no perception, no tree, no bus. Per
push it counts each stage's planned motion steps (240 a simulated second), the physics
thread's CPU seconds while the arm moved, the planner's CPU seconds, the push's outcome, and
how far the pushed object and the others moved (ground truth). Medians and sums per stage.

Run::

    .venv/bin/python bench/bench_push_motion.py --models DIR --objects 8 --seed K [--scenes N]
        [--config FILE] [--json OUT]

The physics thread's CPU is read from ``/proc`` (10 ms ticks); the machine's load inflates it
less than wall seconds, but does.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import dataclasses
import json
import os
import statistics
import threading
import time
from collections import defaultdict
from typing import Any

import numpy as np


def _thread_cpu(name: str) -> float:
    """CPU seconds so far of this process's thread called ``name`` (0 when there is none)."""
    for t in threading.enumerate():
        if t.name == name and t.native_id is not None:
            with open(f"/proc/self/task/{t.native_id}/stat", encoding="ascii") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return 0.0


class _Counter:
    """Wraps a twin arm's ``move``/``home``: per call its planned motion steps and the physics
    thread's CPU seconds, under the stage the executor is sending (set by :meth:`stage`)."""

    def __init__(self, arm: Any) -> None:
        self.arm = arm
        self.current = "?"
        self.rows: list[tuple[str, int, float]] = []
        self._steps = 0
        plan = arm.plan

        def counted_plan(*args: Any) -> Any:
            out = plan(*args)
            if not isinstance(out, str):
                self._steps += len(out[0])
            return out

        arm.plan = counted_plan

    def _run(self, name: str, fn: Any, *args: Any) -> Any:
        self._steps = 0
        c0 = _thread_cpu("twin-physics")
        try:
            return fn(*args)
        finally:
            self.rows.append((name, self._steps, _thread_cpu("twin-physics") - c0))

    def move(self, request: Any) -> Any:
        return self._run(self.current, self.arm.move, request)

    def home(self) -> Any:
        return self._run(f"{self.current} (home)", self.arm.home)


def _poses(twin: Any) -> np.ndarray:
    return np.array([o.T_world_obj[:3, 3] for o in twin.ground_truth().objects])


def push_scene(twin: Any, cfg: Any, counter: _Counter) -> list[dict[str, Any]]:
    """Push each object of the twin's scene once (in label order); one row per push."""
    from behaviours.steps.push import scene_points
    from behaviours.steps.state import points_of
    from manipulation.executor import _Run, execute_plan
    from manipulation.kinematics import ArmModel
    from manipulation.planner import CameraModel, Workspace, obstacle_map
    from manipulation.retry import PushAsk, push_with_retries, standing_target

    lo, hi = cfg.workspace.on_table(twin.config.table_top_z_m).arrays()
    ws = Workspace(lo, hi)
    planner = dataclasses.replace(
        cfg.manipulation.planner, push_distance_m=cfg.workspace.push_distance_m
    )
    send = _Run.send

    def staged(self: Any, stage: Any, fn: Any, what: str) -> Any:
        counter.current = stage.value
        return send(self, stage, fn, what)

    _Run.send = staged  # type: ignore[method-assign]
    rows = []
    try:
        for label in range(1, len(twin.objects) + 1):
            frame = twin.head.capture()
            mask = frame.labels == label
            if mask.sum() < 30:
                continue
            pts = points_of(frame, mask)
            target = standing_target(pts, ws.table_z_m)
            obstacles = obstacle_map(scene_points(frame, lo, hi).astype(np.float64), ws, target)
            cam = CameraModel(frame.K, frame.T_world_cam, frame.shape[1], frame.shape[0])
            before = _poses(twin)
            counter.rows = []

            def arms() -> list[Any]:
                st = twin.arm.state()
                return [ArmModel.from_state(st.arm_id, st.q[:7], st.T_world_ee)]

            def execute(plan: Any) -> Any:
                return execute_plan(plan, ws, counter.move, counter.home)

            c0 = time.thread_time()
            result = push_with_retries(
                target,
                ws,
                cam,
                obstacles,
                planner,
                PushAsk(),
                cfg.manipulation.retry,
                arms,
                execute,
            )
            cpu_main = time.thread_time() - c0
            counter.current = "home"
            counter.home()
            twin.run_for(0.5)
            moved = np.linalg.norm((_poses(twin) - before)[:, :2], axis=1)
            others = np.delete(moved, label - 1)
            stages: dict[str, list[float]] = defaultdict(lambda: [0, 0.0])
            for name, steps, cpu in counter.rows:
                stages[name][0] += steps
                stages[name][1] += cpu
            rows.append(
                {
                    "label": label,
                    "status": result.status.value,
                    "reason": result.reason,
                    "tries": result.tries,
                    "planning_cpu_s": cpu_main,
                    "target_moved_m": float(moved[label - 1]),
                    "others_moved_m": float(others.max()) if len(others) else 0.0,
                    "stages": {
                        k: {"steps": v[0], "physics_cpu_s": v[1]} for k, v in stages.items()
                    },
                }
            )
    finally:
        _Run.send = send  # type: ignore[method-assign]
    return rows


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", required=True, help="folder of URDFs")
    p.add_argument("--objects", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", type=int, default=1)
    p.add_argument("--gap-cm", type=float, nargs=2, default=(0.0, 3.0))
    p.add_argument("--config", help="the YAML configuration (default: the built-in defaults)")
    p.add_argument("--json", help="every push's row as JSON")
    args = p.parse_args()
    from behaviours.config import AppConfig, load_config
    from sim.random_scenes import NoLayout, random_scene
    from sim.twin import Twin

    cfg = load_config(args.config) if args.config else AppConfig()
    assert isinstance(cfg, AppConfig)
    rows: list[dict[str, Any]] = []
    for k in range(args.scenes):
        seed = args.seed + k
        try:
            scene = random_scene(
                args.objects, seed, args.models, gap_m=tuple(g / 100 for g in args.gap_cm)
            )
        except NoLayout as exc:
            print(f"seed {seed}: {exc}")
            continue
        with Twin(scene, config=cfg.sim) as twin:
            twin.run_for(1.0)
            counter = _Counter(twin.arm)
            for row in push_scene(twin, cfg, counter):
                row["seed"] = seed
                rows.append(row)
                steps = sum(s["steps"] for s in row["stages"].values())
                cpu = sum(s["physics_cpu_s"] for s in row["stages"].values())
                print(
                    f"seed {seed} object {row['label']}: {row['status']} ({row['tries']} tries), "
                    f"{steps} steps, physics {cpu:.2f} CPU s, planning {row['planning_cpu_s']:.2f}"
                    f" CPU s, moved {100 * row['target_moved_m']:.1f} cm, others ≤ "
                    f"{100 * row['others_moved_m']:.1f} cm",
                    flush=True,
                )
    _summary(rows)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)
    return 0


def _summary(rows: list[dict[str, Any]]) -> None:
    """Per stage: median steps per push and the sums; and the pushes' totals."""
    if not rows:
        print("no pushes")
        return
    names = sorted({k for r in rows for k in r["stages"]})
    print(f"\n{len(rows)} pushes; per stage: median steps per push, steps, physics CPU s")
    for name in names:
        steps = [r["stages"].get(name, {"steps": 0})["steps"] for r in rows]
        cpu = sum(r["stages"].get(name, {"physics_cpu_s": 0.0})["physics_cpu_s"] for r in rows)
        print(f"  {name:18s} {statistics.median(steps):8.0f} {sum(steps):8d} {cpu:8.2f}")
    total = [sum(s["steps"] for s in r["stages"].values()) for r in rows]
    cpu = [sum(s["physics_cpu_s"] for s in r["stages"].values()) for r in rows]
    pushed = sum(r["status"] == "pushed" for r in rows)
    print(
        f"per push: median {statistics.median(total):.0f} steps "
        f"({statistics.median(total) / 240:.1f} simulated s), physics "
        f"{statistics.median(cpu):.2f} CPU s, planning "
        f"{statistics.median(r['planning_cpu_s'] for r in rows):.2f} CPU s; "
        f"{pushed} of {len(rows)} pushed; target moved median "
        f"{100 * statistics.median(r['target_moved_m'] for r in rows):.1f} cm"
    )


if __name__ == "__main__":
    raise SystemExit(main())
