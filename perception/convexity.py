"""Locally convex parts of a cloud: supervoxels, convex / concave adjacency, concave cuts.

Follows LCCP (Stein et al., "Object Partitioning using Local Convexity", CVPR 2014):

1. :func:`supervoxels`: an over-segmentation into patches of about ``patch_size_m``
   (seeds on a voxel grid, then a few rounds of assigning every point to the nearest seed
   in position and surface normal, SLIC-style); patches never span two 3-D connected
   components.
2. :func:`patch_adjacency`: patches are adjacent where their points are closer than
   ``adjacency_m``; every adjacency is classified from the patches' mean normals and the
   direction between their centroids: convex when ``(n_i − n_j)·(x_i − x_j) > 0`` (a ridge,
   as between a box's faces), concave otherwise (a valley, as where a box stands on
   another). An edge is cut when it is concave and its normals differ by more than
   ``concave_deg`` (a gentler concave bend is smooth surface), or when it is convex but
   fails LCCP's sanity criterion (the centroids' direction nearly along the crease line).
3. :func:`convex_parts`: the connected components of the patch graph without the concave
   edges; parts smaller than ``min_part_area_m2`` join the neighbour they share most contact
   with, so noise does not make parts of its own.

Normals come from Open3D (hybrid radius search, oriented towards the camera). The
nearest-neighbour queries of every point at once use scipy's ``cKDTree``, which answers a
whole array in one call; Open3D's ``KDTreeFlann`` takes one query point per Python call.
:class:`NearPairs` holds a cloud's point pairs closer than one radius, searched once per
frame: the connected components and both patch graphs (the seeds' and the merge's) use the
same 1 cm and take their pairs from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from perception.rows import last_min, unique_rows
from perception.types import SceneCloud


@dataclass(frozen=True)
class ConvexityConfig:
    """Parameters of the locally convex partition.

    Attributes:
        patch_size_m: spacing of the supervoxel seeds, metres; five times the cloud's 5 mm
            voxel, so a patch's mean normal averages out the sensor noise.
        normal_radius_m: radius of the per-point normal estimate, metres (two voxels: wider
            blends the two faces of a crease into the normals near it).
        normal_weight: weight of the normal difference ``1 − n·m`` against the distance in
            patch sizes when a point picks its supervoxel.
        iterations: supervoxel assignment rounds.
        adjacency_m: points of two patches closer than this make the patches adjacent, metres.
        concave_deg: a concave edge is cut only when the patches' normals differ by more than
            this, degrees; a crease where one object meets another is near 90°, the gentle
            curvature between neighbouring patches of a bowl far less.
        sanity_deg: a convex edge is cut when the direction between the centroids is within
            ``sanity_deg · sigmoid((θ − concave_deg) / 4°)`` of the crease line, θ the angle
            between the normals (LCCP's sanity criterion against singular configurations;
            60° as in LCCP), degrees.
        min_part_area_m2: smaller parts join their most connected neighbour, m².
        point_area_m2: surface one cloud point stands for (voxel edge²), m².
    """

    patch_size_m: float = 0.025
    normal_radius_m: float = 0.01
    normal_weight: float = 2.0
    iterations: int = 3
    adjacency_m: float = 0.01
    concave_deg: float = 25.0
    sanity_deg: float = 60.0
    min_part_area_m2: float = 0.002
    point_area_m2: float = 0.005**2


@dataclass(frozen=True)
class NearPairs:
    """Every pair of a cloud's points closer than ``radius_m`` (``cKDTree.query_pairs``).

    Attributes:
        radius_m: the search radius, metres.
        pairs: (E, 2) int64 point indices, ``i < j``.
        n_points: points of the cloud searched.
    """

    radius_m: float
    pairs: np.ndarray
    n_points: int

    @classmethod
    def of(cls, points: np.ndarray, radius_m: float) -> NearPairs:
        """The pairs of (N, 3) ``points`` closer than ``radius_m`` metres."""
        pts = np.asarray(points, np.float64)
        if not len(pts):
            return cls(float(radius_m), np.zeros((0, 2), np.int64), 0)
        pairs = cKDTree(pts).query_pairs(radius_m, output_type="ndarray")
        return cls(float(radius_m), np.asarray(pairs, np.int64).reshape(-1, 2), len(pts))

    def among(self, keep: np.ndarray) -> np.ndarray:
        """(E', 2) int64 the pairs of which both points are in ``keep`` ((N,) bool), as
        indices into the kept points: the pairs a search over those points alone gives."""
        keep = np.asarray(keep, dtype=bool)
        if len(keep) != self.n_points:
            raise ValueError(f"keep has {len(keep)} entries for a cloud of {self.n_points}")
        new = np.cumsum(keep) - 1
        both = keep[self.pairs[:, 0]] & keep[self.pairs[:, 1]]
        return np.asarray(new[self.pairs[both]], dtype=np.int64).reshape(-1, 2)


def pairs_within(
    points: np.ndarray, radius_m: float, near: NearPairs | None, keep: np.ndarray | None
) -> np.ndarray:
    """(E, 2) int64 pairs of ``points`` (the kept points of a cloud) closer than
    ``radius_m``: from ``near`` (the whole cloud's pairs, ``keep`` (N,) bool marking which of
    its points ``points`` are, None = all) when it was searched with the same radius, else
    searched here."""
    covers = near is not None and near.n_points == (len(points) if keep is None else len(keep))
    if near is not None and covers and near.radius_m == float(radius_m):
        if keep is None:
            return near.pairs
        return near.among(keep)
    if not len(points):
        return np.zeros((0, 2), np.int64)
    found = cKDTree(np.asarray(points, np.float64)).query_pairs(radius_m, output_type="ndarray")
    return np.asarray(found, np.int64).reshape(-1, 2)


def point_normals(points: np.ndarray, viewpoint: np.ndarray, radius_m: float) -> np.ndarray:
    """(N, 3) float64 unit normals (Open3D, hybrid radius search), oriented to ``viewpoint``."""
    n = len(points)
    if n < 3:
        return np.tile(np.array([0.0, 0.0, 1.0]), (n, 1))
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=30))
    normals = np.asarray(pcd.normals, dtype=np.float64).copy()
    flip = np.einsum("ij,ij->i", normals, np.asarray(viewpoint, np.float64) - points) < 0
    normals[flip] *= -1
    return normals


def cloud_normals(cloud: SceneCloud, radius_m: float) -> np.ndarray:
    """(N, 3) float64 unit normals of the cloud's points (:func:`point_normals`, oriented to
    its camera), world frame: estimated once per radius and kept in ``cloud.normals_cache``."""
    key = float(radius_m)
    got = cloud.normals_cache.get(key)
    if got is not None and got[0] is cloud.points_world:
        return got[1]
    normals = point_normals(cloud.points_world, cloud.camera_world, key)
    cloud.normals_cache[key] = (cloud.points_world, normals)
    return normals


def _group_means(index: np.ndarray, values: np.ndarray, n_groups: int) -> np.ndarray:
    """(G, D) mean of ``values`` (N, D) per group ``index`` (N,); empty groups are 0."""
    counts = np.bincount(index, minlength=n_groups).astype(np.float64)
    sums = np.stack(
        [
            np.bincount(index, weights=values[:, d], minlength=n_groups)
            for d in range(values.shape[1])
        ],
        axis=1,
    )
    return np.asarray(sums / np.maximum(counts, 1.0)[:, None])


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12))


def supervoxels(
    points: np.ndarray,
    normals: np.ndarray,
    components: np.ndarray,
    cfg: ConvexityConfig,
) -> np.ndarray:
    """(N,) int64 patch index 0…P−1 of every point.

    Args:
        points: (N, 3) positions, metres.
        normals: (N, 3) unit normals.
        components: (N,) int 3-D connected component of every point (a patch stays in one).
        cfg: parameters.
    """
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    s = cfg.patch_size_m
    cells = np.floor(points / s).astype(np.int64)
    key = np.concatenate([cells, np.asarray(components, np.int64)[:, None]], axis=1)
    _, assign, _ = unique_rows(key)
    k = 8
    for _ in range(cfg.iterations):
        n_seeds = int(assign.max()) + 1
        centre = _group_means(assign, points, n_seeds)
        normal = _unit(_group_means(assign, normals, n_seeds))
        seed_comp = np.zeros(n_seeds, dtype=np.int64)
        seed_comp[assign] = components
        kk = min(k, n_seeds)
        dist, cand = cKDTree(centre).query(points, k=kk)
        dist = dist.reshape(n, kk)
        cand = cand.reshape(n, kk)
        cost = dist / s + cfg.normal_weight * (1.0 - np.einsum("nkd,nd->nk", normal[cand], normals))
        cost[seed_comp[cand] != np.asarray(components)[:, None]] = np.inf
        best = cand[np.arange(n), np.argmin(cost, axis=1)]
        # a point whose own seed was not among the candidates keeps it
        stuck = ~np.isfinite(last_min(cost))
        best[stuck] = assign[stuck]
        _, assign = np.unique(best, return_inverse=True)
        assign = assign.reshape(-1).astype(np.int64)
    return assign


@dataclass
class PatchGraph:
    """The supervoxels and their adjacency.

    Attributes:
        centroid: (P, 3) patch centroids, metres.
        normal: (P, 3) unit mean normals.
        size: (P,) points per patch.
        edges: (E, 2) int64 adjacent patch pairs, i < j.
        contact: (E,) point pairs closer than ``adjacency_m`` across the edge.
        concave: (E,) bool, the edge is cut (a concave crease, or a singular convex one).
    """

    centroid: np.ndarray
    normal: np.ndarray
    size: np.ndarray
    edges: np.ndarray
    contact: np.ndarray
    concave: np.ndarray


def classify_edges(
    c_i: np.ndarray, c_j: np.ndarray, n_i: np.ndarray, n_j: np.ndarray, cfg: ConvexityConfig
) -> np.ndarray:
    """(E,) bool: the edges to cut (LCCP's extended convexity criterion with sanity check).

    Args:
        c_i, c_j: (E, 3) centroids of the two patches of each edge.
        n_i, n_j: (E, 3) their unit normals.
        cfg: parameters.
    """
    d = _unit(c_i - c_j)
    cos_n = np.clip(np.einsum("ij,ij->i", n_i, n_j), -1.0, 1.0)
    angle = np.degrees(np.arccos(cos_n))
    convex = np.einsum("ij,ij->i", n_i - n_j, d) > 0.0
    concave = ~convex & (angle > cfg.concave_deg)
    # sanity criterion: a "convex" edge whose centroids lie along the crease line is not
    # evidence of convexity (two surfaces meeting at a step seen edge-on)
    crease = np.cross(n_i, n_j)
    has_crease = np.linalg.norm(crease, axis=1) > 1e-6
    cos_dc = np.abs(np.einsum("ij,ij->i", _unit(crease), d))
    along = np.degrees(np.arccos(np.clip(cos_dc, 0.0, 1.0)))
    limit = cfg.sanity_deg / (1.0 + np.exp(-0.25 * (angle - cfg.concave_deg)))
    singular = convex & has_crease & (along < limit)
    return np.asarray(concave | singular)


def patch_adjacency(
    points: np.ndarray,
    normals: np.ndarray,
    patches: np.ndarray,
    cfg: ConvexityConfig,
    pairs: np.ndarray | None = None,
) -> PatchGraph:
    """The patch graph of a supervoxel labelling, its edges classified; ``pairs`` (E, 2) are
    the points' pairs closer than ``adjacency_m`` when already known (searched when None)."""
    n_p = int(patches.max(initial=-1)) + 1
    centroid = _group_means(patches, points, n_p)
    normal = _unit(_group_means(patches, normals, n_p))
    size = np.bincount(patches, minlength=n_p)
    empty2 = np.zeros((0, 2), dtype=np.int64)
    if n_p < 2:
        z = np.zeros(0, dtype=np.int64)
        return PatchGraph(centroid, normal, size, empty2, z, z.astype(bool))
    if pairs is None:
        pairs = pairs_within(points, cfg.adjacency_m, None, None)
    a, b = patches[pairs[:, 0]], patches[pairs[:, 1]]
    cross = a != b
    lo, hi = np.minimum(a[cross], b[cross]), np.maximum(a[cross], b[cross])
    if not len(lo):
        z = np.zeros(0, dtype=np.int64)
        return PatchGraph(centroid, normal, size, empty2, z, z.astype(bool))
    edges, _, contact = unique_rows(np.stack([lo, hi], axis=1))
    i, j = edges[:, 0], edges[:, 1]
    concave = classify_edges(centroid[i], centroid[j], normal[i], normal[j], cfg)
    return PatchGraph(centroid, normal, size, edges, contact, concave)


def patch_graph(
    points: np.ndarray,
    groups: np.ndarray,
    viewpoint: np.ndarray,
    cfg: ConvexityConfig,
    normals: np.ndarray | None = None,
    pairs: np.ndarray | None = None,
) -> tuple[np.ndarray, PatchGraph]:
    """Supervoxel patches of ``points`` (never across ``groups``) and their classified graph.

    Args:
        points: (M, 3) positions of the points to partition, metres.
        groups: (M,) int group (component or segment) of every point.
        viewpoint: (3,) the camera's position, metres (orients the normals).
        cfg: supervoxel and convexity parameters.
        normals: (M, 3) unit normals of ``points``; estimated (``normal_radius_m``) when omitted.
        pairs: (E, 2) int the pairs of ``points`` closer than ``adjacency_m``; searched when
            omitted.

    Returns:
        (M,) int patch of every point, and the patch graph.
    """
    pts = np.asarray(points, np.float64)
    if normals is None:
        normals = point_normals(pts, np.asarray(viewpoint, np.float64), cfg.normal_radius_m)
    patches = supervoxels(pts, normals, groups, cfg)
    return patches, patch_adjacency(pts, normals, patches, cfg, pairs)


def _components(n: int, edges: np.ndarray) -> np.ndarray:
    if not len(edges):
        return np.arange(n, dtype=np.int64)
    g = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return np.asarray(connected_components(g, directed=False)[1], dtype=np.int64)


def merge_small(graph: PatchGraph, parts: np.ndarray, min_points: int) -> np.ndarray:
    """(P,) part of every patch after parts under ``min_points`` joined a neighbour.

    The smallest part goes first, into the adjacent part with the most contact across any
    edge (convex or not); a part with no neighbour stays.
    """
    parts = parts.copy()
    if not len(graph.edges):
        return parts
    while True:
        sizes = np.bincount(parts, weights=graph.size, minlength=int(parts.max()) + 1)
        pa, pb = parts[graph.edges[:, 0]], parts[graph.edges[:, 1]]
        between = pa != pb
        if not between.any():
            return parts
        small = [int(p) for p in np.argsort(sizes, kind="stable") if 0 < sizes[p] < min_points]
        for p in small:
            touch = between & ((pa == p) | (pb == p))
            if touch.any():
                other = np.where(pa[touch] == p, pb[touch], pa[touch])
                weight = np.bincount(other, weights=graph.contact[touch])
                parts[parts == p] = int(np.argmax(weight))
                break
        else:
            return parts


def convex_parts(
    points: np.ndarray,
    viewpoint: np.ndarray,
    components: np.ndarray,
    cfg: ConvexityConfig | None = None,
    normals: np.ndarray | None = None,
    near: NearPairs | None = None,
) -> np.ndarray:
    """(N,) int64 locally convex part of every point, numbered 0…K−1.

    Args:
        points: (N, 3) positions, metres.
        viewpoint: (3,) the camera's position in the same frame, metres (orients normals).
        components: (N,) int 3-D connected component of every point; −1 = noise, whose
            points are returned as −1.
        cfg: parameters.
        normals: (N, 3) unit normals of every point, oriented to ``viewpoint``; estimated
            from the component points (``normal_radius_m``) when omitted.
        near: the points' pairs closer than some radius; used for the patch adjacency when
            that radius is ``adjacency_m`` (searched otherwise).

    Returns:
        Parts never span two components; a convex object (box, can) is one part.
    """
    cfg = cfg or ConvexityConfig()
    components = np.asarray(components, dtype=np.int64)
    out = np.full(len(points), -1, dtype=np.int64)
    ok = components >= 0
    if not ok.any():
        return out
    pts = np.asarray(points, np.float64)[ok]
    nrm = None if normals is None else np.asarray(normals, np.float64)[ok]
    pairs = pairs_within(pts, cfg.adjacency_m, near, ok)
    patches, graph = patch_graph(pts, components[ok], viewpoint, cfg, nrm, pairs)
    joined = graph.edges[~graph.concave]
    parts = _components(len(graph.size), joined)
    min_points = int(np.ceil(cfg.min_part_area_m2 / cfg.point_area_m2))
    parts = merge_small(graph, parts, min_points)
    _, dense = np.unique(parts[patches], return_inverse=True)
    out[ok] = dense.reshape(-1)
    return out
