"""Which segment of one segmentation step is which of the step before: a run-long number per
segment (a *track*) for the report's table, since the segmenter numbers segments afresh at
every step.

A segment continues the earlier segment it overlaps most (intersection over union at least
``min_iou``; each earlier segment continues at most once, the best overlaps first). A pushed
object has moved, so it overlaps nothing: a segment left over then continues a left-over
earlier segment of the same colour name, when exactly one has that name. A segment never
continues an earlier one of another colour name (that is another object, however much they
overlap), so a track never switches objects. Anything else starts a new track.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

#: Least overlap (IoU) for a segment to continue an earlier one; 0.3 holds a segment that
#: grew or shrank by half and rejects a neighbour's sliver.
MIN_IOU = 0.3


def overlaps(prev: np.ndarray, cur: np.ndarray) -> dict[tuple[int, int], float]:
    """IoU of every (earlier segment, current segment) pair that share a pixel.

    Args:
        prev: (H, W) integer segments of the earlier step, 0 = none.
        cur: (H, W) integer segments of this step, same shape.
    """
    if prev.shape != cur.shape:
        raise ValueError(f"segmentations differ in shape: {prev.shape} vs {cur.shape}")
    p = prev.ravel().astype(np.int64)
    c = cur.ravel().astype(np.int64)
    both = (p > 0) & (c > 0)
    pairs, inter = np.unique(np.stack([p[both], c[both]]), axis=1, return_counts=True)
    sp = dict(zip(*np.unique(p[p > 0], return_counts=True), strict=True))
    sc = dict(zip(*np.unique(c[c > 0], return_counts=True), strict=True))
    out = {}
    for (a, b), n in zip(pairs.T.tolist(), inter.tolist(), strict=True):
        out[(int(a), int(b))] = n / (sp[a] + sc[b] - n)
    return out


def link(
    prev: np.ndarray,
    cur: np.ndarray,
    prev_names: Mapping[int, str],
    cur_names: Mapping[int, str],
    min_iou: float = MIN_IOU,
) -> dict[int, tuple[int, str]]:
    """``{current segment: (the earlier segment it continues, "overlap" or "colour")}``;
    segments that continue none are left out (see the module docstring)."""
    out: dict[int, tuple[int, str]] = {}
    taken: set[int] = set()

    def same_object(a: int, b: int) -> bool:
        na, nb = prev_names.get(a), cur_names.get(b)
        return na is None or nb is None or na == nb

    for (a, b), iou in sorted(overlaps(prev, cur).items(), key=lambda kv: -kv[1]):
        if iou >= min_iou and a not in taken and b not in out and same_object(a, b):
            out[b] = (a, "overlap")
            taken.add(a)
    left_prev = {a: n for a, n in prev_names.items() if a not in taken}
    for b, name in cur_names.items():
        if b in out:
            continue
        same = [a for a, n in left_prev.items() if n == name]
        if len(same) == 1:
            out[b] = (same[0], "colour")
            del left_prev[same[0]]
    return out


@dataclass
class Tracks:
    """Run-long numbers of the segments of successive steps (:meth:`add` each step)."""

    next_track: int = 1
    _labels: np.ndarray | None = None
    _names: dict[int, str] = field(default_factory=dict)
    _track: dict[int, int] = field(default_factory=dict)

    def add(self, labels: np.ndarray, names: Mapping[int, str]) -> dict[int, tuple[int, str]]:
        """The track of each segment of this step's ``labels`` (H, W) with colour ``names``:
        ``{segment: (track, how)}``, ``how`` one of ``overlap``, ``colour``, ``new``."""
        ids = [int(i) for i in np.unique(labels) if i > 0]
        links = {}
        if self._labels is not None and self._labels.shape == labels.shape:
            links = link(self._labels, labels, self._names, names)
        out: dict[int, tuple[int, str]] = {}
        for s in ids:
            if s in links and links[s][0] in self._track:
                out[s] = (self._track[links[s][0]], links[s][1])
            else:
                out[s] = (self.next_track, "new")
                self.next_track += 1
        self._labels = np.array(labels, copy=True)
        self._names = {int(k): str(v) for k, v in names.items()}
        self._track = {s: t for s, (t, _) in out.items()}
        return out
