"""Record the perception node's requests of an exploration run, and replay them offline.

The twin runs in real time and is not deterministic, so two code versions cannot be compared
on one twin run. This records every ``perception/segment`` and ``perception/push_track``
request of ``interseg eval explore`` (in the order the service served them) and replays them
through a fresh :class:`~perception.service.PerceptionService` of this checkout: per handler,
the calls and the thread-CPU seconds they took, and with ``--compare`` whether every reply is
the same as a replay by another checkout (labels, masks, verification, hypotheses).

Run::

    .venv/bin/python bench/bench_perception_replay.py record OUT.pkl -- \\
        --random 1 --seed K --models DIR --objects 8 --json RESULTS.json
    .venv/bin/python bench/bench_perception_replay.py replay OUT.pkl [--profile N] \\
        [--save REPLIES.pkl] [--compare OTHER_REPLIES.pkl [--ignore message]]

Each segmentation reply is scored against the request frame's ground-truth labels (objects
with overlap F ≥ 0.75). ``--profile N`` prints the N functions of most cumulative time.

CPU seconds are the serving thread's (``time.thread_time``), robust to the machine's load.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import cProfile
import functools
import pickle
import pstats
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np

HANDLERS = ("segment", "push_track")


def record(out: str, rest: list[str]) -> int:
    """Run ``eval explore`` with the handlers' requests appended to a list; pickle it."""
    import perception.service as psvc
    from behaviours.cli import main as cli_main

    calls: list[tuple[int, str, Any]] = []
    lock = threading.Lock()
    svc = psvc.PerceptionService
    # one service per scene: the id of the instance keeps the scenes apart
    for name in HANDLERS:
        fn = getattr(svc, name)

        def wrapper(self: Any, req: Any, _fn: Callable[..., Any] = fn, _name: str = name) -> Any:
            with lock:
                calls.append((id(self), _name, req))
            return _fn(self, req)

        setattr(svc, name, functools.wraps(fn)(wrapper))
    code = int(cli_main(["eval", "explore", *rest]))
    with open(out, "wb") as f:
        pickle.dump(calls, f)
    print(f"{len(calls)} requests recorded in {out}")
    return code


def _summary(reply: Any) -> dict[str, Any]:
    """The parts of a reply the comparison looks at."""
    out: dict[str, Any] = {}
    for key in ("labels", "label_image", "mask", "followed_masks", "points_world"):
        v = getattr(reply, key, None)
        if isinstance(v, np.ndarray):
            out[key] = v.copy()
    for key in (
        "n_segments",
        "followed_sessions",
        "verified",
        "pushes",
        "n_hypotheses",
        "changed",
        "moved",
        "n_verified",
        "n_objects",
        "accepted",
        "ended",
        "message",
    ):
        if hasattr(reply, key):
            out[key] = getattr(reply, key)
    segs = getattr(reply, "segments", None)
    if segs is not None:
        out["n_segments"] = len(segs)
    return out


