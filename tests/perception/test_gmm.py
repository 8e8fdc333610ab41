"""The numpy colour GMM against sklearn's GaussianMixture, and integer unique rows."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.cluster import KMeans
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture

from perception.gmm import ColourGmm, fit_all, kmeans_labels
from perception.rows import (
    column_max,
    column_min,
    in_box,
    last_max,
    last_min,
    last_sum,
    row_keys,
    unique_rows,
)


def _blobs(rng: np.random.Generator, shift: float) -> np.ndarray:
    parts = [rng.normal(c, s, (150, 3)) for c, s in [(0.0, 3.0), (25.0, 5.0), (60.0, 2.0)]]
    return np.concatenate(parts) + shift


@pytest.mark.parametrize("n_components", [1, 2, 3])
def test_warm_started_fits_match_sklearn(n_components: int) -> None:
    rng = np.random.default_rng(5)
    ref = GaussianMixture(
        n_components,
        covariance_type="full",
        reg_covar=4.0,
        max_iter=20,
        random_state=0,
        warm_start=True,
    )
    ours = ColourGmm(n_components, reg_covar=4.0, max_iter=20, seed=0)
    query = rng.normal(30.0, 30.0, (2000, 3))
    for shift in (0.0, 2.0, 5.0):  # the MRF refits on a changed point set every round
        x = _blobs(rng, shift)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            ref.fit(x)
        ours.fit(x)
        np.testing.assert_allclose(ours.score_samples(query), ref.score_samples(query), atol=1e-8)
        assert ours.lower_bound == pytest.approx(ref.lower_bound_, abs=1e-9)


@pytest.mark.parametrize("seed", [0, 3])
def test_kmeans_labels_are_sklearns_kmeans(seed: int) -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        m, k = int(rng.integers(30, 700)), int(rng.integers(2, 4))
        spread = rng.normal(0.0, 1.0, (m, 3)) * rng.uniform(1.0, 30.0, 3)
        x = spread + rng.integers(0, 3, m)[:, None] * rng.uniform(0.0, 40.0)
        want = KMeans(k, n_init=1, random_state=seed).fit(x).labels_
        np.testing.assert_array_equal(kmeans_labels(x, k, seed), want)


def test_batched_fits_are_the_fits_one_by_one() -> None:
    rng = np.random.default_rng(11)
    # different sample counts (padding), components (groups) and a 20-step cap on one set
    specs = [(1, 40), (2, 450), (3, 450), (3, 120), (3, 600)]
    alone = [ColourGmm(k, reg_covar=4.0, max_iter=20, seed=0) for k, _ in specs]
    batched = [ColourGmm(k, reg_covar=4.0, max_iter=20, seed=0) for k, _ in specs]
    query = rng.normal(30.0, 30.0, (500, 3))
    for shift in (0.0, 3.0, 8.0):
        xs = [
            _blobs(rng, shift + i)[rng.permutation(450)[: min(m, 450)]]
            for i, (_, m) in enumerate(specs)
        ]
        xs[-1] = np.concatenate([xs[-1], rng.normal(90.0, 4.0, (150, 3))])
        for g, x in zip(alone, xs, strict=True):
            g.fit(x)
        fit_all(batched, xs)
        for a, b in zip(alone, batched, strict=True):
            np.testing.assert_allclose(b.score_samples(query), a.score_samples(query), rtol=1e-9)
            assert b.lower_bound == pytest.approx(a.lower_bound, abs=1e-9)


def test_far_colours_score_lower_than_the_fitted_ones() -> None:
    gmm = ColourGmm(2, reg_covar=4.0, max_iter=20, seed=0)
    gmm.fit(_blobs(np.random.default_rng(1), 0.0))
    near, far = gmm.score_samples(np.array([[0.0, 0.0, 0.0], [200.0, -200.0, 90.0]]))
    assert near > far + 100.0


def test_unique_rows_is_numpys_unique_over_rows() -> None:
    rng = np.random.default_rng(2)
    rows = rng.integers(-5, 6, size=(400, 4))
    want, want_inv, want_counts = np.unique(rows, axis=0, return_inverse=True, return_counts=True)
    got, inv, counts = unique_rows(rows)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(inv, want_inv.reshape(-1))
    np.testing.assert_array_equal(counts, want_counts)


def test_unique_rows_of_no_rows() -> None:
    got, inv, counts = unique_rows(np.zeros((0, 2), dtype=np.int64))
    assert got.shape == (0, 2) and len(inv) == 0 and len(counts) == 0


def test_row_keys_refuse_ranges_beyond_int64() -> None:
    with pytest.raises(ValueError, match="too large"):
        row_keys(np.array([[0, 0, 0], [2**21, 2**21, 2**21]]))


def test_column_extremes_and_box_are_numpys() -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=(500, 3))
    np.testing.assert_array_equal(column_min(a), a.min(axis=0))
    np.testing.assert_array_equal(column_max(a), a.max(axis=0))
    ints = rng.integers(-9, 9, size=(50, 2))
    assert column_min(ints).dtype == ints.dtype
    np.testing.assert_array_equal(column_min(ints), ints.min(axis=0))
    lo, hi = np.array([-0.5, -1.0, 0.0]), np.array([0.5, 1.0, 2.0])
    np.testing.assert_array_equal(in_box(a, lo, hi), np.all((a > lo) & (a < hi), axis=1))


@pytest.mark.parametrize("k", [1, 3, 7, 20])
def test_last_axis_reductions_are_numpys_to_the_bit(k: int) -> None:
    rng = np.random.default_rng(k)
    a = rng.normal(size=(40, 30, k)) * 10.0 ** rng.integers(-8, 8, size=(40, 30, k))
    a[0, 0, :] = -np.inf
    np.testing.assert_array_equal(last_max(a), a.max(axis=-1))
    np.testing.assert_array_equal(last_min(a), a.min(axis=-1))
    if k < 8:  # numpy adds fewer than eight entries one after another
        b = np.nan_to_num(a, neginf=0.0)
        assert np.array_equal(last_sum(b), b.sum(axis=-1))
        f32 = b.astype(np.float32)
        assert last_sum(f32).dtype == np.float32
        assert np.array_equal(last_sum(f32), f32.sum(axis=-1))
