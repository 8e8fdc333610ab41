"""Merging over-segmented objects after the MRF: neighbours joined by a convex seam of one colour.

Follows LCCP's segment-level merging (Stein et al., "Object Partitioning using Local
Convexity", CVPR 2014) on the MRF's segments instead of on supervoxel clusters:

1. :func:`seam_graph`: supervoxels inside every segment (a patch never spans two segments,
   :func:`perception.convexity.supervoxels`), and their adjacency classified convex /
   concave as in :mod:`perception.convexity`. Patch edges between two segments are the
   segments' seam; each carries its contact (point pairs closer than ``adjacency_m``),
   whether it is a valley, and the colour difference of its two patches.
2. :func:`merge_neighbours`: two segments merge when they share a boundary (at least
   ``min_contact`` point pairs across their seam and ``min_seam_ratio`` × √(points of the
   smaller one): a real part of its outline, not a corner), their seam is convex or flat
   (valley contact at most ``max_concave_share`` of it) and there is no clear colour change
   across it (median CIE76 difference of the seam's patch pairs at most
   ``max_seam_delta_e``); the most alike pair first, the seam of a merged pair being the
   union of its members' seams, until no pair qualifies.

Segments apart in 3-D have no seam and are never merged; the background (label 0) is never
merged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.attention import rgb_to_lab
from perception.convexity import (
    ConvexityConfig,
    NearPairs,
    _group_means,
    _unit,
    pairs_within,
    patch_graph,
)
from perception.rows import unique_rows


@dataclass(frozen=True)
class MergeConfig:
    """Parameters of :func:`merge_neighbours`.

    Attributes:
        enabled: whether the MRF's segments are merged at all.
        convexity: supervoxels and the convex / concave test of their adjacency (the seed
            partition's own settings, so seeds and merges judge creases alike).
        min_contact: two segments touch when at least this many point pairs closer than
            ``convexity.adjacency_m`` cross their seam; fewer (a few cm of seam at a 5 mm
            voxel) is a corner or noise, not a shared boundary.
        max_concave_share: a seam whose valley contact is more than this share of its
            contact is a crease between objects (a box on a box); a few valley edges come
            from noise along a convex or flat seam.
        max_seam_delta_e: the largest median CIE76 colour difference (Lab) between the
            patches facing each other across the seam; the MRF splits an object where its
            print changes colour, so only a change beyond the print's is a clear one.
        min_seam_ratio: the seam's contact must be at least this multiple of √(points of
            the smaller segment); a segment of n points has an outline of about 4√n points
            and a seam point about three contact pairs, so 3 asks for a quarter of the
            outline (objects lying side by side touch along a sliver of theirs).
    """

    enabled: bool = True
    convexity: ConvexityConfig = field(default_factory=ConvexityConfig)
    min_contact: int = 30
    max_concave_share: float = 0.15
    max_seam_delta_e: float = 35.0
    min_seam_ratio: float = 3.0


@dataclass
class SeamGraph:
    """Segments' seams, patch by patch.

    Attributes:
        patch_label: (P,) segment of every patch.
        edges: (E, 2) int64 patch pairs of different segments that touch.
        contact: (E,) point pairs across each edge.
        concave: (E,) bool, the edge is a valley (concave beyond ``concave_deg``).
        delta_e: (E,) CIE76 difference of the two patches' mean Lab colours.
    """

    patch_label: np.ndarray
    edges: np.ndarray
    contact: np.ndarray
    concave: np.ndarray
    delta_e: np.ndarray


def seam_graph(
    points: np.ndarray,
    lab: np.ndarray,
    labels: np.ndarray,
    viewpoint: np.ndarray,
    cfg: ConvexityConfig,
    normals: np.ndarray | None = None,
    near: NearPairs | None = None,
) -> SeamGraph:
    """The seams between the segments of ``labels`` (background 0 left out).

    Args:
        points: (N, 3) positions, metres.
        lab: (N, 3) CIE Lab colours.
        labels: (N,) int segment of every point, 0 = background.
        viewpoint: (3,) the camera's position, metres (orients the normals).
        cfg: supervoxel and convexity parameters.
        normals: (N, 3) unit normals of every point, oriented to ``viewpoint``; estimated
            from the segments' points when omitted.
        near: the points' pairs closer than some radius; used for the patch adjacency when
            that radius is ``cfg.adjacency_m`` (searched otherwise).
    """
    labels = np.asarray(labels, dtype=np.int64)
    fg = np.flatnonzero(labels > 0)
    empty = np.zeros(0, dtype=np.int64)
    if len(fg) < 2:
        return SeamGraph(empty, np.zeros((0, 2), np.int64), empty, empty.astype(bool), empty * 1.0)
    pts = np.asarray(points, np.float64)[fg]
    nrm = None if normals is None else np.asarray(normals, np.float64)[fg]
    pairs = pairs_within(pts, cfg.adjacency_m, near, labels > 0)
    patches, graph = patch_graph(pts, labels[fg], viewpoint, cfg, nrm, pairs)
    n_p = len(graph.size)
    patch_label = np.zeros(n_p, dtype=np.int64)
    patch_label[patches] = labels[fg]
    patch_lab = _group_means(patches, np.asarray(lab, np.float64)[fg], n_p)
    i, j = graph.edges[:, 0], graph.edges[:, 1]
    seam = patch_label[i] != patch_label[j]
    e = graph.edges[seam]
    return SeamGraph(
        patch_label=patch_label,
        edges=e,
        contact=graph.contact[seam],
        concave=_valleys(graph.centroid, graph.normal, e, cfg.concave_deg),
        delta_e=np.linalg.norm(patch_lab[e[:, 0]] - patch_lab[e[:, 1]], axis=1),
    )


def _valleys(centroid: np.ndarray, normal: np.ndarray, edges: np.ndarray, deg: float) -> np.ndarray:
    """(E,) bool: the edges that are concave by more than ``deg`` between the normals.

    LCCP's concavity test without its sanity cut, which also cuts convex edges seen
    edge-on: a seam is judged by its valleys alone.
    """
    i, j = edges[:, 0], edges[:, 1]
    d = _unit(centroid[i] - centroid[j])
    convex = np.einsum("ij,ij->i", normal[i] - normal[j], d) > 0.0
    cos_n = np.clip(np.einsum("ij,ij->i", normal[i], normal[j]), -1.0, 1.0)
    return np.asarray(~convex & (np.degrees(np.arccos(cos_n)) > deg))


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    return float(values[order][int(np.searchsorted(cum, 0.5 * cum[-1]))])


def _best_pair(
    seams: SeamGraph, group: dict[int, int], size: dict[int, int], cfg: MergeConfig
) -> tuple[int, int] | None:
    """The most alike pair of groups that may merge, or None."""
    ga = np.array([group[int(s)] for s in seams.patch_label[seams.edges[:, 0]]])
    gb = np.array([group[int(s)] for s in seams.patch_label[seams.edges[:, 1]]])
    lo, hi = np.minimum(ga, gb), np.maximum(ga, gb)
    live = lo != hi
    best: tuple[float, int, int] | None = None
    pairs, _, _ = unique_rows(np.stack([lo[live], hi[live]], axis=1))
    for a, b in pairs:
        on = live & (lo == a) & (hi == b)
        contact = seams.contact[on]
        total = float(contact.sum())
        smaller = min(size[int(a)], size[int(b)])
        if total < max(cfg.min_contact, cfg.min_seam_ratio * np.sqrt(smaller)):
            continue
        if float(contact[seams.concave[on]].sum()) > cfg.max_concave_share * total:
            continue
        de = _weighted_median(seams.delta_e[on], contact.astype(np.float64))
        if de > cfg.max_seam_delta_e:
            continue
        if best is None or de < best[0]:
            best = (de, int(a), int(b))
    return None if best is None else (best[1], best[2])


def merge_neighbours(
    points: np.ndarray,
    lab: np.ndarray,
    labels: np.ndarray,
    viewpoint: np.ndarray,
    cfg: MergeConfig | None = None,
    normals: np.ndarray | None = None,
    near: NearPairs | None = None,
) -> np.ndarray:
    """(N,) int64 labels after merging neighbours joined by a convex seam of one colour (the
    seam graph is not built when no two segments come within ``adjacency_m``: none can merge).

    Args:
        points: (N, 3) positions, metres.
        lab: (N, 3) CIE Lab colours (:func:`perception.attention.rgb_to_lab`).
        labels: (N,) int segment of every point, 0 = background (kept as it is).
        viewpoint: (3,) the camera's position in the points' frame, metres.
        cfg: parameters.
        normals: (N, 3) unit normals of every point (see :func:`seam_graph`).
        near: the points' pairs closer than some radius (see :func:`seam_graph`).

    Returns:
        The labels with every merged group under its smallest member's id; ids are not
        renumbered.
    """
    cfg = cfg or MergeConfig()
    labels = np.asarray(labels, dtype=np.int64)
    if len(labels) != len(points) or len(lab) != len(points):
        raise ValueError(
            f"points {np.shape(points)}, lab {np.shape(lab)} and labels {np.shape(labels)} "
            "must have one row per point"
        )
    ids = [int(i) for i in np.unique(labels) if i > 0]
    if not cfg.enabled or len(ids) < 2 or not _touching(points, labels, cfg.convexity, near):
        return labels.copy()
    seams = seam_graph(points, lab, labels, viewpoint, cfg.convexity, normals, near)
    group = {i: i for i in ids}
    size = {i: int(np.count_nonzero(labels == i)) for i in ids}
    while len(seams.edges):
        pair = _best_pair(seams, group, size, cfg)
        if pair is None:
            break
        a, b = pair
        size[a] += size.pop(b)
        for k, g in group.items():
            if g == b:
                group[k] = a
    out = labels.copy()
    for k, g in group.items():
        if g != k:
            out[labels == k] = g
    return out


def _touching(
    points: np.ndarray, labels: np.ndarray, cfg: ConvexityConfig, near: NearPairs | None
) -> bool:
    """Whether two segments of ``labels`` (N,) come within ``cfg.adjacency_m``: without that
    no patch of one is adjacent to a patch of another, and nothing can merge."""
    fg = labels > 0
    pairs = pairs_within(np.asarray(points, np.float64)[fg], cfg.adjacency_m, near, fg)
    own = labels[fg]
    return bool(np.any(own[pairs[:, 0]] != own[pairs[:, 1]]))


def merge_neighbours_rgb(
    points: np.ndarray,
    colors: np.ndarray,
    labels: np.ndarray,
    viewpoint: np.ndarray,
    cfg: MergeConfig | None = None,
) -> np.ndarray:
    """:func:`merge_neighbours` on (N, 3) RGB colours in 0…1."""
    return merge_neighbours(points, rgb_to_lab(colors), labels, viewpoint, cfg)
