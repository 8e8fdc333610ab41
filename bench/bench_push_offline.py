"""Replay dumped pushes through the push tracker (seconds instead of a twin run).

``interseg eval push --dump DIR --json FILE`` saves, per object trial, the frame before the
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

With ``--recognition`` it replays Table I instead: a descriptor learned as the evaluation
learns it (after the second push the hand made) is looked for in the frames ``eval push
--dump`` saved for Table I (``<stem>_<condition>.npz``, the conditions of ``CONDITIONS``)
and scored by the evaluation's own rule; ``-v`` says per trial why a recognition failed,
``--json`` compares with the evaluation's outcomes, ``--dset`` overrides descriptor
parameters.

Run: ``.venv/bin/python bench/bench_push_offline.py DIR [--json FILE] [--set KEY=VALUE] [-v]
[--recognition [--dset KEY=VALUE]]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import dataclasses
import json
import statistics
import time
from typing import Any

import numpy as np

from behaviours.commands.eval_push.replay import (
    CONDITIONS,
    replay,
    replay_recognition,
)
from perception.push.descriptor import DescriptorConfig
from perception.push.tracker import TrackerConfig


def summarise_recognition(
    res: dict[str, list[bool]], skipped: int, pairs: list[tuple[str, str, bool, bool]]
) -> None:
    """Print Table I (and the agreement with the eval's own outcomes)."""
    print(
        "Table I: "
        + ", ".join(f"{c} {np.mean(v) if v else 0.0:.3f} (n={len(v)})" for c, v in res.items())
    )
    print(f"skipped {skipped} trial(s) with a model but no Table I frames (the eval had none)")
    if pairs:
        agree = sum(e == r for _, _, e, r in pairs)
        print(f"agreement with the eval's outcomes: {agree} of {len(pairs)}")
        for stem, cond, e, r in pairs:
            if e != r:
                print(f"  {stem} {cond}: eval {e}, replay {r}")
        for cond in CONDITIONS:
            ev = [e for _, c, e, _ in pairs if c == cond]
            if ev:
                print(f"  eval {cond} on these: {np.mean(ev):.3f} (n={len(ev)})")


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


def configure_descriptor(settings: list[str]) -> DescriptorConfig:
    """A descriptor config with ``field=value`` overrides (``accept_distance_m=0.006``)."""
    cfg = DescriptorConfig()
    for item in settings:
        name, _, text = item.partition("=")
        value: Any = json.loads(text.lower() if text.lower() in ("true", "false") else text)
        if isinstance(getattr(cfg, name), tuple):
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        cfg = dataclasses.replace(cfg, **{name: value})
    return cfg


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
    ap.add_argument(
        "--recognition",
        action="store_true",
        help="Table I instead: learn as the eval does, recognise in the dumped Table I frames",
    )
    ap.add_argument(
        "--dset",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a descriptor parameter (with --recognition)",
    )
    args = ap.parse_args()
    if args.json and len(args.json) != len(args.dump):
        ap.error("give one --json file per dump folder")
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    config = configure(args.set)
    if args.recognition:
        dconfig = configure_descriptor(args.dset)
        res: dict[str, list[bool]] = {c: [] for c in CONDITIONS}
        skipped = 0
        pairs: list[tuple[str, str, bool, bool]] = []
        for i, d in enumerate(args.dump):
            ej = json.loads(args.json[i].read_text()) if args.json else None
            r, s, p = replay_recognition(d, config, dconfig, args.verbose, ej)
            for c in CONDITIONS:
                res[c] += r[c]
            skipped += s
            pairs += p
        summarise_recognition(res, skipped, pairs)
        print(f"replay took {time.perf_counter() - t0:.0f} s")
        return
    for i, d in enumerate(args.dump):
        rows += replay(
            d, config, moved_from_json(args.json[i] if args.json else None), args.verbose
        )
    summarise(rows, args.moved)
    print(f"replay took {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
