"""``interseg capture``: one frame from the twin or a recording, written as files."""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path
from typing import Any

import numpy as np

from behaviours.commands._common import (
    add_config_arg,
    existing_file,
    existing_path,
    intrinsics_text,
    output_dir,
    path_arg,
)
from bus.errors import InputError
from bus.messages import RgbdFrame

log = logging.getLogger(__name__)


def register(sub: Any) -> None:
    """Add the ``capture`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "capture",
        help="capture one frame (twin or recording) as rgb.png, depth.png, cloud.ply …",
        description="Capture one RGB-D frame from the pybullet twin (default: scene unless "
        "--scene) or from a recording (--replay) and write rgb.png, depth.png (uint16 mm), "
        "intrinsics.json, cloud.ply and, when ground truth exists, labels.png.",
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--scene",
        type=existing_file,
        help="scene YAML for the twin (default: sim/scenes/default.yaml)",
    )
    src.add_argument(
        "--replay",
        type=existing_path,
        help="a .pcd file or an RGB-D frame/folder (default: the twin)",
    )
    p.add_argument(
        "--intrinsics",
        type=intrinsics_text,
        help="fx,fy,cx,cy for RGB-D recordings without intrinsics.json (default: the "
        "recording's intrinsics.json)",
    )
    p.add_argument("--out", type=path_arg, required=True, metavar="DIR", help="output folder")
    add_config_arg(p, "its sim section (the twin; a recording takes nothing from it)")
    p.set_defaults(func=run)


def write_frame(frame: RgbdFrame, out: Path) -> list[Path]:
    """Write a frame as rgb.png, depth.png, intrinsics.json, cloud.ply (+ labels.png)."""
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "rgb.png", out / "depth.png", out / "intrinsics.json", out / "cloud.ply"]
    import cv2  # OpenCV only when a frame is written, not for `capture --help`

    cv2.imwrite(str(written[0]), np.ascontiguousarray(frame.rgb[..., ::-1]))
    depth_mm = np.clip(np.nan_to_num(frame.depth) * 1000.0, 0, 65535).round().astype(np.uint16)
    cv2.imwrite(str(written[1]), depth_mm)
    K = frame.K
    written[2].write_text(
        json.dumps(
            {
                "fx": K[0, 0],
                "fy": K[1, 1],
                "cx": K[0, 2],
                "cy": K[1, 2],
                "width": frame.shape[1],
                "height": frame.shape[0],
                "T_world_cam": frame.T_world_cam.tolist(),
                "frame_id": frame.frame_id,
            },
            indent=2,
        )
    )
    _write_ply(frame, written[3])
    if frame.labels is not None:
        written.append(out / "labels.png")
        cv2.imwrite(str(written[-1]), np.clip(frame.labels, 0, 65535).astype(np.uint16))
    return written


def frame_points_world(frame: RgbdFrame) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) float64 world points of the valid pixels and their (N, 3) uint8 colours."""
    from perception.cloud import pixels_to_world  # lazily: `capture --help` stays light

    z = np.nan_to_num(frame.depth.astype(np.float64))
    rows, cols = np.nonzero(z > 0)
    pts_world = pixels_to_world(rows, cols, z[rows, cols], frame.K, frame.T_world_cam)
    return pts_world, frame.rgb[rows, cols]


def _write_ply(frame: RgbdFrame, path: Path) -> None:
    pts, cols = frame_points_world(frame)
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(pts)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    rec = np.empty(len(pts), dtype=[("p", "<f4", 3), ("c", "u1", 3)])
    rec["p"] = pts
    rec["c"] = cols
    path.write_bytes(header.encode() + rec.tobytes())


def run(args: argparse.Namespace) -> int:
    """Capture and write one frame."""
    from behaviours.config import load_config

    app = None if args.config is None else load_config(args.config)  # checked first
    output_dir(args.out, "--out")
    if args.replay is not None:
        from hw.replay import Intrinsics, load_frame

        intr = Intrinsics.parse(args.intrinsics) if args.intrinsics else None
        frame = load_frame(args.replay, intr)
    else:
        try:
            from sim.scene import default_scene_path
            from sim.scene_file import load_scene
            from sim.twin import Twin
        except ImportError as exc:
            raise InputError(f"the twin is not available: {exc}") from exc
        scene = load_scene(args.scene if args.scene is not None else default_scene_path())
        with Twin(scene, config=None if app is None else app.sim) as twin:
            frame = twin.head.capture()
    for path in write_frame(frame, args.out):
        print(path)
    return 0
