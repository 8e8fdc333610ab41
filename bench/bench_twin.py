"""Benchmark of the pybullet twin: capture time and real-time factor during a push.

Prints medians (targets: capture of a 640×480 RGB-D frame ≤ 0.2 s; real-time factor during a
push ≥ 3×). Run: ``.venv/bin/python bench/bench_twin.py [--scene FILE] [--repeats N]
[--speed-factor X] [--no-egl]`` (no speed factor: physics as fast as it goes while the arm
moves; ``--speed-factor 1`` shows the real-time pacing).
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import os
import statistics
import time

import numpy as np

from bus.messages import CartesianMove, MoveStatus
from sim.scene import TABLE_TOP_Z_M, default_scene_path
from sim.scene_file import load_scene
from sim.twin import Twin
from sim.twin_config import DepthSource, Renderer, TwinConfig


def bench_capture(twin: Twin, repeats: int) -> tuple[list[float], list[float]]:
    """Wall-clock and process-CPU seconds of ``head.capture()``, ``repeats`` times.

    The CPU time tells what a capture costs when the machine is shared (the physics thread
    waits on the lock meanwhile, so it is the renderer's and the conversion's time).
    """
    twin.head.capture()  # warm-up (EGL compiles its shaders on the first frames)
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        twin.head.capture()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def bench_push(twin: Twin, repeats: int) -> list[float]:
    """Real-time factor (simulated / wall seconds) of a 19 cm push at 0.1 m/s."""
    top = TABLE_TOP_Z_M
    factors = []
    for _ in range(repeats):
        twin.reset()
        start = CartesianMove(np.array([[0.5, 0.09, top + 0.15], [0.5, 0.09, top + 0.035]]))
        if twin.arm.move(start).status is not MoveStatus.REACHED:
            raise RuntimeError("could not reach the start of the push")
        push = CartesianMove(np.array([[0.5, -0.1, top + 0.035]]), speed_mps=0.1)
        sim0, wall0 = twin.sim_time_s, time.perf_counter()
        out = twin.arm.move(push)
        factors.append((twin.sim_time_s - sim0) / (time.perf_counter() - wall0))
        if out.status is not MoveStatus.REACHED:
            raise RuntimeError(f"push failed: {out.reason}")
    return factors


def main() -> None:
    """Run the benchmarks and print medians."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scene", default=str(default_scene_path()))
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--speed-factor", type=float, default=None)
    ap.add_argument("--no-egl", action="store_true", help="skip the EGL renderer")
    args = ap.parse_args()
    scene = load_scene(args.scene)
    w, h = scene.camera.width, scene.camera.height
    print(f"scene {scene.name!r}, {len(scene.objects)} objects, {w}x{h}, ", end="")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    med = statistics.median
    with Twin(scene, config=TwinConfig(speed_factor=args.speed_factor)) as twin:
        wall, cpu = bench_capture(twin, args.repeats)
        print(f"capture, tiny renderer: median {med(wall):.3f} s wall, {med(cpu):.3f} s CPU")
        rtf = bench_push(twin, max(3, args.repeats // 2))
        print(f"real-time factor during a push: median {med(rtf):.1f}x  (target >= 3x)")
    if not args.no_egl:
        with Twin(scene, config=TwinConfig(renderer=Renderer.EGL)) as twin:
            wall, cpu = bench_capture(twin, args.repeats)
            print(f"capture, EGL renderer:  median {med(wall):.3f} s wall, {med(cpu):.3f} s CPU")
    with Twin(scene, config=TwinConfig(depth_source=DepthSource.STEREO)) as twin:
        wall, cpu = bench_capture(twin, max(3, args.repeats // 2))
        print(f"capture, stereo + SGBM: median {med(wall):.3f} s wall, {med(cpu):.3f} s CPU")
    print("(target for a 640x480 capture: <= 0.2 s)")


if __name__ == "__main__":
    main()
