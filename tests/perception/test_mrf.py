"""The MRF: k-NN graph, GMM refit + α-expansion."""

from __future__ import annotations

import numpy as np

from perception.attention import rgb_to_lab
from perception.mrf import (
    Graph,
    MrfConfig,
    contract,
    cut_by_part,
    cut_free,
    free_band,
    graph_parts,
    grid_nodes,
    knn_graph,
    run_mrf,
)


def _two_blobs(n: int = 300) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    grid = rng.uniform(0, 0.06, (n, 3))
    pts = np.concatenate([grid, grid + np.array([0.06, 0, 0])])  # touching
    cols = np.concatenate(
        [np.tile([0.9, 0.1, 0.1], (n, 1)), np.tile([0.1, 0.2, 0.9], (n, 1))]
    ) + rng.normal(0, 0.03, (2 * n, 3))
    truth = np.repeat([1, 2], n)
    return pts, rgb_to_lab(np.clip(cols, 0, 1)), truth


def test_knn_graph_edges_unique_ordered_and_short() -> None:
    pts, lab, _ = _two_blobs()
    cfg = MrfConfig()
    g = knn_graph(pts, lab, cfg)
    assert g.edges.dtype == np.int32
    assert np.all(g.edges[:, 0] < g.edges[:, 1])
    assert len(np.unique(g.edges, axis=0)) == len(g.edges)
    d = np.linalg.norm(pts[g.edges[:, 0]] - pts[g.edges[:, 1]], axis=1)
    assert d.max() < cfg.max_edge_m
    assert np.all((g.weights > 0) & (g.weights <= cfg.smoothness))


def test_mrf_recovers_two_colours_from_a_bad_start() -> None:
    pts, lab, truth = _two_blobs()
    # start: a split in the wrong place (along y instead of x)
    init = np.where(pts[:, 1] < 0.03, 1, 2)
    out = run_mrf(pts, lab, init, 3, MrfConfig(), use_background=False)
    agree = max(np.mean(out == truth), np.mean(out == 3 - truth))
    assert agree > 0.97


def test_mrf_background_keeps_table_coloured_points_near_the_table() -> None:
    pts, lab, truth = _two_blobs()
    rng = np.random.default_rng(2)
    skirt = rng.uniform([0, 0, 0], [0.12, 0.06, 0.008], (150, 3))  # grey, low
    pts = np.concatenate([pts, skirt])
    grey = rgb_to_lab(np.tile([0.5, 0.5, 0.5], (150, 1)))
    lab = np.concatenate([lab, grey])
    truth = np.concatenate([truth, np.zeros(150, int)])
    height = pts[:, 2].copy()
    out = run_mrf(pts, lab, truth, 3, MrfConfig(), bg_lab=grey, height_m=height)
    assert np.mean(out[truth == 0] == 0) > 0.95
    assert np.mean(out[truth == 1] == 1) > 0.95
    assert np.mean(out[truth == 2] == 2) > 0.95


def test_huge_colour_differences_do_not_abort_gco() -> None:
    pts, lab, truth = _two_blobs(100)
    lab = lab * 50.0  # absurd colours: likelihoods far beyond the clamp
    out = run_mrf(pts, lab, truth, 3, MrfConfig(), use_background=False)
    assert out.shape == truth.shape


