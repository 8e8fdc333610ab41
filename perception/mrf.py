"""Multi-label MRF over the cloud: colour GMMs, contrast-sensitive Potts, α-expansion (GCO).

Labels: 0 is the background (its colour model is fitted to the table's colours, and it is
only plausible close to the table), 1…L−1 are object hypotheses. Every object label has a
colour GMM over CIE Lab (:class:`perception.gmm.ColourGmm`, EM warm-started from the previous
round; all labels' EM of a round in one batched run, :func:`fit_labels`) refitted from the
current labelling GrabCut-style, and a 3-D Gaussian of its points
giving a spatial term that is zero inside the label's 90 % ellipsoid and grows outside it (so
a same-coloured object elsewhere on the table is not pulled into the label; measured in
``bench/bench_segment.py``).

Unary cost of label l at point i: ``−log p_l(colour_i) + w_s · spatial_l(x_i)``, shifted so
the best label costs 0 and clamped to ``max_cost`` (GCO aborts on costs above 1e7).
Pairwise: Potts over the k-nearest-neighbour graph (neighbours closer than
``max_edge_m``), weight ``λ · exp(−β ‖Lab_i − Lab_j‖²)`` with ``β = 1 / (2 ⟨‖ΔLab‖²⟩)``.
α-expansion with float costs; refit and cut again until fewer than ``change_tol`` of the
points change label or ``max_iterations`` are done. After ``full_rounds`` rounds a round
cuts only the sites near a label boundary (or preferring another label), the rest held
(:func:`free_band`, :func:`cut_free`): by then a round moves boundaries by a few points.

Over 500 lines: the energy, its graph parts and the cuts restricted to nodes or to a band
share GCO's integer-precision rules and are kept in one module.

Where a label's spatial term alone exceeds ``spatial_gate`` it costs ``max_cost`` without its
colour being scored, and the cut runs on each connected part of the graph separately with only
the labels that are possible somewhere in it (Potts terms never cross parts, so a label that
costs ``max_cost`` at every point of a part cannot win there): the cost of the cut grows with
the points times the labels *near* them, not times every label of the scene.
Of those, a label that costs every site of the part more than the site's best label plus
its edges' whole Potts energy is left out too: no minimum gives it to any of them.

With ``nodes`` (:func:`grid_nodes`: the points grouped into cells of ``node_size_m`` that never
span two 3-D components) each round's cut runs first on the nodes: the same energy restricted
to labellings that are constant on a node, i.e. a node's unary cost is the sum of its points'
and the Potts weight between two nodes the sum of the point edges joining them; then once more
on the points of the nodes on a label boundary, the rest held, so the boundary the GMMs are
refitted from is at the points' resolution. The GMMs are still fitted to and score the
points; α-expansion sees a few times fewer sites.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import gco
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from perception.gmm import ColourGmm, fit_all
from perception.rows import last_min, last_sum, unique_rows
from perception.threads import one_thread

log = logging.getLogger(__name__)

_CHI2_3_90 = 6.25  # 90 % quantile of the chi-square distribution with 3 degrees of freedom


@dataclass(frozen=True)
class MrfConfig:
    """Parameters of the MRF.

    Attributes:
        n_components: Gaussians per colour GMM.
        fit_points: at most this many points (evenly spread) fit one GMM.
        gmm_iterations: EM iterations per refit (warm-started from the previous fit).
        k_neighbors: neighbours per point in the pairwise graph.
        max_edge_m: longer edges are dropped, metres.
        smoothness: λ, the Potts weight.
        spatial_weight: w_s, weight of the spatial term (0 disables it).
        spatial_floor_m: standard deviation floor of the spatial Gaussians, metres.
        spatial_free: squared Mahalanobis distance under which the spatial term is zero
            (6.25: the 90 % ellipsoid; 0: a plain Gaussian, as re-segmentation uses).
        spatial_gate: a label is impossible where its weighted spatial term exceeds this
            (50: some 10 standard deviations beyond the ellipsoid, far more than the colour
            terms of two labels ever differ by).
        bg_bias: added to the background's unary cost.
        bg_height_m: the background costs more above this height over the table, metres.
        bg_height_weight: cost per centimetre above ``bg_height_m``.
        max_iterations: refit + cut rounds.
        change_tol: stop when fewer than this fraction of points change.
        max_cost: unary costs are clamped to this.
        min_label_points: a label with fewer points is dropped.
        seed: random state of the GMMs.
        node_size_m: edge of the grid cells the cut's nodes are (:func:`grid_nodes`), metres;
            0 = one node per point, the default: 1 cm cells (twice the cloud's voxel) are
            faster on cluttered scenes but cost stacked scenes' F (docs/tuning.md).
        full_rounds: the first rounds cut every site; a later round (once the labels have
            settled to a few boundary moves) cuts only the band (:func:`free_band`), the
            rest held (:func:`cut_free`); 2: a region taken over by a neighbouring label
            in the second round needs the whole cut (docs/tuning.md).
        band_hops: the band is the sites within this many graph edges of a label boundary
            (plus those whose cheapest label is not theirs); 0: every round cuts every site.
    """

    n_components: int = 3
    fit_points: int = 600
    gmm_iterations: int = 20
    k_neighbors: int = 8
    max_edge_m: float = 0.02
    smoothness: float = 3.0
    spatial_weight: float = 1.0
    spatial_floor_m: float = 0.01
    spatial_free: float = _CHI2_3_90
    spatial_gate: float = 50.0
    bg_bias: float = 2.0
    bg_height_m: float = 0.025
    bg_height_weight: float = 2.0
    max_iterations: int = 5
    change_tol: float = 0.003
    max_cost: float = 1000.0
    min_label_points: int = 15
    seed: int = 0
    node_size_m: float = 0.0
    full_rounds: int = 2
    band_hops: int = 3


@dataclass
class Graph:
    """The pairwise graph: (E, 2) int32 edges with i < j, (E,) float64 Potts weights."""

    edges: np.ndarray
    weights: np.ndarray


def knn_graph(points: np.ndarray, lab: np.ndarray, cfg: MrfConfig) -> Graph:
    """Contrast-sensitive k-NN graph of a cloud.

    Args:
        points: (N, 3) float64 positions, metres.
        lab: (N, 3) float colours, CIE Lab.
        cfg: parameters (``k_neighbors``, ``max_edge_m``, ``smoothness``).
    """
    n = len(points)
    k = min(cfg.k_neighbors + 1, n)
    if n < 2:
        return Graph(np.zeros((0, 2), np.int32), np.zeros(0))
    # the bound prunes the search; neighbours beyond it come back at inf and are dropped
    dist, nbr = cKDTree(points).query(points, k=k, distance_upper_bound=cfg.max_edge_m)
    i = np.repeat(np.arange(n), k - 1)
    j = nbr[:, 1:].reshape(-1)
    d = dist[:, 1:].reshape(-1)
    ok = np.isfinite(d) & (d < cfg.max_edge_m) & (j < n)
    a, b = np.minimum(i[ok], j[ok]), np.maximum(i[ok], j[ok])
    e, _, _ = unique_rows(np.stack([a, b], axis=1))
    e = e[e[:, 0] != e[:, 1]]
    diff2 = last_sum((lab[e[:, 0]] - lab[e[:, 1]]) ** 2)
    beta = 1.0 / (2.0 * max(float(diff2.mean()) if len(diff2) else 1.0, 1e-6))
    w = cfg.smoothness * np.exp(-beta * diff2)
    return Graph(e.astype(np.int32), w.astype(np.float64))


def grid_nodes(points: np.ndarray, groups: np.ndarray, size_m: float) -> np.ndarray:
    """(N,) int64 node of every point: its cell of edge ``size_m`` on the world grid, split by
    ``groups`` (N,) int (3-D components; a node never spans two); ``size_m`` 0: one per point."""
    n = len(points)
    if size_m <= 0 or n == 0:
        return np.arange(n, dtype=np.int64)
    cell = np.floor(np.asarray(points, np.float64) / size_m).astype(np.int64)
    _, nodes, _ = unique_rows(np.column_stack([cell, np.asarray(groups, np.int64)]))
    return nodes


def contract(graph: Graph, nodes: np.ndarray) -> Graph:
    """The graph between ``nodes`` (N,) int of its points: one edge per pair of nodes joined by
    a point edge, weighted by the sum of those edges' weights; edges inside a node vanish."""
    a, b = nodes[graph.edges[:, 0]], nodes[graph.edges[:, 1]]
    cross = a != b
    if not cross.any():
        return Graph(np.zeros((0, 2), np.int32), np.zeros(0))
    pairs = np.stack([np.minimum(a[cross], b[cross]), np.maximum(a[cross], b[cross])], axis=1)
    e, inverse, _ = unique_rows(pairs)
    w = np.bincount(inverse, weights=graph.weights[cross], minlength=len(e))
    return Graph(e.astype(np.int32), np.asarray(w, np.float64))


class LabelModel:
    """Colour GMM (Lab) plus spatial Gaussian of one label."""

    def __init__(self, cfg: MrfConfig) -> None:
        self.cfg = cfg
        self.gmm: ColourGmm | None = None
        self.mean: np.ndarray = np.zeros(3)
        self.prec: np.ndarray = np.eye(3)

    def fit(self, lab: np.ndarray, points: np.ndarray | None) -> None:
        """Refit from the (M, 3) Lab colours and (M, 3) positions of the label's points."""
        fit_labels([self], [lab], [points])

    def _colour_samples(self, lab: np.ndarray) -> np.ndarray:
        """The evenly spread colours the GMM fits (its model made or remade to fit them)."""
        cfg = self.cfg
        step = max(1, len(lab) // cfg.fit_points)
        x = lab[::step].astype(np.float64)
        nc = max(1, min(cfg.n_components, len(x) // 10))
        if self.gmm is None or self.gmm.n_components != nc:
            self.gmm = ColourGmm(nc, reg_covar=4.0, max_iter=cfg.gmm_iterations, seed=cfg.seed)
        return x

    def _fit_spatial(self, points: np.ndarray | None) -> None:
        if points is not None and len(points):
            self.mean = points.mean(axis=0)
            cov = np.cov(points.T) if len(points) > 3 else np.zeros((3, 3))
            cov = cov + np.eye(3) * self.cfg.spatial_floor_m**2
            self.prec = np.linalg.inv(cov)

    def color_cost(self, lab: np.ndarray) -> np.ndarray:
        """(N,) float64 negative log-likelihood of the colours."""
        assert self.gmm is not None
        return np.asarray(-self.gmm.score_samples(lab.astype(np.float64)), dtype=np.float64)

    def spatial_cost(self, points: np.ndarray) -> np.ndarray:
        """(N,) float64: 0 inside the ``spatial_free`` ellipsoid, half the excess Mahalanobis²."""
        d = points - self.mean
        m2 = np.einsum("ij,ij->i", d @ self.prec, d)
        return np.asarray(0.5 * np.maximum(m2 - self.cfg.spatial_free, 0.0), dtype=np.float64)


def fit_labels(
    models: list[LabelModel], labs: list[np.ndarray], points: list[np.ndarray | None]
) -> None:
    """Refit every model from its label's (M, 3) Lab colours and (M, 3) positions (or None:
    colour only), the colour GMMs' EM in one batched run (:func:`perception.gmm.fit_all`)."""
    xs = [m._colour_samples(lab) for m, lab in zip(models, labs, strict=True)]
    fit_all([m.gmm for m in models if m.gmm is not None], xs)
    for m, pts in zip(models, points, strict=True):
        m._fit_spatial(pts)


def run_mrf(
    points: np.ndarray,
    lab: np.ndarray,
    init_labels: np.ndarray,
    n_labels: int,
    cfg: MrfConfig,
    graph: Graph | None = None,
    bg_lab: np.ndarray | None = None,
    height_m: np.ndarray | None = None,
    use_background: bool = True,
    nodes: np.ndarray | None = None,
) -> np.ndarray:
    """Iterate GMM refit + α-expansion from an initial labelling.

    Args:
        points: (N, 3) float64 positions, metres.
        lab: (N, 3) float Lab colours.
        init_labels: (N,) int initial labels in 0…n_labels−1 (0 = background); object labels
            are fitted from the points holding them; points at −1 are unlabelled.
        n_labels: number of labels including the background.
        cfg: parameters.
        graph: the pairwise graph (built here when omitted).
        bg_lab: (M, 3) Lab colours of the background (table); without them the background
            model is fitted to the points labelled 0.
        height_m: (N,) height above the table (for the background's height cost).
        use_background: whether label 0 may be used (False: only labels 1…n_labels−1).
        nodes: (N,) int node 0…K−1 of every point (:func:`grid_nodes`); the cut labels
            nodes, every point of a node alike. Omitted: one node per point.

    Returns:
        (N,) int32 labels in 0…n_labels−1; a label that loses all its points stays unused.
    """
    # BLAS threads on tiny 3×3 problems only contend (16× slower on a busy 2-core machine)
    with one_thread():
        return _run_mrf(
            points, lab, init_labels, n_labels, cfg, graph, bg_lab, height_m, use_background, nodes
        )


def _run_mrf(
    points: np.ndarray,
    lab: np.ndarray,
    init_labels: np.ndarray,
    n_labels: int,
    cfg: MrfConfig,
    graph: Graph | None,
    bg_lab: np.ndarray | None,
    height_m: np.ndarray | None,
    use_background: bool,
    nodes: np.ndarray | None,
) -> np.ndarray:
    n = len(points)
    labels = np.asarray(init_labels, dtype=np.int64).copy()
    if n == 0 or n_labels <= 1:
        return np.zeros(n, dtype=np.int32)
    if graph is None:
        graph = knn_graph(points, lab, cfg)
    sites = _Sites(graph, n, nodes)
    models = [LabelModel(cfg) for _ in range(n_labels)]
    bg_fixed = False
    if use_background and bg_lab is not None and len(bg_lab) >= 10:
        models[0].fit(bg_lab, None)
        bg_fixed = True
    bg_extra = np.zeros(n)
    if height_m is not None:
        excess_cm = np.maximum(height_m - cfg.bg_height_m, 0.0) * 100.0
        bg_extra = cfg.bg_height_weight * excess_cm
    # the fixed background's costs are the same every round
    bg_cost = models[0].color_cost(lab) + cfg.bg_bias + bg_extra if bg_fixed else None
    for it in range(cfg.max_iterations):
        unary = np.full((n, n_labels), cfg.max_cost)
        alive = []
        if bg_cost is not None:
            unary[:, 0] = bg_cost
            alive.append(0)
        refit = [
            lbl
            for lbl in range(0 if use_background and bg_cost is None else 1, n_labels)
            if np.count_nonzero(labels == lbl) >= cfg.min_label_points
        ]
        sels = [labels == lbl for lbl in refit]
        fit_labels(
            [models[lbl] for lbl in refit],
            [lab[sel] for sel in sels],
            [points[sel] for sel in sels],
        )
        for lbl in refit:
            if lbl == 0:
                unary[:, 0] = models[0].color_cost(lab) + cfg.bg_bias + bg_extra
            elif cfg.spatial_weight > 0:
                spatial = cfg.spatial_weight * models[lbl].spatial_cost(points)
                near = spatial <= cfg.spatial_gate
                unary[near, lbl] = models[lbl].color_cost(lab[near]) + spatial[near]
            else:
                unary[:, lbl] = models[lbl].color_cost(lab)
            alive.append(lbl)
        if not alive:
            break
        # gated, dead and unusable labels (and costs past the clamp) stay marked impossible
        # after the shift, so that each part's cut sees only the labels possible in it
        impossible = unary >= cfg.max_cost
        unary -= last_min(unary)[:, None]
        np.clip(unary, 0.0, cfg.max_cost, out=unary)
        unary[impossible] = cfg.max_cost
        if it >= cfg.full_rounds and cfg.band_hops > 0 and sites.nodes is None:
            free = free_band(graph, labels, unary, cfg.band_hops)
            new = cut_free(graph, labels, unary, free, cfg.max_cost)
        else:
            new = sites.cut(unary, cfg.max_cost)
            if sites.nodes is not None:
                new = sites.refine(new, unary, cfg.max_cost)
        changed = float(np.mean(new != labels))
        labels = new
        log.debug("mrf iteration %d: %.4f changed, %d labels", it, changed, len(alive))
        if changed < cfg.change_tol:
            break
    return labels.astype(np.int32)


class _Sites:
    """The cut's sites: the points, or the nodes they are grouped into, with their graph."""

    def __init__(self, graph: Graph, n: int, nodes: np.ndarray | None) -> None:
        self.points = graph
        self.nodes = None if nodes is None else np.asarray(nodes, dtype=np.int64)
        if self.nodes is None:
            self.graph = graph
            self.parts = graph_parts(graph, n)
            return
        n_nodes = int(self.nodes.max(initial=-1)) + 1
        self.graph = contract(graph, self.nodes)
        self.parts = graph_parts(self.graph, n_nodes)
        self.order = np.argsort(self.nodes, kind="stable")
        self.starts = np.searchsorted(self.nodes[self.order], np.arange(n_nodes))
        self.size = np.bincount(self.nodes, minlength=n_nodes).astype(np.float64)

    def cut(self, unary: np.ndarray, max_cost: float) -> np.ndarray:
        """(N,) int64 labels of the points from their (N, L) costs."""
        if self.nodes is None:
            return cut_by_part(self.graph, self.parts, unary, max_cost)
        node_unary = np.add.reduceat(unary[self.order], self.starts, axis=0)
        node_labels = cut_by_part(self.graph, self.parts, node_unary, max_cost, self.size)
        return node_labels[self.nodes]

    def refine(self, labels: np.ndarray, unary: np.ndarray, max_cost: float) -> np.ndarray:
        """Point labels after one more cut of the points of the nodes on a label boundary
        (a node with a neighbour of another label), the rest held: the boundary at the
        points' resolution. A held neighbour's Potts weight enters the cut as a cost of
        every label but the neighbour's."""
        assert self.nodes is not None
        e = self.graph.edges
        node_labels = np.zeros(len(self.size), dtype=np.int64)
        node_labels[self.nodes] = labels
        across = node_labels[e[:, 0]] != node_labels[e[:, 1]]
        on_edge = np.zeros(len(self.size), dtype=bool)
        on_edge[e[across].ravel()] = True
        band = on_edge[self.nodes]
        if not band.any():
            return labels
        return cut_free(self.points, labels, unary, np.flatnonzero(band), max_cost)


def cut_free(
    graph: Graph, labels: np.ndarray, unary: np.ndarray, free: np.ndarray, max_cost: float
) -> np.ndarray:
    """(N,) int64 labels after α-expansion of the ``free`` sites only, every other site held
    at its label in ``labels`` (N,): a held neighbour's Potts weight enters the cut as a cost
    of every label but the neighbour's (the energy restricted to the free sites).

    Args:
        graph: the pairwise graph over all N sites.
        labels: (N,) int current labels.
        unary: (N, L) float64 costs (only the free sites' rows are read); ``max_cost`` marks
            a label impossible.
        free: (F,) int indices of the sites to relabel.
        max_cost: that mark.
    """
    idx = np.asarray(free, dtype=np.int64)
    out = np.asarray(labels, dtype=np.int64).copy()
    if not len(idx):
        return out
    local = np.full(len(out), -1, dtype=np.int64)
    local[idx] = np.arange(len(idx))
    pe, pw = graph.edges, graph.weights
    ia, ib = local[pe[:, 0]], local[pe[:, 1]]
    cost = unary[idx].copy()
    for mine, other, lbl_end in ((ia, ib, pe[:, 1]), (ib, ia, pe[:, 0])):
        held = (mine >= 0) & (other < 0)
        w, at, lbl = pw[held], mine[held], out[lbl_end[held]]
        cost += np.bincount(at, weights=w, minlength=len(idx))[:, None]
        np.subtract.at(cost, (at, lbl), w)
    cost = np.where(unary[idx] >= max_cost, max_cost, np.minimum(cost, max_cost))
    inner = (ia >= 0) & (ib >= 0)
    sub = Graph(np.stack([ia[inner], ib[inner]], axis=1).astype(np.int32), pw[inner])
    out[idx] = cut_by_part(sub, graph_parts(sub, len(idx)), cost, max_cost)
    return out


def free_band(graph: Graph, labels: np.ndarray, unary: np.ndarray, hops: int) -> np.ndarray:
    """(F,) int64 the sites a late round cuts again: those within ``hops`` edges of a label
    boundary of ``labels`` (N,), and those whose cheapest label in ``unary`` (N, L) is not
    their own (a region whose colour or place now fits another label better)."""
    e = graph.edges
    lab = np.asarray(labels, dtype=np.int64)
    mark = np.zeros(len(lab), dtype=bool)
    mark[e[lab[e[:, 0]] != lab[e[:, 1]]].ravel()] = True
    for _ in range(hops):
        reach = mark[e[:, 0]] | mark[e[:, 1]]
        mark[e[reach].ravel()] = True
    mark |= np.argmin(unary, axis=1) != lab
    return np.flatnonzero(mark)


def graph_parts(graph: Graph, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The connected parts of the graph over ``n`` points: per part its points and the
    indices of its edges (edges never join two parts)."""
    if not len(graph.edges):
        return [(np.arange(n), np.zeros(0, dtype=np.int64))]
    e = graph.edges
    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    k, comp = connected_components(adj, directed=False)
    by_point = np.argsort(comp, kind="stable")
    point_starts = np.searchsorted(comp[by_point], np.arange(k + 1))
    edge_comp = comp[e[:, 0]]
    by_edge = np.argsort(edge_comp, kind="stable")
    edge_starts = np.searchsorted(edge_comp[by_edge], np.arange(k + 1))
    return [
        (
            by_point[point_starts[c] : point_starts[c + 1]],
            by_edge[edge_starts[c] : edge_starts[c + 1]],
        )
        for c in range(k)
    ]


def cut_by_part(
    graph: Graph,
    parts: list[tuple[np.ndarray, np.ndarray]],
    unary: np.ndarray,
    max_cost: float,
    size: np.ndarray | None = None,
) -> np.ndarray:
    """α-expansion (GCO, Potts) on each part of the graph with the labels possible in it.

    Of those, a label is left out of a part when at every site it costs more than the site's
    best label plus its edges' whole Potts energy (:func:`_kept_labels`): no minimum and no
    converged expansion gives it there. A part whose sites' cheapest labels cut no edge of
    any (integer) energy is left at them: that is its minimum.

    Args:
        graph: the pairwise graph.
        parts: :func:`graph_parts` of it.
        unary: (N, L) float64 costs; ``max_cost`` marks a label impossible at a point.
        max_cost: that mark.
        size: (N,) points per site when a site is a node whose cost sums its points' (a
            label is impossible there at ``size · max_cost``); omitted: 1.

    Returns:
        (N,) int64 labels in 0…L−1.
    """
    labels: np.ndarray = np.argmin(unary, axis=1).astype(np.int64)
    local = np.zeros(len(unary), dtype=np.int64)
    for members, edge_idx in parts:
        if len(members) < 2 or not len(edge_idx):
            continue
        sub = unary[members]
        limit = max_cost if size is None else size[members, None] * max_cost
        possible = sub < limit
        allowed = np.flatnonzero(possible.any(axis=0))
        if len(allowed) < 2:
            continue
        local[members] = np.arange(len(members))
        e = local[graph.edges[edge_idx]].astype(np.int32)
        w = graph.weights[edge_idx]
        # the scale pygco divides the part's costs and weights by before making them integers
        scale = max(float(np.abs(sub[:, allowed]).max()), float(np.abs(w).max())) + 1e-10
        kept = _kept_labels(sub, possible, e, w, scale)
        if len(kept) < 2:
            labels[members] = kept[0]
            continue
        best = labels[members]
        joined = (w / scale * _PAIRWISE_PRECISION).astype(np.intc) > 0  # of some energy
        if np.array_equal(best[e[joined, 0]], best[e[joined, 1]]):
            continue  # every site at its cheapest label, no edge cut: the minimum
        cut = gco.cut_general_graph(
            e,
            w,
            np.ascontiguousarray(sub[:, kept]),
            1.0 - np.eye(len(kept)),
            n_iter=-1,
            algorithm="expansion",
            # no init_labels: GCO sets them one site at a time from Python (slow), and
            # expansion from its default start reaches the same labelling here
            down_weight_factor=scale,
        )
        labels[members] = kept[np.asarray(cut, dtype=np.int64)]
    return labels


def _kept_labels(
    unary: np.ndarray, possible: np.ndarray, edges: np.ndarray, weights: np.ndarray, scale: float
) -> np.ndarray:
    """The labels of a part (``unary``, ``possible`` (M, L), its ``edges`` and ``weights``)
    that some site may take in a minimum of GCO's integer energy, sorted: pygco makes a cost
    ``⌊c / scale · 10⁵⌋`` and a Potts weight ``⌊w / scale · 10³⌋ · 10²`` in the same units; a
    label is dropped at a site costing more than the best label plus the site's edges' energy
    (two units to spare for the truncation)."""
    unit = scale / _UNARY_PRECISION
    energy = (weights / scale * _PAIRWISE_PRECISION).astype(np.intc) * (unit * _SMOOTH_PRECISION)
    reach = np.bincount(edges.ravel(), np.repeat(energy, 2), len(unary))
    best = np.min(unary, axis=1)
    kept = possible & (unary - best[:, None] <= (reach + 2 * unit)[:, None])
    return np.flatnonzero(kept.any(axis=0))


# pygco's integer precision: costs / scale · 10⁵, weights / scale · 10³, smoothness · 10²
_UNARY_PRECISION = 100000
_PAIRWISE_PRECISION = 1000
_SMOOTH_PRECISION = 100
