"""Replay dumped pushes through the push tracker (seconds instead of a twin run).

``interseg eval-push --dump DIR --json FILE`` saves, per object trial, the frame before the
first push (``<stem>_push0.npz``, with the id of the pushed hypothesis) and the frame after
each push (``<stem>_push<k>.npz``), all with ground-truth labels. This script feeds them to a
fresh :class:`~perception.push.tracker.PushTracker` exactly as the evaluation does (the pushed
hypothesis chosen by the evaluation's rule from this code's hypotheses; the dumped id when none
qualifies) and prints,
per push, the segmentation ratio and false-positive rate — over all pushes and over the pushes
that moved the object (at least ``--moved`` metres: from the object poses saved with the frames,
else from the run's JSON when given, else the shift of the object's labelled points) — the
relocalisation success of the tracked hypothesis (judged as the evaluation does; on the points
still in view when the poses were saved) and the analysis time.

Run: ``.venv/bin/python bench/bench_push_offline.py DIR [--json FILE] [--set KEY=VALUE] [-v]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from behaviours.commands.eval_push import _tracked_outcome, ratio_fp, relocalisation_ok
from bus.messages import RgbdFrame
from perception.push.cloud import organise
from perception.push.tracker import PushTracker, TrackerConfig
from perception.push.types import Hypothesis

STEM = re.compile(r"^(?P<index>\d+)_(?P<scene>.+)_obj(?P<label>\d+)$")


def load(path: Path) -> tuple[RgbdFrame, int, np.ndarray | None]:
    """A dumped frame, the id of the hypothesis pushed first and the object's pose (if saved)."""
    z = np.load(path)
    labels = z["labels"] if z["labels"].size else None
    frame = RgbdFrame(
        rgb=z["rgb"], depth=z["depth"], K=z["K"], T_world_cam=z["T_world_cam"], labels=labels
    )
    pose = np.asarray(z["T_world_obj"]) if "T_world_obj" in z.files else None
    return frame, int(z["pushed_id"]), pose


def label_shift_m(before: RgbdFrame, after: RgbdFrame, label: int) -> float:
    """Shift of the centroid of the object's labelled points, metres (motion estimate)."""
    assert before.labels is not None and after.labels is not None
    cb, ca = organise(before), organise(after)
    pb = cb.points_world[(before.labels.reshape(-1) == label) & cb.valid]
    pa = ca.points_world[(after.labels.reshape(-1) == label) & ca.valid]
    if len(pb) == 0 or len(pa) == 0:
        return 0.0
    return float(np.linalg.norm(pa.mean(axis=0) - pb.mean(axis=0)))


def choose(hyps: list[Hypothesis], labels: np.ndarray | None, label: int) -> int | None:
    """Id of the hypothesis eval-push pushes: most points on the object, at least half on it."""
    if labels is None:
        return None
    lab = labels.reshape(-1)
    scored = [
        (int((lab[h.pixel_index] == label).sum()), h.id)
        for h in hyps
        if (lab[h.pixel_index] == label).mean() >= 0.5
    ]
    return max(scored, key=lambda s: s[0])[1] if scored else None


def replay(
    dump: Path, config: TrackerConfig, moved_json: dict[int, list[float]], verbose: bool
) -> list[dict[str, Any]]:
    """Rows (one per push) of every object trial in ``dump``."""
    rows: list[dict[str, Any]] = []
    for p0 in sorted(dump.glob("*_push0.npz")):
        stem = p0.name[: -len("_push0.npz")]
        m = STEM.match(stem)
        if m is None:
            continue
        index, label = int(m["index"]), int(m["label"])
        frame, pushed_id, pose = load(p0)
        tracker = PushTracker(config)
        hyps = tracker.observe_before(frame)
        # the hypothesis the evaluation would push with this code (the dumped id names one
        # of the hypotheses of the code that made the dump)
        chosen = choose(hyps, frame.labels, label)
        if chosen is not None:
            pushed_id = chosen
        before = frame
        k = 1
        while (pk := dump / f"{stem}_push{k}.npz").exists():
            after, _, pose_after = load(pk)
            t0 = time.perf_counter()
            c0 = time.process_time()
            a = tracker.observe_after(after, None if tracker.tracked else pushed_id)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            assert after.labels is not None and before.labels is not None
            seg = a.segment_mask if a.segment_mask is not None else np.zeros(1, bool)
            ratio, fp = ratio_fp(seg, after.labels, label)
            T_true = None
            if pose is not None and pose_after is not None:
                T_true = pose_after @ np.linalg.inv(pose)
                moved = float(np.linalg.norm(pose_after[:3, 3] - pose[:3, 3]))
            elif index in moved_json and len(moved_json[index]) >= k:
                moved = moved_json[index][k - 1]
            else:
                moved = label_shift_m(before, after, label)
            row: dict[str, Any] = {
                "stem": stem,
                "push": k,
                "ratio": ratio,
                "fp": fp,
                "moved_m": moved,
                "changed": a.changed,
                "wall_s": wall,
                "cpu_s": cpu,
                "reloc": None,
            }
            o = _tracked_outcome(a)
            if o is not None and o.before is not None:
                ca = organise(after)
                on_obj = ca.points_world[(after.labels.reshape(-1) == label) & ca.valid]
                row["reloc"] = relocalisation_ok(
                    o.T_motion, o.before, before.labels, on_obj, label, T_true=T_true
                )
            rows.append(row)
            if verbose:
                print(
                    f"{stem} push {k}: moved {moved * 100:5.1f} cm ratio {ratio:.3f} "
                    f"fp {fp:.3f} reloc {row['reloc']} {wall:.2f} s — {a.message}",
                    flush=True,
                )
            before, pose = after, pose_after
            k += 1
    return rows


