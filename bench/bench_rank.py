"""Benchmark: ranking the segments of real mOSD frames (target ≤ 50 ms per frame).

Usage: ``.venv/bin/python bench/bench_rank.py [N_FRAMES]`` — prints the median time of
feature extraction + SVM ranking per frame, and per segment, over the frames of
``$INTERSEG_DATA/mosd-learn`` segmented with the default segmenter.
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


def main() -> int:
    from hw.replay import list_frames, load_frame
    from perception.features import all_segment_features
    from perception.ranker import load_default
    from perception.segment import segment_frame

    root = Path(
        os.environ.get("INTERSEG_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
    )
    folder = root / "mosd-learn"
    if not folder.is_dir():
        print(f"no data at {folder}", file=sys.stderr)
        return 1
    ap = argparse.ArgumentParser(description="Time feature extraction + SVM ranking per frame.")
    ap.add_argument("n_frames", nargs="?", type=int, default=10, help="frames (default: 10)")
    n = max(1, ap.parse_args().n_frames)
    frames = list_frames(folder)[:: max(1, 45 // n)][:n]
    ranker = load_default()
    rank_s, feat_s, per_seg, sizes = [], [], [], []
    for path in frames:
        seg = segment_frame(load_frame(path))
        ranker.rank(seg)  # warm
        reps = []
        for _ in range(5):
            t = time.perf_counter()
            ranker.rank(seg)
            reps.append(time.perf_counter() - t)
        t = time.perf_counter()
        all_segment_features(seg)
        feat_s.append(time.perf_counter() - t)
        rank_s.append(statistics.median(reps))
        per_seg.append(rank_s[-1] / max(seg.n_segments, 1))
        sizes.append((len(seg.cloud), seg.n_segments))
    print(
        f"frames: {len(frames)}; cloud points median {statistics.median(s[0] for s in sizes):.0f}, "
        f"segments median {statistics.median(s[1] for s in sizes):.0f}"
    )
    print(
        f"rank (features + SVM) per frame: median {1000 * statistics.median(rank_s):.1f} ms, "
        f"max {1000 * max(rank_s):.1f} ms"
    )
    print(f"features alone per frame: median {1000 * statistics.median(feat_s):.1f} ms")
    print(f"per segment: median {1000 * statistics.median(per_seg):.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