def _apart_blobs(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two separate 3 × 3 cm blobs 20 cm apart, Lab colours noisy around two values."""
    rng = np.random.default_rng(seed)
    pts = np.concatenate([rng.uniform(0, 0.03, (150, 3)), rng.uniform(0, 0.03, (150, 3)) + 0.2])
    lab = rng.normal(50.0, 5.0, (300, 3))
    return pts, lab


def test_graph_parts_split_the_points_and_edges() -> None:
    pts, lab = _apart_blobs(0)
    g = knn_graph(pts, lab, MrfConfig())
    parts = graph_parts(g, len(pts))
    assert sorted(len(m) for m, _ in parts) == [150, 150]
    for members, edges in parts:
        assert set(g.edges[edges].ravel()) <= set(members.tolist())
    assert sum(len(e) for _, e in parts) == len(g.edges)


def test_the_cut_by_part_equals_the_whole_cut() -> None:
    import gco

    pts, lab = _apart_blobs(1)
    g = knn_graph(pts, lab, MrfConfig())
    rng = np.random.default_rng(2)
    unary = rng.uniform(0.0, 5.0, (300, 4))
    unary[:150, 3] = 1000.0  # label 3 impossible on the first blob, label 2 on the second
    unary[150:, 2] = 1000.0
    whole = gco.cut_general_graph(
        g.edges, g.weights, unary, 1.0 - np.eye(4), n_iter=-1, algorithm="expansion"
    )
    parts = cut_by_part(g, graph_parts(g, 300), unary, 1000.0)
    assert not np.any(parts[:150] == 3) and not np.any(parts[150:] == 2)
    energy = [
        unary[np.arange(300), lab_].sum()
        + g.weights[lab_[g.edges[:, 0]] != lab_[g.edges[:, 1]]].sum()
        for lab_ in (np.asarray(whole), parts)
    ]
    # α-expansion is a local optimum: the parts' cut is as good as the whole one's
    assert energy[1] <= energy[0] * 1.02


def _energy(g: Graph, unary: np.ndarray, labels: np.ndarray) -> float:
    cut = labels[g.edges[:, 0]] != labels[g.edges[:, 1]]
    return float(unary[np.arange(len(unary)), labels].sum() + g.weights[cut].sum())


def test_grid_nodes_are_cells_that_never_span_two_groups() -> None:
    pts = np.array([[0.001, 0, 0], [0.009, 0.009, 0], [0.011, 0, 0], [0.002, 0, 0]])
    nodes = grid_nodes(pts, np.array([0, 0, 0, 1]), 0.01)
    assert nodes[0] == nodes[1]  # one cell, one group
    assert len({int(nodes[0]), int(nodes[2]), int(nodes[3])}) == 3  # next cell; other group
    assert np.array_equal(grid_nodes(pts, np.zeros(4, int), 0.0), np.arange(4))


def test_a_node_labelling_costs_the_same_on_the_contracted_graph() -> None:
    pts, lab = _apart_blobs(3)
    g = knn_graph(pts, lab, MrfConfig())
    nodes = grid_nodes(pts, np.zeros(len(pts), int), 0.01)
    k = int(nodes.max()) + 1
    small = contract(g, nodes)
    assert np.all(small.edges[:, 0] < small.edges[:, 1])
    rng = np.random.default_rng(4)
    unary = rng.uniform(0.0, 5.0, (len(pts), 3))
    node_unary = np.stack([np.bincount(nodes, unary[:, c], k) for c in range(3)], axis=1)
    within = g.weights[nodes[g.edges[:, 0]] == nodes[g.edges[:, 1]]].sum()
    for _ in range(3):
        node_labels = rng.integers(0, 3, k)
        point_cost = _energy(g, unary, node_labels[nodes])
        node_cost = _energy(small, node_unary, node_labels)
        assert abs(point_cost - node_cost) < 1e-9  # edges inside a node are never cut
    assert within > 0 and abs(small.weights.sum() + within - g.weights.sum()) < 1e-9


def test_mrf_on_nodes_puts_the_boundary_between_points_not_cells() -> None:
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 0.06, (1200, 3))
    truth = np.where(pts[:, 0] < 0.035, 1, 2)  # the colour edge halfway through a 1 cm cell
    cols = np.where(truth[:, None] == 1, [0.9, 0.1, 0.1], [0.1, 0.2, 0.9])
    lab = rgb_to_lab(np.clip(cols + rng.normal(0, 0.03, (1200, 3)), 0, 1))
    init = np.where(pts[:, 0] < 0.03, 1, 2)  # the edge 5 mm off, on a cell boundary
    nodes = grid_nodes(pts, np.zeros(len(pts), int), 0.01)
    out = run_mrf(pts, lab, init, 3, MrfConfig(), use_background=False, nodes=nodes)
    agree = max(np.mean(out == truth), np.mean(out == 3 - truth))
    assert agree > 0.98  # labelling whole cells could reach at most ~0.92 here
    straddle = nodes[(pts[:, 0] > 0.03) & (pts[:, 0] < 0.04)]
    assert any(len(np.unique(out[nodes == k])) == 2 for k in np.unique(straddle))


def test_labels_no_minimum_takes_are_left_out_of_the_cut() -> None:
    from perception.mrf import _kept_labels

    pts, lab = _apart_blobs(4)
    g = knn_graph(pts[:150], lab[:150], MrfConfig())
    rng = np.random.default_rng(5)
    unary = rng.uniform(0.0, 2.0, (150, 4))
    unary[:, 2] += 200.0  # far beyond what a site's edges can cost (≤ 3 each)
    unary[0, 3] = 0.0  # label 3 dear everywhere but at one site, where it is the best
    unary[1:, 3] += 200.0
    unary[5, 1] = 1000.0  # impossible at one site
    possible = unary < 1000.0
    kept = _kept_labels(unary, possible, g.edges, g.weights, 1000.0 + 1e-10)
    assert kept.tolist() == [0, 1, 3]
    # the cut without the dropped label is the cut with it
    import gco

    whole = gco.cut_general_graph(
        g.edges, g.weights, unary, 1.0 - np.eye(4), n_iter=-1, algorithm="expansion"
    )
    parts = cut_by_part(g, graph_parts(g, 150), unary, 1000.0)
    assert not np.any(parts == 2)
    np.testing.assert_array_equal(parts, np.asarray(whole))


def test_a_part_at_its_cheapest_labels_cutting_no_edge_is_left_there(monkeypatch) -> None:
    import perception.mrf as mrf

    pts, lab = _apart_blobs(6)
    g = knn_graph(pts, lab, MrfConfig())
    unary = np.full((300, 3), 1000.0)
    unary[:150, 0] = 0.0  # first blob: label 0 cheapest, label 1 a little dearer
    unary[:150, 1] = 0.5
    unary[150:, 1] = 0.0  # second blob: label 1, label 2 close, label 0 at the cut
    unary[150:, 2] = 0.1
    unary[150:155, 1] = 0.3  # a few sites prefer 2: an edge cut, the cut must run
    calls: list[int] = []
    real = mrf.gco.cut_general_graph

    def counted(*args: object, **kwargs: object) -> np.ndarray:
        calls.append(1)
        return np.asarray(real(*args, **kwargs))

    monkeypatch.setattr(mrf.gco, "cut_general_graph", counted)
    out = cut_by_part(g, graph_parts(g, 300), unary, 1000.0)
    assert len(calls) == 1  # only the second blob's part
    assert np.all(out[:150] == 0)
    assert np.all(out[155:] == 1)


def _strip(n: int = 12) -> Graph:
    """A chain of ``n`` sites 0–1–…–(n−1), unit Potts weights."""
    e = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1).astype(np.int32)
    return Graph(e, np.ones(n - 1))


def test_the_band_is_the_sites_near_a_boundary_and_those_preferring_another_label() -> None:
    g = _strip(12)
    labels = np.repeat([1, 2], 6)  # boundary between sites 5 and 6
    unary = np.zeros((12, 3))
    unary[:, 0] = 5.0
    unary[np.arange(12), 3 - labels] = 5.0  # every site prefers its own label …
    unary[0, 1], unary[0, 0] = 5.0, 0.0  # … but site 0, far from the boundary, prefers 0
    assert free_band(g, labels, unary, 0).tolist() == [0, 5, 6]
    assert free_band(g, labels, unary, 2).tolist() == [0, 3, 4, 5, 6, 7, 8]


def test_a_cut_of_the_free_sites_holds_the_rest_and_counts_their_potts_weights() -> None:
    g = _strip(6)
    labels = np.array([1, 1, 1, 1, 2, 2])
    unary = np.zeros((6, 3))
    unary[:, 0] = 1000.0  # label 0 impossible
    unary[2] = [1000.0, 1.5, 0.0]  # site 2 alone would rather be 2 …
    # … but as 2 its two held neighbours (label 1) cost it two Potts weights of 1
    out = cut_free(g, labels, unary, np.array([2]), 1000.0)
    assert out.tolist() == [1, 1, 1, 1, 2, 2]
    unary[2, 1] = 2.5  # now label 2 is cheaper even with both edges cut
    out = cut_free(g, labels, unary, np.array([2]), 1000.0)
    assert out.tolist() == [1, 1, 2, 1, 2, 2]
    # every site free: the plain cut
    everything = cut_free(g, labels, unary, np.arange(6), 1000.0)
    assert everything.tolist() == cut_by_part(g, graph_parts(g, 6), unary, 1000.0).tolist()


def test_late_rounds_on_the_band_recover_the_two_colours_as_full_rounds_do() -> None:
    pts, lab, truth = _two_blobs()
    init = np.where(pts[:, 1] < 0.03, 1, 2)
    full = run_mrf(pts, lab, init, 3, MrfConfig(band_hops=0), use_background=False)
    band = run_mrf(pts, lab, init, 3, MrfConfig(full_rounds=1), use_background=False)
    for out in (full, band):
        assert max(np.mean(out == truth), np.mean(out == 3 - truth)) > 0.97
