"""Benchmark of the push analysis on synthetic pushes (prints medians).

Each trial renders a 320×240 scene (76 800 points, about the paper's 65 000) of five boxes on a
textured table, moves one box rigidly three times (5–15 cm, up to ±35°) and lets the push
tracker analyse each push (told the push's intended displacement, as the eval tells it the
plan's). Reported: time of ``observe_after`` (change detection + hypotheses + relocalisation
+ verification), time of hypothesis generation, segmentation ratio / false-positive rate
after each push for the improved tracker and for the paper's extension rule, and
relocalisation success and time of our colour ICP against Open3D's coloured ICP started from
the same poses.

Run: ``.venv/bin/python bench/bench_push.py [--trials N]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import statistics
import time
from dataclasses import dataclass, field

import numpy as np

from bus.messages import RgbdFrame
from perception.push.colour_icp import initial_poses, relocalise_open3d, transform
from perception.push.synthetic import SyntheticBox, render
from perception.push.tracker import PushTracker, TrackerConfig
from perception.push.types import PushAnalysis
from perception.push.verify import VerifyConfig

COLOURS = [(200, 40, 40), (40, 60, 200), (40, 170, 60), (230, 200, 40), (150, 60, 170)]


def random_boxes(rng: np.random.Generator) -> list[SyntheticBox]:
    boxes: list[SyntheticBox] = []
    while len(boxes) < 5:
        c = (float(rng.uniform(-0.15, 0.15)), float(rng.uniform(-0.08, 0.12)))
        if any(np.hypot(c[0] - b.center_xy[0], c[1] - b.center_xy[1]) < 0.085 for b in boxes):
            continue
        size = tuple(float(v) for v in rng.uniform([0.04, 0.04, 0.04], [0.08, 0.08, 0.11]))
        i = len(boxes)
        boxes.append(
            SyntheticBox(c, size, float(rng.uniform(-1, 1)), COLOURS[i], striped=bool(i % 2))  # type: ignore[arg-type]
        )
    return boxes


def on_object(T: np.ndarray, pts: np.ndarray, box: SyntheticBox) -> float:
    q = transform(np.linalg.inv(box.pose()), transform(T, pts))
    half = np.asarray(box.size_m) / 2
    inside = np.all(np.abs(q) <= half + 0.004, axis=1)
    return float(np.mean(inside & (np.min(half - np.abs(q), axis=1) < 0.004)))


def touching(n: int) -> None:
    """Two touching, similarly coloured boxes pushed so that they move differently."""
    configs = {
        "improved": TrackerConfig(),
        "paper": TrackerConfig(
            verify=VerifyConfig(consistent_extension=False, continuous_extension=False)
        ),
    }
    res: dict[str, list[tuple[float, float]]] = {k: [] for k in configs}
    rng = np.random.default_rng(0)
    green = SyntheticBox((-0.11, 0.07), (0.05, 0.09, 0.05), 0.2, (40, 180, 60))
    for _ in range(n):
        a = SyntheticBox((0.0, 0.0), (0.07, 0.06, 0.09), 0.0, (200, 40, 40))
        w = float(rng.uniform(0.05, 0.07))
        b = SyntheticBox((0.035 + w / 2 + 0.001, 0.0), (w, 0.06, 0.06), 0.0, (200, 60, 50))
        m1 = (
            float(rng.uniform(0.05, 0.09)),
            float(rng.uniform(-0.03, 0.03)),
            float(rng.uniform(-0.4, 0.4)),
        )
        m2 = (
            m1[0] + float(rng.uniform(-0.02, 0.02)),
            m1[1] + float(rng.uniform(0.03, 0.06)),
            float(rng.uniform(-0.5, 0.5)),
        )
        f0 = render([a, b, green])
        f1 = render([a.moved(*m1), b.moved(*m2), green])
        assert f0.labels is not None and f1.labels is not None
        for name, cfg in configs.items():
            tr = PushTracker(cfg)
            hyps = tr.observe_before(f0)
            lab = f0.labels.reshape(-1)
            pushed = max(hyps, key=lambda h: int((lab[h.pixel_index] == 1).sum()))
            an = tr.observe_after(f1, pushed.id)
            segm = an.segment_mask.reshape(-1) if an.segment_mask is not None else np.zeros(1, bool)
            gt = f1.labels.reshape(-1) == 1
            ratio = float((segm & gt).sum() / max(1, gt.sum()))
            fp = float((segm & ~gt).sum() / segm.sum()) if segm.any() else 0.0
            res[name].append((ratio, fp))
    for name, rows in res.items():
        r, f = np.mean(rows, axis=0)
        print(
            f"touching, moved differently ({name}, n={n}): segmentation ratio {r:.3f}, FP {f:.3f}"
        )


@dataclass
class Tally:
    """What the trials measured: times (s), points, segmentation per tracker and push, and
    relocalisation outcomes (ours on every push, Open3D's on the pushes compared)."""

    pushes: int
    configs: dict[str, TrackerConfig]
    t_after: list[float] = field(default_factory=list)
    c_after: list[float] = field(default_factory=list)
    t_before: list[float] = field(default_factory=list)
    n_points: list[int] = field(default_factory=list)
    seg: dict[str, list[list[tuple[float, float]]]] = field(default_factory=dict)
    ours_ok: list[bool] = field(default_factory=list)
    o3d_ok: list[bool] = field(default_factory=list)
    ours_s: list[float] = field(default_factory=list)
    o3d_s: list[float] = field(default_factory=list)
    pair_ok: list[bool] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.seg = {k: [[] for _ in range(self.pushes)] for k in self.configs}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--pushes", type=int, default=3)
    ap.add_argument("--open3d-all", action="store_true", help="compare on every push")
    ap.add_argument("--no-open3d", action="store_true", help="skip the Open3D comparison")
    ap.add_argument("--touching", type=int, default=6, help="touching-pair trials")
    args = ap.parse_args()
    configs = {
        "improved": TrackerConfig(),
        "paper": TrackerConfig(
            verify=VerifyConfig(consistent_extension=False, continuous_extension=False)
        ),
    }
    tally = Tally(args.pushes, configs)
    for trial in range(args.trials):
        frames, states, moves = pushed_scene(np.random.default_rng(trial), args.pushes)
        for name, cfg in configs.items():
            track_trial(tally, name, cfg, frames, states, moves, args)
    touching(args.touching)
    report(tally)


def pushed_scene(
    rng: np.random.Generator, pushes: int
) -> tuple[list[RgbdFrame], list[SyntheticBox], list[tuple[float, float, float]]]:
    """Five random boxes, the first moved ``pushes`` times: the frames before and after each
    move, the first box's state in each, and the moves (dx, dy metres, yaw radians)."""
    boxes = random_boxes(rng)
    moves = []
    for _ in range(pushes):
        ang = rng.uniform(-np.pi, np.pi)
        dist = rng.uniform(0.05, 0.15)
        moves.append((dist * np.cos(ang), dist * np.sin(ang), float(rng.uniform(-0.6, 0.6))))
    frames, states = [render(boxes)], [boxes[0]]
    box = boxes[0]
    for m in moves:
        box = box.moved(*m)
        states.append(box)
        frames.append(render([box, *boxes[1:]]))
    return frames, states, moves


def track_trial(
    tally: Tally,
    name: str,
    cfg: TrackerConfig,
    frames: list[RgbdFrame],
    states: list[SyntheticBox],
    moves: list[tuple[float, float, float]],
    args: argparse.Namespace,
) -> None:
    """Track the pushes of one trial with tracker ``name``; its figures into ``tally`` (the
    times and relocalisations of the improved tracker only)."""
    tracker = PushTracker(cfg)
    t0 = time.perf_counter()
    hyps = tracker.observe_before(frames[0])
    if name == "improved":
        tally.t_before.append(time.perf_counter() - t0)
        tally.n_points.append(int((frames[0].depth > 0).sum()))
    assert frames[0].labels is not None
    lab0 = frames[0].labels.reshape(-1)
    pushed = max(hyps, key=lambda h: int((lab0[h.pixel_index] == 1).sum()))
    for k in range(args.pushes):
        t0 = time.perf_counter()
        c0 = time.process_time()
        # the push's intended displacement, as the eval passes the plan's
        push = np.array([moves[k][0], moves[k][1], 0.0])
        a = tracker.observe_after(frames[k + 1], None if k else pushed.id, push_vector=push)
        dt = time.perf_counter() - t0
        dc = time.process_time() - c0
        segm = a.segment_mask.reshape(-1) if a.segment_mask is not None else np.zeros(1, bool)
        labels = frames[k + 1].labels
        assert labels is not None
        gt = labels.reshape(-1) == 1
        ratio = float((segm & gt).sum() / max(1, gt.sum()))
        fp = float((segm & ~gt).sum() / segm.sum()) if segm.any() else 0.0
        tally.seg[name][k].append((ratio, fp))
        if name != "improved":
            continue
        tally.t_after.append(dt)
        tally.c_after.append(dc)
        relocalisation(
            tally,
            tracker,
            a,
            states[k + 1],
            cfg,
            compare=not args.no_open3d and (k == 0 or args.open3d_all),
        )


def relocalisation(
    tally: Tally,
    tracker: PushTracker,
    a: PushAnalysis,
    state: SyntheticBox,
    cfg: TrackerConfig,
    compare: bool,
) -> None:
    """Whether the tracked object's accepted motion lands on the box's true place (and, with
    ``compare``, Open3D's coloured ICP from the same starts), and how long each took."""
    tid = a.objects[0].id if a.objects else None
    o = next((o for o in a.outcomes if o.accepted and o.hypothesis_id == tid), None)
    ctx = tracker.last_context
    if o is None or o.before is None or ctx is None:
        return
    pts = o.before.points_world
    tally.ours_ok.append(on_object(o.T_motion, pts, state) > 0.8)
    tally.ours_s.append(o.seconds)
    if not compare:
        return  # Open3D is slow: compare on the first push of each trial
    tally.pair_ok.append(tally.ours_ok[-1])
    starts = [
        ("old_pose", np.eye(4)),
        *initial_poses(pts, o.before.chroma, ctx.regions, ctx.up, cfg.icp),
    ]
    v = ctx.after.valid
    T3, _f, s3 = relocalise_open3d(
        pts, o.before.rgb, ctx.after.points_world[v], ctx.after.rgb[v], starts
    )
    tally.o3d_ok.append(on_object(T3, pts, state) > 0.8)
    tally.o3d_s.append(s3)


def report(t: Tally) -> None:
    """Print the medians and means of ``t``."""
    med = statistics.median
    print(f"points per frame: median {med(t.n_points)}")
    print(
        f"analysis after a push (observe_after): median {med(t.t_after):.3f} s, "
        f"max {max(t.t_after):.3f} s (n={len(t.t_after)})"
    )
    print(
        f"analysis CPU time (process_time, all threads): median {med(t.c_after):.3f} s — "
        "wall time above depends on how loaded the machine is (see uptime)"
    )
    print(f"hypothesis generation (observe_before): median {med(t.t_before):.3f} s")
    for name in t.configs:
        for k in range(t.pushes):
            r = [x[0] for x in t.seg[name][k]]
            f = [x[1] for x in t.seg[name][k]]
            print(
                f"{name:9s} push {k + 1}: segmentation ratio mean {np.mean(r):.3f} "
                f"(median {med(r):.3f}), false positive rate mean {np.mean(f):.3f}"
            )
    if not t.o3d_ok:
        print(f"relocalisation success: ours {np.mean(t.ours_ok):.3f} (n={len(t.ours_ok)})")
        return
    print(
        f"relocalisation success: ours {np.mean(t.ours_ok):.3f} (n={len(t.ours_ok)}); on the "
        f"{len(t.o3d_ok)} pushes compared: ours {np.mean(t.pair_ok):.3f}, "
        f"Open3D coloured ICP {np.mean(t.o3d_ok):.3f}"
    )
    print(
        f"relocalisation time per hypothesis: ours median {med(t.ours_s):.3f} s, "
        f"Open3D coloured ICP median {med(t.o3d_s):.3f} s (same starts)"
    )


if __name__ == "__main__":
    main()
