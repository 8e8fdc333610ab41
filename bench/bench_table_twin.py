"""The table plane on twin frames: random scenes, before and after objects are disturbed.

For each random scene (:func:`sim.random_scenes.random_scene`) the twin renders a frame, then, three
times, moves about half of the objects a few centimetres (a quarter of those are also tipped
over by 90 degrees), lets them settle and renders again — the frames an exploration sees after
its pushes. Each frame goes through :func:`perception.cloud.frame_to_cloud`; printed per frame:
the plane's height error at the table centre against the twin's table top, the share of the
object pixels kept and how many objects keep any point. A plane more than 1 cm off is a
failure.

    .venv/bin/python bench/bench_table_twin.py --models DIR --seed K --scenes N --objects 8
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse

import numpy as np
from scipy.spatial.transform import Rotation

from perception.cloud import frame_to_cloud
from sim.random_scenes import NoLayout, random_scene
from sim.twin import Twin

CENTRE_XY = (0.55, 0.0)  # the table centre the plane's height is read at, metres


def _disturb(twin: Twin, rng: np.random.Generator) -> None:
    """Move about half of the objects a few cm, tip a quarter of those, let them settle."""
    with twin.locked() as c:
        for body in twin.objects:
            if rng.random() < 0.5:
                pos, quat = c.getBasePositionAndOrientation(body)
                d = rng.normal(0.0, 0.04, 2)
                rot = Rotation.from_quat(quat)
                if rng.random() < 0.25:
                    rot = Rotation.from_euler("x", 90, degrees=True) * rot
                new = (pos[0] + d[0], pos[1] + d[1], pos[2] + 0.03)
                c.resetBasePositionAndOrientation(body, new, rot.as_quat())
        for _ in range(480):  # 2 s of physics
            c.stepSimulation()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default=None, help="folder of URDFs (default: development mix)")
    ap.add_argument("--seed", type=int, default=9800, help="first scene seed")
    ap.add_argument("--scenes", type=int, default=13, help="scene seeds tried")
    ap.add_argument("--objects", type=int, default=8, help="objects per scene")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    errors: list[float] = []
    kept: list[float] = []
    for seed in range(args.seed, args.seed + args.scenes):
        try:
            scene = random_scene(args.objects, seed, args.models, gap_m=(0.0, 0.03))
        except NoLayout:
            print(f"seed {seed}: no layout, skipped", file=sys.stderr)
            continue
        twin = Twin(scene)
        try:
            table_z = twin.config.table_top_z_m
            for stage in range(4):
                if stage:
                    _disturb(twin, rng)
                frame = twin.head.capture()
                cloud = frame_to_cloud(frame)
                p = cloud.plane
                z = -(p[3] + p[0] * CENTRE_XY[0] + p[1] * CENTRE_XY[1]) / p[2]
                assert frame.labels is not None
                objects = frame.labels.reshape(-1) > 0
                ours = np.zeros_like(objects)
                ours[cloud.pixel_members] = True
                share = float(np.count_nonzero(ours & objects) / max(1, np.count_nonzero(objects)))
                present = (
                    len(set(np.unique(cloud.gt_labels)) - {0}) if cloud.gt_labels is not None else 0
                )
                errors.append(z - table_z)
                kept.append(share)
                print(
                    f"seed {seed} disturbance {stage}: plane {1000 * (z - table_z):+.1f} mm, "
                    f"object pixels kept {share:.2f}, objects with points {present}",
                    flush=True,
                )
        finally:
            twin.close()
    err = np.abs(np.asarray(errors))
    print(
        f"{len(err)} frames: {int(np.sum(err > 0.01))} planes more than 1 cm off, "
        f"median |error| {1000 * float(np.median(err)):.1f} mm, "
        f"mean object pixels kept {float(np.mean(kept)):.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