def _same(a: dict[str, Any], b: dict[str, Any], ignore: tuple[str, ...] = ()) -> list[str]:
    diff = []
    for key in sorted((set(a) | set(b)) - set(ignore)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not (
                isinstance(x, np.ndarray)
                and isinstance(y, np.ndarray)
                and x.shape == y.shape
                and np.allclose(x, y, atol=1e-9)
            ):
                diff.append(key)
        elif x != y:
            diff.append(key)
    return diff


def replay(
    path: str,
    save: str | None,
    compare: str | None,
    profile: int = 0,
    ignore: tuple[str, ...] = (),
) -> int:
    """Feed the recorded requests to fresh services; CPU per handler; optional comparison."""
    from behaviours.run_metrics import object_scores
    from perception.service import PerceptionService

    prof = cProfile.Profile() if profile else None

    with open(path, "rb") as f:
        calls = pickle.load(f)
    services: dict[int, PerceptionService] = {}
    cpu: dict[str, float] = defaultdict(float)
    n: dict[str, int] = defaultdict(int)
    replies: list[dict[str, Any]] = []
    seg_good: dict[str, int] = defaultdict(int)
    seg_objects: dict[str, int] = defaultdict(int)
    seg_f: dict[str, float] = defaultdict(float)
    for owner, name, req in calls:
        svc = services.setdefault(owner, PerceptionService(rank=lambda seg: []))
        c0 = time.thread_time()
        if prof is not None:
            prof.enable()
        try:
            reply = getattr(svc, name)(req)
            summary = _summary(reply)
        except Exception as exc:  # a recorded request that failed then too
            summary = {"error": f"{type(exc).__name__}: {exc}"}
        key = name
        if name == "push_track":
            key = f"push_track {req.phase.value}"
        elif req.follow_sessions:
            key = "segment (with follows)"
        if prof is not None:
            prof.disable()
        cpu[key] += time.thread_time() - c0
        if name == "segment" and "labels" in summary and req.frame.labels is not None:
            scores = object_scores(summary["labels"], req.frame.labels)
            good = sum(f >= 0.75 for f in scores.values())
            seg_good[key] += good
            seg_objects[key] += len(scores)
            seg_f[key] += sum(scores.values())
            summary["segmented"] = good
        n[key] += 1
        replies.append(summary)
    print(f"{len(calls)} requests, {len(services)} scenes")
    print(f"{'handler':28s} {'calls':>6s} {'CPU s':>8s} {'CPU s/call':>10s}")
    for key in sorted(cpu):
        print(f"{key:28s} {n[key]:6d} {cpu[key]:8.2f} {cpu[key] / n[key]:10.3f}")
    print(f"{'all':28s} {sum(n.values()):6d} {sum(cpu.values()):8.2f}")
    for key in sorted(seg_objects):
        k = max(seg_objects[key], 1)
        print(
            f"{key}: objects with F >= 0.75 {seg_good[key]} of {seg_objects[key]} "
            f"(over every reply), mean F {seg_f[key] / k:.3f}"
        )
    if prof is not None:
        pstats.Stats(prof, stream=sys.stdout).sort_stats("cumulative").print_stats(profile)
    if save:
        with open(save, "wb") as f:
            pickle.dump(replies, f)
    if compare:
        with open(compare, "rb") as f:
            other = pickle.load(f)
        if len(other) != len(replies):
            print(f"compare: {len(other)} replies there, {len(replies)} here")
            return 1
        pairs = enumerate(zip(replies, other, strict=True))
        bad = [(i, d) for i, (a, b) in pairs if (d := _same(a, b, ignore))]
        but = f" (but their {', '.join(ignore)})" if ignore else ""
        print(f"compare: {len(replies) - len(bad)} of {len(replies)} replies the same{but}")
        for i, d in bad[:20]:
            print(f"  request {i} ({calls[i][1]}): differs in {', '.join(d)}")
        return 1 if bad else 0
    return 0


def main() -> int:
    argv = sys.argv[1:]
    ours, rest = (
        (argv[: argv.index("--")], argv[argv.index("--") + 1 :]) if "--" in argv else (argv, [])
    )
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="run eval explore (arguments after --), keep the requests")
    r.add_argument("out")
    q = sub.add_parser("replay", help="replay recorded requests through this checkout")
    q.add_argument("path")
    q.add_argument("--save", help="the replies' summaries, for --compare by another checkout")
    q.add_argument("--compare", help="replies saved by another checkout's replay")
    q.add_argument(
        "--ignore",
        action="append",
        default=[],
        metavar="FIELD",
        help="a reply field --compare leaves out, e.g. message (repeatable; default: none)",
    )
    q.add_argument("--profile", type=int, default=0, help="print the N most costly functions")
    args = p.parse_args(ours)
    if args.cmd == "record":
        return record(args.out, rest)
    return replay(args.path, args.save, args.compare, args.profile, tuple(args.ignore))


if __name__ == "__main__":
    sys.exit(main())
