"""Ranker features from the creases inside a segment and along its seams (#32 item 3).

The other features of :mod:`perception.features` describe a segment by its histograms, shape
and colour contrast with its neighbours; none looks at how its surface is joined, inside and to
its neighbours. These do, on the supervoxel patch graph of :mod:`perception.convexity` (patches
never span two segments), each patch edge judged a valley (concave beyond ``concave_deg``, the
merge's test) or cut (LCCP's criterion with its sanity check,
:func:`perception.convexity.classify_edges`), and a colour change (CIE76 difference of the two
patches' mean colours beyond the merge's ``max_seam_delta_e``):

- ``inner_valley_share``: share of the contact inside the segment (its touching patch pairs)
  that is a valley: two objects in one segment meet in a concave crease (a box on a box,
  books side by side); a convex object has none;
- ``convex_share``: share of the segment's points in its largest locally convex part (patches
  joined by edges that are not cut): 1 for a box or a can, less for two objects in one;
- ``smooth_seam_share``: contact with other segments across edges that are neither valleys
  nor colour changes, over the segment's outline, clipped to 0…1: a fragment of an object
  continues smoothly into the rest of it;
- ``valley_seam_share``: contact with other segments across valleys over the outline,
  clipped to 0…1: a whole object meets its neighbours in creases (or not at all).

The outline of a segment of ``n`` points at the cloud's voxel is about ``4 √n`` points with
about three contact pairs each (:class:`perception.merge.MergeConfig`), hence
:data:`CONTACT_PER_OUTLINE`; a segment without neighbours has both seam shares 0.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from perception.attention import rgb_to_lab
from perception.convexity import (
    ConvexityConfig,
    _group_means,
    patch_graph,
)
from perception.merge import MergeConfig, _valleys

#: Names of the entries of each row of :func:`crease_features`, in order.
CREASE_FEATURES: tuple[str, ...] = (
    "inner_valley_share",
    "convex_share",
    "smooth_seam_share",
    "valley_seam_share",
)
#: Contact pairs of a segment's whole outline per √(its points): ~4 √n outline points, ~3
#: pairs each.
CONTACT_PER_OUTLINE = 12.0
#: The row of a segment with no patch edges: no crease inside, one convex part, no seam.
_ALONE = (0.0, 1.0, 0.0, 0.0)


def crease_features(
    points: np.ndarray,
    colors: np.ndarray,
    labels: np.ndarray,
    viewpoint: np.ndarray,
    cfg: ConvexityConfig | None = None,
    delta_e: float | None = None,
    normals: np.ndarray | None = None,
) -> dict[int, np.ndarray]:
    """The :data:`CREASE_FEATURES` of every segment of ``labels``.

    Args:
        points: (N, 3) positions, metres.
        colors: (N, 3) RGB in 0…1.
        labels: (N,) int segment of every point, 0 = background (left out).
        viewpoint: (3,) the camera's position in the points' frame, metres (orients normals).
        cfg: supervoxels and the convex / concave test; default the segmenter's (seeds and
            merge judge creases the same way, so the ranker does too).
        delta_e: a colour change across a seam, CIE76; default the merge's
            ``max_seam_delta_e`` (a change beyond an object's print).
        normals: (N, 3) unit normals of ``points`` in their frame, e.g. the segmenter's
            (:func:`perception.convexity.cloud_normals`); estimated from the segments' points
            (``cfg.normal_radius_m``) when omitted.

    Returns:
        ``{segment id: (4,) float64}``, every entry in 0…1.
    """
    cfg = cfg or ConvexityConfig()
    de_limit = MergeConfig().max_seam_delta_e if delta_e is None else float(delta_e)
    labels = np.asarray(labels, dtype=np.int64)
    ids = [int(i) for i in np.unique(labels) if i > 0]
    out = {i: np.array(_ALONE, dtype=np.float64) for i in ids}
    fg = np.flatnonzero(labels > 0)
    if len(fg) < 2:
        return out
    pts = np.asarray(points, np.float64)[fg]
    nrm = None if normals is None else np.asarray(normals, np.float64)[fg]
    patches, graph = patch_graph(pts, labels[fg], viewpoint, cfg, nrm)
    if not len(graph.edges):
        return out
    n_p = len(graph.size)
    owner = np.zeros(n_p, dtype=np.int64)
    owner[patches] = labels[fg]
    lab = _group_means(patches, rgb_to_lab(np.asarray(colors)[fg]).astype(np.float64), n_p)
    i, j = graph.edges[:, 0], graph.edges[:, 1]
    valley = _valleys(graph.centroid, graph.normal, graph.edges, cfg.concave_deg)
    colour_change = np.linalg.norm(lab[i] - lab[j], axis=1) > de_limit
    contact = graph.contact.astype(np.float64)
    inner = owner[i] == owner[j]
    joined = graph.edges[inner & ~graph.concave]
    g = coo_matrix((np.ones(len(joined)), (joined[:, 0], joined[:, 1])), shape=(n_p, n_p))
    part = connected_components(g, directed=False)[1]
    part_size = np.bincount(part, weights=graph.size, minlength=n_p)
    smooth_seam = ~inner & ~valley & ~colour_change
    valley_seam = ~inner & valley
    for s in ids:
        mine = owner == s
        n_s = float(graph.size[mine].sum())
        if n_s <= 0:
            continue
        row = out[s]
        e_in = inner & (owner[i] == s)
        tot = float(contact[e_in].sum())
        if tot > 0:
            row[0] = float(contact[e_in & valley].sum()) / tot
        row[1] = float(part_size[np.unique(part[mine])].max()) / n_s
        touches = (owner[i] == s) | (owner[j] == s)
        outline = CONTACT_PER_OUTLINE * np.sqrt(n_s)
        row[2] = min(float(contact[smooth_seam & touches].sum()) / outline, 1.0)
        row[3] = min(float(contact[valley_seam & touches].sum()) / outline, 1.0)
    return out
