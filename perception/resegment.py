"""Re-segmentation from the person's answers (dialog paper §V-C), merging, adding objects.

- :func:`split_segment`: the segment's upright oriented box is cut into ``n`` equal slabs
  along the axis the relation names — TopOf: the vertical (table normal); NextTo: the box's
  horizontal axis most across the view (table-frame x); InFrontOf: the horizontal axis most
  along the view (table-frame y); no relation: the box's longest axis. The slabs are the
  initial labels of an MRF over that segment's points only (``n`` labels, no background):
  colour GMMs refitted from the current labelling, spatial term, contrast-sensitive Potts,
  α-expansion, repeated until the labels settle. The first piece keeps the segment's id, the
  others get new ids at the end; the other segments keep theirs.
- :func:`merge_segments`: the points of both get the smaller id; ids above the larger one
  move down by one so they stay contiguous.
- :func:`add_object` (the count is too low): first the largest connected group of background
  points big enough to be an object becomes a segment; when there is none, the segment with
  the largest box volume is split in two along its longest box axis. Repeated until the
  count is reached or nothing more can be added.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from bus.acts import Relation
from bus.errors import InputError
from perception.attention import connected_parts, rgb_to_lab
from perception.mrf import MrfConfig, knn_graph, run_mrf
from perception.segment import make_segmentation
from perception.types import Segmentation

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ResegmentConfig:
    """Parameters of re-segmentation.

    Attributes:
        mrf: the MRF run on the segment's points.
        min_piece_points: a segment needs this many points per requested piece.
        min_object_points: background groups smaller than this are not an object.
        cluster_radius_m: neighbour distance of background groups, metres.
    """

    mrf: MrfConfig = field(default_factory=lambda: MrfConfig(max_iterations=8))
    min_piece_points: int = 15
    min_object_points: int = 40
    cluster_radius_m: float = 0.02


def split_axis(seg: Segmentation, segment_id: int, relation: Relation | None) -> np.ndarray:
    """(3,) unit world axis along which segment ``segment_id`` is split for ``relation``."""
    s = seg.segment(segment_id)
    R_table = seg.cloud.table_axes()
    horizontal = [s.box_R[:, 0], s.box_R[:, 1]]
    if relation is Relation.TOP_OF:
        return np.asarray(s.box_R[:, 2], dtype=np.float64)
    if relation is Relation.NEXT_TO:
        return horizontal[int(np.argmax([abs(a @ R_table[0]) for a in horizontal]))]
    if relation is Relation.IN_FRONT_OF:
        return horizontal[int(np.argmax([abs(a @ R_table[1]) for a in horizontal]))]
    return np.asarray(s.box_R[:, int(np.argmax(s.box_extent))], dtype=np.float64)


def _check_id(seg: Segmentation, segment_id: int) -> None:
    if not 1 <= segment_id <= seg.n_segments:
        raise InputError(f"no segment {segment_id}: the segmentation has ids 1…{seg.n_segments}")


def split_segment(
    seg: Segmentation,
    segment_id: int,
    n: int,
    relation: Relation | None,
    cfg: ResegmentConfig | None = None,
) -> Segmentation:
    """Split one segment into ``n`` along the relation's axis (see the module docstring).

    Args:
        seg: the current segmentation (not modified).
        segment_id: the segment to split, 1…n_segments.
        n: how many objects the segment holds (≥ 2; 1 returns the segmentation unchanged).
        relation: how they stand (TopOf, NextTo, InFrontOf), or ``None``.
        cfg: parameters.

    Returns:
        A new segmentation; pieces that come out empty are dropped.

    Raises:
        InputError: unknown segment, ``n`` < 1, or too few points for ``n`` pieces.
    """
    cfg = cfg or ResegmentConfig()
    _check_id(seg, segment_id)
    if n < 1:
        raise InputError(f"cannot split segment {segment_id} into {n} pieces")
    if n == 1:
        return seg
    idx = np.flatnonzero(seg.labels == segment_id)
    if len(idx) < n * cfg.min_piece_points:
        raise InputError(
            f"segment {segment_id} has {len(idx)} points, too few for {n} pieces "
            f"(≥ {cfg.min_piece_points} each)"
        )
    pts = seg.cloud.points_world[idx]
    axis = split_axis(seg, segment_id, relation)
    t = (pts - pts.mean(axis=0)) @ axis
    lo, hi = float(t.min()), float(t.max())
    edges = np.linspace(lo, hi, n + 1)[1:-1]
    init = np.searchsorted(edges, t) + 1  # slabs 1…n
    lab = rgb_to_lab(seg.cloud.colors[idx])
    graph = knn_graph(pts, lab, cfg.mrf)
    pieces = run_mrf(pts, lab, init, n + 1, cfg.mrf, graph=graph, use_background=False)
    labels = seg.labels.copy()
    next_id = seg.n_segments + 1
    used = [int(p) for p in np.unique(pieces) if p > 0]
    # the piece lowest along the axis keeps the id; the others follow in axis order
    used.sort(key=lambda p: float(t[pieces == p].mean()))
    for k, p in enumerate(used):
        if k == 0:
            continue
        labels[idx[pieces == p]] = next_id
        next_id += 1
    log.debug("split segment %d into %d along %s", segment_id, len(used), relation)
    return make_segmentation(seg.cloud, labels)


def merge_segments(seg: Segmentation, a: int, b: int) -> Segmentation:
    """Merge segments ``a`` and ``b`` into one (the smaller id; ids above shift down).

    Raises:
        InputError: unknown id, or ``a == b``.
    """
    _check_id(seg, a)
    _check_id(seg, b)
    if a == b:
        raise InputError(f"cannot merge segment {a} with itself")
    keep, drop = min(a, b), max(a, b)
    labels = seg.labels.copy()
    labels[labels == drop] = keep
    labels[labels > drop] -= 1
    return make_segmentation(seg.cloud, labels)


def add_object(seg: Segmentation, n_total: int, cfg: ResegmentConfig | None = None) -> Segmentation:
    """Add missed objects until there are ``n_total`` segments (see the module docstring).

    Args:
        seg: the current segmentation (not modified).
        n_total: the number of objects the person says there are.
        cfg: parameters.

    Returns:
        A segmentation with up to ``n_total`` segments (fewer when nothing more can be
        found); unchanged when it already has ``n_total`` or more.
    """
    cfg = cfg or ResegmentConfig()
    cur = seg
    while cur.n_segments < n_total:
        bg = np.flatnonzero(cur.labels == 0)
        if len(bg) >= cfg.min_object_points:
            comp = connected_parts(cur.cloud.points_world[bg], cfg.cluster_radius_m)
            sizes = np.bincount(comp)
            best = int(np.argmax(sizes))
            if sizes[best] >= cfg.min_object_points:
                labels = cur.labels.copy()
                labels[bg[comp == best]] = cur.n_segments + 1
                cur = make_segmentation(cur.cloud, labels)
                continue
        candidates = [s for s in cur.segments if s.n_points >= 2 * cfg.min_piece_points]
        if not candidates:
            log.info("add_object: nothing left to split at %d segments", cur.n_segments)
            break
        big = max(candidates, key=lambda s: (s.volume_m3, s.n_points))
        before = cur.n_segments
        cur = split_segment(cur, big.id, 2, None, cfg)
        if cur.n_segments == before:
            break
    return cur
