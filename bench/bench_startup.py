"""Start-up time of the command line (prints medians).

    python bench/bench_startup.py [--runs N]

Each command is run ``--runs`` times as its own process, ``python -m behaviours.cli ARGS``
from the repository root (so this checkout's modules are the ones imported), stdout
discarded; the wall time of each run is measured and the median, minimum and maximum
printed. Targets (issue 34): ``--help`` and ``tree`` ≤ 0.3 s median.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COMMANDS = (["--help"], ["tree"], ["explore", "--help"], ["viewer", "--help"])


def time_runs(args: list[str], runs: int) -> list[float]:
    """Wall seconds of ``runs`` runs of ``python -m behaviours.cli ARGS``."""
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "behaviours.cli", *args],
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            check=True,
        )
        out.append(time.perf_counter() - t0)
    return out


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
    print(f"{'command':28s} {'median':>8s} {'min':>8s} {'max':>8s}  runs")
    for cmd in COMMANDS:
        t = time_runs(cmd, args.runs)
        name = "interseg " + " ".join(cmd)
        print(
            f"{name:28s} {statistics.median(t):7.3f}s {min(t):7.3f}s {max(t):7.3f}s  {len(t)}",
            flush=True,
        )


if __name__ == "__main__":
    main()
