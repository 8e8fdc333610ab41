"""``interseg segment INPUT --out DIR``: segment one recorded frame into object hypotheses."""

from __future__ import annotations

import argparse
import json
import logging
import time
from typing import TYPE_CHECKING, Any

from behaviours.commands._common import add_config_arg, intrinsics_text, output_dir, path_arg
from bus.errors import IntersegError
from bus.wording import counted

if TYPE_CHECKING:
    import numpy as np

    from perception.types import Segmentation

log = logging.getLogger(__name__)


def register(sub: Any) -> None:
    """Add the ``segment`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "segment",
        help="segment a .pcd or an RGB-D frame: labels.png, segments.json, overlay.png",
        description="Segment one recorded frame (a .pcd file, or an RGB-D frame given by its "
        "rgb png or a folder holding one frame) and write labels.png (uint16 on the input "
        "grid: 0 = not an object, 1…n = segments), segments.json (id, colour, centroid, box, "
        "volume, place, uncertainty) and overlay.png.",
    )
    p.add_argument("input", type=path_arg, help="a .pcd file or an RGB-D frame")
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--intrinsics",
        type=intrinsics_text,
        help="fx,fy,cx,cy for RGB-D recordings without intrinsics.json (default: the "
        "recording's intrinsics.json)",
    )
    add_config_arg(p, "its perception.segment section")
    p.set_defaults(func=run)


def uncertainties(seg: Segmentation) -> dict[int, float | None]:
    """Probability of being wrong per segment from the shipped ranker (None without one)."""
    out: dict[int, float | None] = {s.id: None for s in seg.segments}
    if not seg.segments:
        return out
    try:
        from perception import ranker
    except ImportError:
        return out
    try:
        for sid, p in ranker.load_default().rank(seg):
            out[int(sid)] = float(p)
    except IntersegError as exc:
        log.warning("no uncertainty: %s", exc)
    return out


def segments_json(seg: Segmentation, seconds: float, source: str) -> dict[str, Any]:
    """The JSON-friendly description of a segmentation."""
    unc = uncertainties(seg)
    return {
        "input": source,
        "n_segments": seg.n_segments,
        "seconds": round(seconds, 4),
        "frame": "world (camera frame for recordings: x right, y down, z forward), metres",
        "table_plane": [float(v) for v in seg.cloud.plane],
        "segments": [
            {
                "id": s.id,
                "color": s.color,
                "centroid": [float(v) for v in s.centroid_world],
                "box": {
                    "center": [float(v) for v in s.box_center],
                    "R": [[float(v) for v in row] for row in s.box_R],
                    "extent": [float(v) for v in s.box_extent],
                },
                "volume_m3": float(s.volume_m3),
                "place": list(s.place),
                "n_points": s.n_points,
                "uncertainty": unc.get(s.id),
            }
            for s in seg.segments
        ],
    }


def overlay(
    rgb: np.ndarray,
    labels: np.ndarray,
    names: dict[int, str] | None = None,
    said: dict[int, str] | None = None,
) -> np.ndarray:
    """(H, W, 3) uint8 BGR image (for ``cv2.imwrite``): :func:`behaviours.images.overlay`, each
    segment tinted in the colour ``names`` gives it (the robot's name for it; neutral without
    one), numbered and labelled with ``said`` (default: the colour name) on the segment; a
    frame without colour is drawn on grey."""
    import numpy as np

    from behaviours.images import overlay as picture

    shown = np.asarray(rgb, np.uint8)
    if not shown.any():
        shown = np.full_like(shown, 96)
    return np.ascontiguousarray(picture(shown, labels, names=names, said=said)[..., ::-1])


def run(args: argparse.Namespace) -> int:
    """Segment ``args.input`` and write the three files into ``args.out``."""
    import cv2

    from behaviours.config import load_config
    from hw.replay import Intrinsics, load_frame
    from perception.attributes import scene_refs, short_names
    from perception.segment import segment_frame

    segment = load_config(args.config).perception.segment  # a bad file: nothing is read
    out = output_dir(args.out, "--out")
    intr = Intrinsics.parse(args.intrinsics) if args.intrinsics else None
    frame = load_frame(args.input, intr)
    t0 = time.perf_counter()
    seg = segment_frame(frame, segment)
    seconds = time.perf_counter() - t0
    labels = seg.label_image()
    cv2.imwrite(str(out / "labels.png"), labels)
    (out / "segments.json").write_text(
        json.dumps(segments_json(seg, seconds, str(args.input)), indent=2) + "\n"
    )
    # each segment as the robot names it: two of one colour told apart by place or size
    said = short_names(scene_refs(seg))
    colours = {s.id: s.color for s in seg.segments}
    cv2.imwrite(str(out / "overlay.png"), overlay(frame.rgb, labels, colours, said))
    print(
        f"{args.input}: {counted(seg.n_segments, 'segment')} in {seconds:.2f} s → "
        f"{out / 'labels.png'}, {out / 'segments.json'}, {out / 'overlay.png'}"
    )
    for s in seg.segments:
        places = ", ".join(s.place)
        print(f"  {s.id}: {s.color:6s} {s.n_points:5d} points  {places:20s} {said[s.id]}")
    return 0
