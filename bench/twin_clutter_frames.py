"""Write labelled cluttered twin frames as an OCID-style RGB-D folder for ``interseg eval``.

Each seed gives one random scene of ``--objects`` touching models (``--models``), rendered
once by the twin's head camera; the folder gets ``rgb/``, ``depth/`` (uint16 mm), ``label/``
(OCID convention: 0 nothing, 2 table/floor, 3 + i scene object i) and ``intrinsics.json``.
Evaluate with ``interseg eval OUT --interact oracle`` (recorded frames are taken in the camera
frame, as the real data are).

Usage::

    python bench/twin_clutter_frames.py --out /tmp/twin --models /tmp/ycb_dev \
        --objects 12 --seeds 35000 35001 35002
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np


def main() -> int:
    """Render and write the frames."""
    from sim.random_scenes import NoLayout, random_scene
    from sim.twin import Twin

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--models", type=Path, required=True)
    p.add_argument("--objects", type=int, default=12)
    p.add_argument("--gap-cm", type=float, nargs=2, default=[0.0, 0.5])
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    args = p.parse_args()
    for sub in ("rgb", "depth", "label"):
        (args.out / sub).mkdir(parents=True, exist_ok=True)
    gap = (args.gap_cm[0] / 100.0, args.gap_cm[1] / 100.0)
    for s in args.seeds:
        try:
            scene = random_scene(args.objects, s, models_dir=args.models, gap_m=gap)
        except NoLayout as exc:
            print(f"seed {s}: {exc}")
            continue
        with Twin(scene) as twin:
            twin.run_for(0.5)
            frame = twin.head.capture()
        K = frame.K
        (args.out / "intrinsics.json").write_text(
            json.dumps({"fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2]})
        )
        name = f"seed{s}.png"
        cv2.imwrite(str(args.out / "rgb" / name), np.ascontiguousarray(frame.rgb[..., ::-1]))
        depth_mm = np.clip(np.nan_to_num(frame.depth) * 1000.0, 0, 65535).round()
        cv2.imwrite(str(args.out / "depth" / name), depth_mm.astype(np.uint16))
        assert frame.labels is not None
        lab = np.where(frame.labels > 0, frame.labels + 2, 2).astype(np.uint16)
        cv2.imwrite(str(args.out / "label" / name), lab)
        n = len(np.unique(frame.labels[frame.labels > 0]))
        print(f"seed {s}: {n} objects visible of {args.objects}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
