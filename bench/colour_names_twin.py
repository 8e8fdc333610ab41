"""Colour names on twin scenes: per segment the scene colour of the object it mostly covers
(recoloured models only), the name a plain majority of point names gives and the name
perception gives; a last line counts them.

    python bench/colour_names_twin.py MODELS_DIR SEED [SEED ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from perception import attributes
from perception.segment import segment_frame
from sim.head import TwinHead
from sim.random_scenes import random_scene
from sim.twin import Twin

N_OBJECTS = 4


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", type=Path, help="folder of X.urdf + X/ models (e.g. /tmp/ycb_dev)")
    ap.add_argument("seeds", nargs="+", type=int, help="random_scene seeds")
    args = ap.parse_args(argv)
    if not args.models.is_dir():
        print(f"colour_names_twin: no models folder {args.models}", file=sys.stderr)
        return 2
    n = right_majority = right_name = changed = 0
    for seed in args.seeds:
        scene = random_scene(N_OBJECTS, seed, models_dir=args.models)
        with Twin(scene) as twin:
            head = TwinHead(twin)
            head.set_camera(scene.camera)
            frame = head.capture()
        seg = segment_frame(frame)
        image = seg.label_image()
        gt = np.asarray(frame.labels)
        for s in seg.segments:
            objs = gt[(image == s.id) & (gt > 0)]
            if not len(objs):
                continue
            obj = scene.objects[int(np.bincount(objs).argmax()) - 1]
            names = attributes.color_names(seg.cloud.colors[seg.labels == s.id]).astype(str)
            vals, counts = np.unique(names, return_counts=True)
            majority = str(vals[int(np.argmax(counts))])
            want = attributes.dominant_color(np.array([obj.rgba[:3]])) if obj.rgba else "-"
            changed += majority != s.color
            if want != "-":
                n += 1
                right_majority += majority == want
                right_name += s.color == want
            print(seed, s.id, Path(obj.urdf).stem, want, majority, s.color, flush=True)
    print(
        f"recoloured segments {n}: majority right {right_majority}, name right {right_name}; "
        f"names differing from the majority {changed}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
