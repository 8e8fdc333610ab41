"""Locally convex parts (LCCP-style) on small synthetic surfaces with sensor-like noise.

World z up; the camera looks from above, in front and to the right, so the side of a taller
object shows above a shorter neighbour on its right. Surfaces are sampled every 5 mm (the
cloud's voxel) with 1 mm Gaussian noise; the faces a solid hides (where it touches another)
are left out.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from perception.attention import connected_parts
from perception.convexity import ConvexityConfig, NearPairs, classify_edges, convex_parts

EYE = np.array([0.25, -0.35, 0.6])
STEP = 0.005


def _grid(a: float, b: float) -> np.ndarray:
    return np.arange(a, b + 1e-9, STEP)


def box(lo: tuple[float, float, float], size: tuple[float, float, float]) -> dict:
    lo_a = np.asarray(lo, float)
    return {"kind": "box", "lo": lo_a, "hi": lo_a + np.asarray(size, float)}


def cyl(cx: float, cy: float, r: float, h: float) -> dict:
    return {"kind": "cyl", "c": np.array([cx, cy]), "r": r, "h": h}


def bowl(cx: float, cy: float, radius: float, depth: float) -> dict:
    return {"kind": "bowl", "c": np.array([cx, cy]), "r": radius, "d": depth}


def _inside(s: dict, p: np.ndarray, tol: float = 0.002) -> np.ndarray:
    if s["kind"] == "box":
        return np.all((p > s["lo"] - tol) & (p < s["hi"] + tol), axis=1)
    if s["kind"] == "cyl":
        radial = np.linalg.norm(p[:, :2] - s["c"], axis=1) < s["r"] + tol
        return radial & (p[:, 2] > -tol) & (p[:, 2] < s["h"] + tol)
    return np.zeros(len(p), dtype=bool)


def _surface(s: dict) -> np.ndarray:
    if s["kind"] == "box":
        out = []
        for axis in range(3):
            o = [a for a in range(3) if a != axis]
            uu, vv = np.meshgrid(
                _grid(s["lo"][o[0]], s["hi"][o[0]]), _grid(s["lo"][o[1]], s["hi"][o[1]])
            )
            for value, sign in ((s["lo"][axis], -1.0), (s["hi"][axis], 1.0)):
                if axis == 2 and sign < 0:
                    continue  # the bottom stands on the table
                p = np.zeros((uu.size, 3))
                p[:, o[0]], p[:, o[1]], p[:, axis] = uu.ravel(), vv.ravel(), value
                if (EYE - p.mean(axis=0))[axis] * sign > 0:  # faces the camera
                    out.append(p)
        return np.concatenate(out)
    g = _grid(-s["r"], s["r"])
    X, Y = np.meshgrid(g, g)
    disc = s["r"] ** 2 >= X**2 + Y**2
    x, y = s["c"][0] + X[disc], s["c"][1] + Y[disc]
    if s["kind"] == "bowl":  # the inside of a spherical cap
        rho = (s["r"] ** 2 + s["d"] ** 2) / (2 * s["d"])
        return np.stack([x, y, rho - np.sqrt(rho**2 - X[disc] ** 2 - Y[disc] ** 2)], axis=1)
    ang, z = np.meshgrid(np.arange(0, 2 * np.pi, STEP / s["r"]), _grid(0.0, s["h"]))
    a = ang.ravel()
    side = np.stack([s["c"][0] + s["r"] * np.cos(a), s["c"][1] + s["r"] * np.sin(a), z.ravel()], 1)
    normal = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    side = side[np.einsum("ij,ij->i", EYE - side, normal) > 0]
    return np.concatenate([side, np.stack([x, y, np.full(len(x), s["h"])], axis=1)])


def scene(shapes: list[dict], sigma_m: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) noisy visible points and (N,) the shape each came from."""
    pts, owner = [], []
    for k, s in enumerate(shapes):
        p = _surface(s)
        hidden = np.zeros(len(p), dtype=bool)
        for j, other in enumerate(shapes):
            if j != k:
                hidden |= _inside(other, p)
        pts.append(p[~hidden])
        owner.append(np.full(int(np.count_nonzero(~hidden)), k))
    P = np.concatenate(pts)
    return P + np.random.default_rng(0).normal(0.0, sigma_m, P.shape), np.concatenate(owner)