def summarise(rows: list[dict[str, Any]], moved_m: float) -> None:
    """Print the figures."""
    n_push = max((r["push"] for r in rows), default=0)
    for title, sel in (
        ("all pushes", rows),
        (
            f"pushes that moved the object ≥ {moved_m * 100:.0f} cm",
            [r for r in rows if r["moved_m"] >= moved_m],
        ),
    ):
        print(title + ":")
        for k in range(1, n_push + 1):
            rk = [r for r in sel if r["push"] == k]
            if not rk:
                continue
            print(
                f"  push {k}: segmentation ratio {np.mean([r['ratio'] for r in rk]):.3f}, "
                f"false positive rate {np.mean([r['fp'] for r in rk]):.3f} (n={len(rk)})"
            )
        if sel:
            print(
                f"  all: segmentation ratio {np.mean([r['ratio'] for r in sel]):.3f}, "
                f"false positive rate {np.mean([r['fp'] for r in sel]):.3f} (n={len(sel)})"
            )
        rel = [bool(r["reloc"]) for r in sel if r["reloc"] is not None]
        if rel:
            print(f"  relocalisation success {np.mean(rel):.3f} (n={len(rel)})")
    ch = [r for r in rows if r["changed"]]
    if ch:
        print(
            f"analysis per push: median {statistics.median(r['wall_s'] for r in ch):.3f} s wall, "
            f"{statistics.median(r['cpu_s'] for r in ch):.3f} s CPU (n={len(ch)})"
        )


def moved_from_json(path: Path | None) -> dict[int, list[float]]:
    """``object_moved_m`` per push of each object trial of an ``eval-push --json`` file."""
    if path is None:
        return {}
    objects = json.loads(path.read_text())["details"]["objects"]
    return {
        i: [float(r.get("object_moved_m", 0.0)) for r in o["per_push"]]
        for i, o in enumerate(objects)
    }


def configure(settings: list[str]) -> TrackerConfig:
    """A tracker config with ``section.field=value`` overrides (``verify.max_jump_m=0.008``)."""
    cfg = TrackerConfig()
    for item in settings:
        key, _, text = item.partition("=")
        section, _, name = key.rpartition(".")
        value: Any = json.loads(text.lower() if text.lower() in ("true", "false") else text)
        if section:
            sub = getattr(cfg, section)
            if isinstance(getattr(sub, name), tuple):
                value = tuple(value)
            cfg = dataclasses.replace(cfg, **{section: dataclasses.replace(sub, **{name: value})})
        else:
            cfg = dataclasses.replace(cfg, **{name: value})
    return cfg


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("dump", type=Path, nargs="+", help="folders written by eval-push --dump")
    ap.add_argument("--json", type=Path, nargs="*", default=[], help="the runs' --json files")
    ap.add_argument("--moved", type=float, default=0.03, help="'moved' threshold, metres")
    ap.add_argument("-v", "--verbose", action="store_true", help="one line per push")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a parameter"
    )
    args = ap.parse_args()
    if args.json and len(args.json) != len(args.dump):
        ap.error("give one --json file per dump folder")
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    config = configure(args.set)
    for i, d in enumerate(args.dump):
        rows += replay(
            d, config, moved_from_json(args.json[i] if args.json else None), args.verbose
        )
    summarise(rows, args.moved)
    print(f"replay took {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
