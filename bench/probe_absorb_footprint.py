"""How often a segment lying on a verified object is the object's (perception.known_objects.
absorb_on_footprint), on rendered twin scenes without pushes.

Each random scene (seeds K…, the given models) is rendered once from the exploration's camera
and segmented as the perception service segments it. Every ground-truth object with a segment
then stands for a verified object once: the segment holding most of its pixels is its known
mask (what a push verified), no motion is known, and the rule is applied. Each segment it joins
to the object is counted as the object's (most of its pixels are the object's in the ground
truth) or another object's (a wrong join). A segment of the object that stays apart is counted
too (what the rule leaves to a push).

Run: ``PYTHONPATH=. python bench/probe_absorb_footprint.py --models DIR --seed K [--scenes N]
[--objects 4] [--gap-cm 0 3]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import dataclasses

import numpy as np

#: The distances across the table (metres) at which the shares are reported.
NEARS = (0.008, 0.012, 0.015, 0.02)


def _shares(seg, known: np.ndarray) -> dict[int, list[float]]:  # type: ignore[no-untyped-def]
    """Per segment of ``seg`` outside ``known`` (H, W): the share of its points within each of
    :data:`NEARS` across the table of the known object's points and not above its top + 1 cm."""
    from scipy.spatial import cKDTree

    from perception.segment import known_owners

    own = known_owners(seg.cloud, [known])
    pts = seg.cloud.points_world
    R = seg.cloud.table_axes()
    up, d0 = seg.cloud.plane[:3], float(seg.cloud.plane[3])
    mine = pts[own == 1]
    if not len(mine):
        return {}
    tree = cKDTree(mine @ R[:2].T)
    top = float(np.max(mine @ up + d0))
    labels = np.asarray(seg.labels)
    out: dict[int, list[float]] = {}
    for sid in np.unique(labels[(labels > 0) & (own == 0)]):
        p = pts[labels == sid]
        d, _ = tree.query(p @ R[:2].T, k=1)
        low = p @ up + d0 <= top + 0.01
        out[int(sid)] = [float(np.mean((d <= n) & low)) for n in NEARS]
    return out


def main() -> None:
    from behaviours.config import AppConfig
    from perception.known_objects import absorb_on_footprint
    from perception.segment import impose_known, segment_frame
    from sim.random_scenes import random_scene
    from sim.twin import Twin

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", type=Path, required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--objects", type=int, default=4)
    ap.add_argument("--gap-cm", type=float, nargs=2, default=(0.0, 3.0))
    args = ap.parse_args()
    app = AppConfig()
    seg_cfg = app.perception.segment
    gap = (args.gap_cm[0] / 100.0, args.gap_cm[1] / 100.0)
    todo = [
        random_scene(args.objects, args.seed + i, args.models, gap_m=gap)
        for i in range(args.scenes)
    ]
    cfg = dataclasses.replace(app.sim, models_dir=str(args.models), idle_speed_factor=0.0)
    right = wrong = left = tests = 0
    rows: list[tuple[str, list[float]]] = []
    with Twin(todo[0], config=cfg) as twin:
        for sc in todo:
            twin.reset(sc)
            twin.run_for(0.3)
            frame = twin.head.capture()
            assert frame.labels is not None
            seg = segment_frame(frame, seg_cfg)
            lab = seg.label_image()
            gt = frame.labels
            for obj in np.unique(gt[gt > 0]):
                on = lab[(gt == obj) & (lab > 0)]
                if not len(on):
                    continue
                tests += 1
                known = lab == int(np.bincount(on).argmax())
                s2 = impose_known(seg, [known], seg_cfg.min_segment_points)
                out, _ = absorb_on_footprint(s2, [known], [None], seg_cfg.min_segment_points)
                l2, l3 = s2.label_image(), out.label_image()
                mine = int(np.bincount(l3[known & (l3 > 0)]).argmax())
                shares = _shares(s2, known)
                for sid in np.unique(l2[(l2 > 0) & ~known]):
                    part = l2 == sid
                    owner = np.bincount(gt[part]).argmax()
                    kind = "own" if owner == obj else "other"
                    sh = shares.get(int(sid))
                    if sh is not None and max(sh) > 0:
                        rows.append((kind, sh))
                    joined = np.count_nonzero(l3[part] == mine) > 0.5 * np.count_nonzero(part)
                    if joined:
                        right += int(owner == obj)
                        wrong += int(owner != obj)
                        if owner != obj:
                            print(f"{sc.name} object {obj}: took a segment of object {owner}")
                    elif owner == obj:
                        left += 1
            print(f"{sc.name}: done", flush=True)
    for near in NEARS:
        i = NEARS.index(near)
        for share in (0.6, 0.7, 0.8, 0.9):
            own = sum(1 for k, sh in rows if k == "own" and sh[i] >= share)
            other = sum(1 for k, sh in rows if k == "other" and sh[i] >= share)
            print(f"near {near * 1000:.0f} mm, share >= {share}: joins {own} own, {other} other")
    print(
        f"{tests} verified objects: joined {right} of their own segments and {wrong} of "
        f"another object's; {left} of their own left apart"
    )


if __name__ == "__main__":
    main()
