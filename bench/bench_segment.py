"""Benchmark of the segmentation core on the real mOSD scenes: time and quality.

Prints, over the ``mosd-learn`` scenes: the median time (wall clock, and CPU time of this
process, which is the fairer figure on a machine shared with other jobs) from frame to labels
(:func:`perception.segment.segment_frame`), the median time of one re-segmentation (split of
the largest segment in two, and a merge), and the mean overlap P/R/F (Hungarian matching,
:mod:`perception.metrics`) of the segmentation and of plain Euclidean clusters of the same
above-table cloud, for reference. Optional ablations (``--ablations``) rerun with parts of the
method switched off to show what each is worth.

    .venv/bin/python bench/bench_segment.py [--data DIR] [--limit N] [--ablations]
        [--intrinsics FX,FY,CX,CY]

RGB-D folders without an ``intrinsics.json`` (OCID) need ``--intrinsics``; their labels are
scored as OCID's (:func:`perception.metrics.ocid_objects`), ``.pcd`` frames as mOSD's.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import dataclasses
import os
import statistics
import time

import numpy as np

from bus.acts import Relation
from bus.errors import InputError
from hw.replay import Intrinsics, list_frames, load_frame
from perception.baseline import euclidean_clusters
from perception.metrics import evaluate, mosd_objects, ocid_objects
from perception.resegment import merge_segments, split_segment
from perception.segment import SegmentConfig, segment_frame


def _default_data() -> Path:
    root = Path(
        os.environ.get(
            "INTERSEG_DATA", Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
        )
    )
    return root / "mosd-learn"


def run(
    cfg: SegmentConfig, paths: list[str], resegment: bool, intrinsics: Intrinsics | None = None
) -> dict[str, float]:
    """Segment every scene; return the medians / means."""
    seg_s: list[float] = []
    seg_cpu_s: list[float] = []
    split_s: list[float] = []
    split_cpu_s: list[float] = []
    merge_s: list[float] = []
    f: list[float] = []
    p: list[float] = []
    r: list[float] = []
    f_base: list[float] = []
    count_err: list[int] = []
    for path in paths:
        frame = load_frame(path, intrinsics)
        if frame.labels is None:
            raise InputError(f"{path}: no ground-truth labels to score against")
        gt = mosd_objects(frame.labels) if path.endswith(".pcd") else ocid_objects(frame.labels)
        t0, c0 = time.perf_counter(), time.process_time()
        seg = segment_frame(frame, cfg)
        seg_s.append(time.perf_counter() - t0)
        seg_cpu_s.append(time.process_time() - c0)
        m = evaluate(seg.label_image(), gt)
        f.append(m.overlap_f)
        p.append(m.overlap_p)
        r.append(m.overlap_r)
        count_err.append(seg.n_segments - len(np.unique(gt[gt > 0])))
        base = euclidean_clusters(seg.cloud)
        f_base.append(evaluate(seg.cloud.label_image(base), gt).overlap_f)
        if resegment and seg.n_segments >= 1:
            big = max(seg.segments, key=lambda s: s.n_points)
            t0, c0 = time.perf_counter(), time.process_time()
            split = split_segment(seg, big.id, 2, Relation.TOP_OF)
            split_s.append(time.perf_counter() - t0)
            split_cpu_s.append(time.process_time() - c0)
            if split.n_segments >= 2:
                t0 = time.perf_counter()
                merge_segments(split, 1, 2)
                merge_s.append(time.perf_counter() - t0)
    out = {
        "scenes": float(len(paths)),
        "segment_median_s": statistics.median(seg_s),
        "segment_median_cpu_s": statistics.median(seg_cpu_s),
        "overlap_p": float(np.mean(p)),
        "overlap_r": float(np.mean(r)),
        "overlap_f": float(np.mean(f)),
        "euclidean_clusters_f": float(np.mean(f_base)),
        "mean_count_error": float(np.mean(count_err)),
        "mean_abs_count_error": float(np.mean(np.abs(count_err))),
    }
    if split_s:
        out["split_median_s"] = statistics.median(split_s)
        out["split_median_cpu_s"] = statistics.median(split_cpu_s)
    if merge_s:
        out["merge_median_s"] = statistics.median(merge_s)
    return out


def main() -> None:
    """Parse the arguments, run, print."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=_default_data())
    ap.add_argument("--limit", type=int, default=0, help="only the first N scenes")
    ap.add_argument("--ablations", action="store_true")
    ap.add_argument(
        "--intrinsics", help="FX,FY,CX,CY in pixels, for RGB-D frames without intrinsics.json"
    )
    args = ap.parse_args()
    try:
        intrinsics = Intrinsics.parse(args.intrinsics) if args.intrinsics else None
        paths = list_frames(args.data)
        if intrinsics is None and not paths[0].endswith(".pcd"):
            load_frame(paths[0])  # fails at once, naming the missing intrinsics
    except InputError as exc:
        sys.exit(f"bench_segment: {exc}")
    if args.limit:
        paths = paths[: args.limit]
    print(f"{len(paths)} scenes from {args.data}; load average {os.getloadavg()[0]:.1f}")
    base = SegmentConfig()
    configs = {"full method": base}
    if args.ablations:
        configs.update(
            {
                "components seed only (no saliency seeds)": dataclasses.replace(
                    base, attention=dataclasses.replace(base.attention, stop_ratio=1e9)
                ),
                "no 3-D cue (saliency fixations only, as in the paper)": dataclasses.replace(
                    base,
                    attention=dataclasses.replace(
                        base.attention, use_components=False, min_split_area_m2=0.0
                    ),
                ),
                "no spatial term": dataclasses.replace(
                    base, mrf=dataclasses.replace(base.mrf, spatial_weight=0.0)
                ),
                "saliency seeds in every component (no size gate)": dataclasses.replace(
                    base, attention=dataclasses.replace(base.attention, min_split_area_m2=0.0)
                ),
            }
        )
    for name, cfg in configs.items():
        try:
            res = run(cfg, paths, name == "full method", intrinsics)
        except InputError as exc:
            sys.exit(f"bench_segment: {exc}")
        print(f"== {name}")
        for k, v in res.items():
            print(f"  {k:24s} {v:.3f}")


if __name__ == "__main__":
    main()