def parts_of(points: np.ndarray) -> np.ndarray:
    comp = connected_parts(points, 0.01)
    sizes = np.bincount(comp)
    comp = np.where(sizes[comp] >= 25, comp, -1)
    return convex_parts(points, EYE, comp, ConvexityConfig())


def assert_one_part_per_shape(shapes: list[dict]) -> None:
    points, owner = scene(shapes)
    assert len(np.unique(connected_parts(points, 0.01))) == 1  # one 3-D component
    parts = parts_of(points)
    assert parts.min() >= 0
    assert len(np.unique(parts)) == len(shapes)
    for k in range(len(shapes)):
        main = np.bincount(parts[owner == k]).argmax()
        assert np.mean(parts[owner == k] == main) > 0.9
        assert np.mean(owner[parts == main] == k) > 0.9


def test_two_touching_boxes_of_different_height_are_two_parts() -> None:
    assert_one_part_per_shape(
        [box((-0.1, 0.3, 0), (0.1, 0.1, 0.14)), box((0, 0.27, 0), (0.1, 0.1, 0.08))]
    )


def test_single_objects_are_not_split() -> None:
    for shape in (
        cyl(0.0, 0.35, 0.033, 0.12),
        bowl(0.0, 0.35, 0.08, 0.05),
        box((-0.05, 0.3, 0), (0.1, 0.08, 0.06)),
    ):
        points, _ = scene([shape])
        parts = parts_of(points)
        kept = parts[parts >= 0]
        assert np.mean(kept == np.bincount(kept).argmax()) > 0.98, shape["kind"]


def test_noise_stays_noise_and_parts_stay_inside_components() -> None:
    points, _ = scene(
        [box((-0.05, 0.3, 0), (0.1, 0.08, 0.06)), box((0.1, 0.3, 0), (0.05, 0.05, 0.05))]
    )
    comp = connected_parts(points, 0.01)
    comp[:5] = -1
    parts = convex_parts(points, EYE, comp)
    assert np.all(parts[:5] == -1)
    for p in np.unique(parts[parts >= 0]):
        assert len(np.unique(comp[parts == p])) == 1
    assert len(convex_parts(np.zeros((0, 3)), EYE, np.zeros(0, np.int64))) == 0


def test_edge_classification_ridge_valley_and_flat() -> None:
    cfg = ConvexityConfig()
    up, side = np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]])
    # a box's top and its side face: a ridge, kept
    ridge = classify_edges(np.array([[0.5, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.5]]), up, side, cfg)
    # the table and a box's side standing on it: a valley, cut
    valley = classify_edges(np.array([[2.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.5]]), up, side, cfg)
    # a gentle concave bend (10°, a bowl's curvature between patches): kept
    tilt = np.array([[np.sin(np.radians(10)), 0.0, np.cos(np.radians(10))]])
    bend = classify_edges(np.array([[0.0, 0.0, 0.0]]), np.array([[0.02, 0.0, 0.0]]), tilt, up, cfg)
    assert list(ridge) == [False]
    assert list(valley) == [True]
    assert list(bend) == [False]


def test_pairs_searched_once_give_the_same_parts_and_subsets() -> None:
    points, _ = scene([box((-0.1, 0.3, 0), (0.1, 0.1, 0.14)), box((0, 0.27, 0), (0.1, 0.1, 0.08))])
    near = NearPairs.of(points, 0.01)
    comp = connected_parts(points, 0.01)
    np.testing.assert_array_equal(connected_parts(points, 0.01, near), comp)
    comp[::7] = -1  # some noise: the parts' pairs are a subset of the cloud's
    np.testing.assert_array_equal(
        convex_parts(points, EYE, comp, near=near), convex_parts(points, EYE, comp)
    )
    keep = comp >= 0
    want = cKDTree(points[keep]).query_pairs(0.01, output_type="ndarray")
    got = near.among(keep)
    assert {tuple(p) for p in got.tolist()} == {tuple(p) for p in want.tolist()}
    # another radius is searched, not taken from the pairs
    tight = connected_parts(points, 0.003, near)
    np.testing.assert_array_equal(tight, connected_parts(points, 0.003))
    assert len(np.unique(tight)) > len(np.unique(connected_parts(points, 0.01, near)))
