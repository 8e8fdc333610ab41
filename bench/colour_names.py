"""Colour names of segmented real frames, for looking at: per segment its labelled object, the
name a plain majority of point names gives, the name perception gives, and the top name shares;
plus contact sheets of the segments' crops captioned ``frame.segment majority>name``.

    python bench/colour_names.py OUT FRAME.pcd [FRAME.pcd ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from hw.replay import load_frame
from perception import attributes
from perception.segment import segment_frame

TILE = (190, 160)  # rows, columns of one crop with its caption
PER_SHEET = 30
PER_ROW = 6


def _tile(rgb: np.ndarray, mask: np.ndarray, caption: str, index: str) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    crop = rgb[y0:y1, x0:x1].copy()
    crop[~mask[y0:y1, x0:x1]] = (crop[~mask[y0:y1, x0:x1]] * 0.3).astype(np.uint8)
    s = 150 / max(crop.shape[:2])
    crop = cv2.resize(crop, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    t = np.full((*TILE, 3), 255, np.uint8)
    t[: crop.shape[0], : crop.shape[1]] = crop
    cv2.putText(t, caption, (2, 170), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1)
    cv2.putText(t, index, (2, 186), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (200, 0, 0), 1)
    return t


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="folder for the contact sheets")
    ap.add_argument("frames", nargs="+", type=Path, help="PCD frames with instance labels")
    args = ap.parse_args(argv)
    missing = [str(f) for f in args.frames if not f.is_file()]
    if missing:
        print(f"colour_names: no such frame: {missing[0]}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    tiles: list[np.ndarray] = []
    for path in args.frames:
        frame = load_frame(str(path), None)
        seg = segment_frame(frame)
        image = seg.label_image()
        gt = np.zeros_like(image, np.int64) if frame.labels is None else np.asarray(frame.labels)
        for s in seg.segments:
            mask = image == s.id
            objs = gt[mask]
            objs = objs[objs >= 10] // 10  # mOSD: 10·k + j is part j of object k
            obj = int(np.bincount(objs).argmax()) if len(objs) else 0
            names = attributes.color_names(seg.cloud.colors[seg.labels == s.id]).astype(str)
            vals, counts = np.unique(names, return_counts=True)
            majority = str(vals[int(np.argmax(counts))])
            top = sorted(zip(vals.tolist(), counts.tolist(), strict=True), key=lambda t: -t[1])
            shares = " ".join(f"{v}:{c / len(names):.2f}" for v, c in top[:4])
            print(len(tiles), path.stem, s.id, obj, majority, s.color, shares, flush=True)
            caption = f"{path.stem}.{s.id} {majority}>{s.color}"
            tiles.append(_tile(frame.rgb, mask, caption, f"#{len(tiles)} obj{obj}"))
    for p in range(0, len(tiles), PER_SHEET):
        ts = tiles[p : p + PER_SHEET]
        ts += [np.full_like(ts[0], 255)] * (-len(ts) % PER_ROW)
        rows = [np.hstack(ts[i : i + PER_ROW]) for i in range(0, len(ts), PER_ROW)]
        cv2.imwrite(str(args.out / f"sheet{p // PER_SHEET}.png"), np.vstack(rows)[:, :, ::-1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
