"""Start-up time of the command line (prints medians).

    python bench/bench_startup.py [--runs N]

Each command is run ``--runs`` times as its own process, ``python -m behaviours.cli ARGS``
from the repository root (so this checkout's modules are the ones imported), stdout
discarded; the wall time of each run is measured and the median, minimum and maximum
printed, with the median CPU time (user + system) of the process, which a loaded machine
inflates less than the wall time (the load average is printed too). Targets (issue 34):
``--help`` and ``tree`` ≤ 0.3 s median.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import os
import resource
import statistics
import subprocess
import time

REPO = Path(__file__).resolve().parents[1]
COMMANDS = (
    ["--help"],
    ["tree"],
    ["explore", "--help"],
    ["viewer", "--help"],
    ["eval", "push", "--help"],
)


def time_runs(args: list[str], runs: int) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds of ``runs`` runs of ``python -m behaviours.cli ARGS``."""
    wall, cpu = [], []
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "behaviours.cli", *args],
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            check=True,
        )
        wall.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=15, help="runs per command (default 15)")
    args = p.parse_args()
    if args.runs < 1:
        p.error(f"--runs: must be ≥ 1, got {args.runs}")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    bare = time.perf_counter() - t0
    print(f"python -c pass: {bare:.3f} s (one run, for scale)")
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.1f}" for x in os.getloadavg()))
    print(f"{'command':28s} {'median':>8s} {'min':>8s} {'max':>8s} {'cpu':>8s}  runs")
    for cmd in COMMANDS:
        t, c = time_runs(cmd, args.runs)
        name = "interseg " + " ".join(cmd)
        print(
            f"{name:28s} {statistics.median(t):7.3f}s {min(t):7.3f}s {max(t):7.3f}s "
            f"{statistics.median(c):7.3f}s  {len(t)}",
            flush=True,
        )
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.1f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
