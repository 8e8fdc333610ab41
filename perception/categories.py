"""Scene categories and named splits of the labelled data, for reporting and cross-validation.

mOSD (Richtsfeld et al., IROS 2012) numbers its learn scenes by category: 0–16 boxes,
17–24 stacked boxes, 25–32 occluded objects, 33–44 cylinders; its ``complexN`` scenes are
the cluttered category. Other frames (OCID, recordings) take the name of their data set.
"""

from __future__ import annotations

import re
from pathlib import Path

#: mOSD learn-split categories: (first, last) scene number, inclusive.
MOSD_LEARN = {
    "boxes": (0, 16),
    "stacked": (17, 24),
    "occluded": (25, 32),
    "cylinders": (33, 44),
}
#: The category of mOSD's cluttered test scenes (``complexN.pcd``).
CLUTTERED = "cluttered"

_LEARN = re.compile(r"^learn(\d+)$")
_COMPLEX = re.compile(r"^complex(\d+)$")


def split_name(path: str) -> str:
    """The named split a frame belongs to: its data set's folder name.

    ``…/mosd-learn/learn3.pcd`` → ``mosd-learn``; an RGB-D frame ``…/ocid-easy/rgb/x.png``
    → ``ocid-easy`` (the folder above ``rgb/``).
    """
    p = Path(path)
    parent = p.parent
    if parent.name in ("rgb", "depth", "label") and parent.parent.name:
        return parent.parent.name
    return parent.name or "."


def scene_category(path: str) -> str:
    """The scene category of a frame: an mOSD category, else its split's name."""
    stem = Path(path).stem
    m = _LEARN.match(stem)
    if m and Path(path).suffix == ".pcd":
        k = int(m.group(1))
        for name, (lo, hi) in MOSD_LEARN.items():
            if lo <= k <= hi:
                return name
    if _COMPLEX.match(stem) and Path(path).suffix == ".pcd":
        return CLUTTERED
    return split_name(path)


def group_of(path: str, by: str) -> str:
    """The group of a frame when reporting ``by`` ``category`` or ``split``.

    Raises:
        ValueError: ``by`` is neither.
    """
    if by == "category":
        return scene_category(path)
    if by == "split":
        return split_name(path)
    raise ValueError(f"group by {by!r}: choose category or split")
