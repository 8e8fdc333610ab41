"""How many segments of real frames the robot would name ambiguously: per folder of .pcd frames,
the segments, those that share their colour with another segment of the frame, and those whose
name (colour, place, size) another segment of the frame has too — named by the scene's first
place word (as the analysis did before) and by :func:`perception.attributes.scene_refs`.

    python bench/segment_names.py FOLDER [FOLDER ...]
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from behaviours.config import AppConfig
from hw.replay import load_frame
from perception.attributes import scene_refs
from perception.segment import segment_frame


def _shared(names: Counter[object]) -> int:
    return sum(v for v in names.values() if v > 1)


def count(folder: Path) -> dict[str, int]:
    """The counts over every ``*.pcd`` of ``folder``."""
    cfg = AppConfig().perception.segment
    tot: Counter[str] = Counter()
    for path in sorted(folder.glob("*.pcd")):
        seg = segment_frame(load_frame(path, None), cfg)
        first = Counter((s.color, s.place[0] if s.place else None) for s in seg.segments)
        named = Counter((r.color, r.place, r.size) for r in scene_refs(seg))
        tot["frames"] += 1
        tot["segments"] += seg.n_segments
        tot["in a shared colour"] += _shared(Counter(s.color for s in seg.segments))
        tot["ambiguous by first place word"] += _shared(first)
        tot["ambiguous by scene_refs"] += _shared(named)
    return dict(tot)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", type=Path)
    for folder in p.parse_args().folders:
        print(folder.name, count(folder))


if __name__ == "__main__":
    main()
