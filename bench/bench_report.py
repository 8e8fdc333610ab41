"""What writing a run's report costs: wall and CPU seconds of each part of ``write_report``.

Writes the report of a synthetic run the size of an eight-object exploration (``--steps``
segmentation pictures, ``--pushes`` pushes with their before/after pictures, ``--forces``
wrench readings, a 640 × 480 final frame with its ground truth) into a temporary folder, in
this fresh process, so the first call pays matplotlib's import as a run's report does; then
``--repeat`` more calls. Each part (the plots, the final pictures, the tree drawing) is timed
by wrapping :mod:`behaviours.report`'s functions.

Run::

    .venv/bin/python bench/bench_report.py [--steps 16] [--pushes 10] [--forces 1000] [--repeat 2]
"""

from __future__ import annotations

import argparse
import functools
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

_wall: dict[str, float] = defaultdict(float)
_cpu: dict[str, float] = defaultdict(float)


def _timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            _wall[name] += time.perf_counter() - t0
            _cpu[name] += time.process_time() - c0

    return wrapper


def _inputs(args: argparse.Namespace, out: Path) -> dict[str, Any]:
    """The report's arguments for a run of ``args.steps`` steps and ``args.pushes`` pushes."""
    rng = np.random.default_rng(0)
    h, w = 480, 640
    gt = np.zeros((h, w), np.int32)
    for k in range(8):
        y, x = 120 + 60 * (k // 4), 80 + 120 * (k % 4)
        gt[y : y + 50, x : x + 90] = k + 1
    rgb = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
    (out / "images").mkdir(parents=True, exist_ok=True)
    images = []
    for i in range(args.steps):
        name = f"images/step_{i:02d}_{i:02d}.png"
        (out / name).write_bytes(b"")
        images.append(
            {
                "at_s": 5.0 * i,
                "pushes": i // 2,
                "fig6": {"n": 8, "segmentation_ratio": 0.9, "false_positive_rate": 0.05},
                "tracks": {str(k): [k, "same"] for k in range(1, 9)},
                "path": name,
                "step": i,
                "source": "push" if i else "look",
                "segments": 8,
                "confident": list(range(1, 1 + min(8, i))),
                "names": {str(k): "red" for k in range(1, 9)},
            }
        )
    pictures = [
        {
            "at_s": 10.0 * k,
            "push": k,
            "before": f"images/push_{k:02d}_before.png",
            "after": f"images/push_{k:02d}_after.png",
            "target": "red",
            "moved": True,
            "motion_m": 0.05,
        }
        for k in range(1, args.pushes + 1)
    ]
    events = [
        {"target": k, "target_name": "red", "status": "pushed", "reason": "", "step": k}
        for k in range(args.pushes)
    ]
    run_s = 10.0 * args.pushes + 5
    forces = [(run_s * i / args.forces, float(rng.uniform(0, 5))) for i in range(args.forces)]
    return {
        "images": images,
        "pushes": events,
        "push_pictures": pictures,
        "forces": forces,
        "push_spans": [(10.0 * k, 10.0 * k + 4) for k in range(args.pushes)],
        "final": {"rgb": rgb, "gt": gt},
        "metrics": {"seconds": run_s, "pushes": args.pushes, "objects": 8},
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=16, help="segmentation pictures (default: 16)")
    p.add_argument("--pushes", type=int, default=10, help="pushes (default: 10)")
    p.add_argument("--forces", type=int, default=1000, help="wrench readings (default: 1000)")
    p.add_argument("--repeat", type=int, default=2, help="calls after the first (default: 2)")
    args = p.parse_args()

    from behaviours import report
    from behaviours.trees import create_root

    for name in ("_plots", "_final_pictures", "_tree_section"):
        setattr(report, name, _timed(name, getattr(report, name)))
    root = create_root()
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        out = Path(tmp)
        kw = _inputs(args, out)
        metrics = kw.pop("metrics")
        for k in range(1 + args.repeat):
            _wall.clear()
            _cpu.clear()
            t0, c0 = time.perf_counter(), time.process_time()
            report.write_report(
                out,
                root,
                metrics,
                verdict="nothing left to try",
                transcript=[],
                force_limit_N=15.0,
                **kw,
            )
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            label = "first call (imports)" if k == 0 else f"call {k + 1}"
            parts = ", ".join(f"{n} {_wall[n]:.2f}/{_cpu[n]:.2f}" for n in sorted(_wall))
            print(f"{label}: wall {wall:.2f} s, CPU {cpu:.2f} s; wall/CPU s: {parts}")


if __name__ == "__main__":
    main()
