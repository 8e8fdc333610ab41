"""A small full-covariance Gaussian mixture, fitted by warm-started EM in numpy.

The MRF refits one colour model per label every round, each on at most a few hundred
points of 3-D colour; ``sklearn.mixture.GaussianMixture`` spends most of such a fit in its
per-call and per-iteration bookkeeping (input validation, array-API dispatch, one scipy call
per component for the Cholesky factors), not in the arithmetic. :class:`ColourGmm` runs the
same algorithm step for step — k-means initialisation on the first fit (as
``GaussianMixture(init_params="kmeans")`` does with sklearn's ``KMeans``), then EM from the
previous parameters on every later fit, stopping when the mean log-likelihood changes by less
than ``tol`` — with every component handled in one batched numpy operation. The k-means is
:func:`kmeans_labels`, sklearn's ``KMeans(n_init=1)`` (greedy k-means++ from the same
``RandomState`` draws, then Lloyd) in numpy: on a few hundred points sklearn's per-call
overhead was most of a first fit's time. :func:`fit_all` fits many models at once, as their
own ``fit`` would, with the EM steps of all of them in one batched array operation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from perception.rows import last_max, last_sum

_EPS = float(np.finfo(np.float64).eps)


def _logsumexp(a: np.ndarray) -> np.ndarray:
    """(N,) log Σ_k exp(a[:, k]) of (N, K) ``a``, stable."""
    m = last_max(a)
    shift = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.asarray(np.log(last_sum(np.exp(a - shift[:, None]))) + shift)


def kmeans_labels(x: np.ndarray, k: int, seed: int, max_iter: int = 300) -> np.ndarray:
    """(M,) int64 cluster of each of the (M, D) samples: sklearn's ``KMeans(k, n_init=1,
    random_state=seed)`` — data centred, greedy k-means++ (2 + ⌊ln k⌋ trials per centre),
    Lloyd until the labels repeat or the centres move less than 1e-4 of the mean variance."""
    x = np.asarray(x, dtype=np.float64)
    x = x - x.mean(axis=0)
    m = len(x)
    rs = np.random.RandomState(seed)
    sq = np.einsum("ij,ij->i", x, x)

    def dist2(c: np.ndarray) -> np.ndarray:  # (C, M) squared distances, as sklearn's
        d = sq[None, :] - 2.0 * (c @ x.T) + np.einsum("ij,ij->i", c, c)[:, None]
        return np.asarray(np.maximum(d, 0.0))

    weights = np.ones(m)
    centres = np.empty((k, x.shape[1]))
    centres[0] = x[rs.choice(m, p=weights / weights.sum())]
    closest = dist2(centres[:1])[0]
    pot = float(closest.sum())
    trials = 2 + int(np.log(k))
    for c in range(1, k):
        ids = np.searchsorted(np.cumsum(closest), rs.uniform(size=trials) * pot)
        ids = np.minimum(ids, m - 1)
        cand = np.minimum(closest, dist2(x[ids]))
        pots = cand.sum(axis=1)
        best = int(np.argmin(pots))
        pot, closest = float(pots[best]), cand[best]
        centres[c] = x[ids[best]]
    tol = float(np.mean(np.var(x, axis=0))) * 1e-4
    labels = np.full(m, -1, dtype=np.int64)
    strict = False
    for _ in range(max_iter):
        new = np.argmin(dist2(centres), axis=0)
        counts = np.bincount(new, minlength=k)
        sums = np.stack([np.bincount(new, x[:, d], k) for d in range(x.shape[1])], axis=1)
        full = counts[:, None] > 0
        # an empty cluster keeps its centre
        moved = np.where(full, sums / np.maximum(counts, 1)[:, None], centres)
        shift = float(((moved - centres) ** 2).sum())
        centres = moved
        if np.array_equal(new, labels):
            strict = True
            break
        labels = new
        if shift <= tol:
            break
    if not strict:
        labels = np.argmin(dist2(centres), axis=0)
    return np.asarray(labels, dtype=np.int64)


class ColourGmm:
    """Gaussian mixture with full covariances, warm-started across fits.

    Args:
        n_components: Gaussians.
        reg_covar: added to every covariance's diagonal (squared units of the data); keeps
            a component of a few identical colours well defined.
        max_iter: EM iterations per fit, at most.
        seed: random state of the k-means initialisation (results are deterministic).
        tol: a fit stops when the mean log-likelihood changes by less than this (sklearn's
            default).
    """

    def __init__(
        self, n_components: int, reg_covar: float, max_iter: int, seed: int, tol: float = 1e-3
    ) -> None:
        self.n_components = n_components
        self.reg_covar = reg_covar
        self.max_iter = max_iter
        self.seed = seed
        self.tol = tol
        self.weights: np.ndarray | None = None
        self.means = np.zeros((0, 0))
        self.prec_chol = np.zeros((0, 0, 0))
        self.lower_bound = -math.inf

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` has run."""
        return self.weights is not None

    def fit(self, x: np.ndarray) -> None:
        """Fit to (M, D) float64 samples, M ≥ ``n_components``: from k-means the first time,
        from the previous parameters afterwards."""
        x = np.asarray(x, dtype=np.float64)
        if self.weights is None:
            self._m_step(x, self._kmeans_resp(x), init=True)
            lower = -math.inf
        else:
            lower = self.lower_bound
        for _ in range(self.max_iter):
            prev = lower
            log_norm, log_resp = self._e_step(x)
            self._m_step(x, np.exp(log_resp), init=False)
            lower = float(log_norm.mean())
            if abs(lower - prev) < self.tol:
                break
        self.lower_bound = lower

    def score_samples(self, x: np.ndarray) -> np.ndarray:
        """(N,) float64 log-density of (N, D) samples."""
        return _logsumexp(self._weighted_log_prob(np.asarray(x, dtype=np.float64)))

    def _kmeans_resp(self, x: np.ndarray) -> np.ndarray:
        resp = np.zeros((len(x), self.n_components))
        if self.n_components == 1:
            resp[:, 0] = 1.0
            return resp
        resp[np.arange(len(x)), kmeans_labels(x, self.n_components, self.seed)] = 1.0
        return resp

    def _m_step(self, x: np.ndarray, resp: np.ndarray, init: bool) -> None:
        nk = resp.sum(axis=0) + 10 * _EPS
        means = (resp.T @ x) / nk[:, None]
        diff = x[None, :, :] - means[:, None, :]  # (K, M, D)
        cov = np.einsum("km,kmd,kme->kde", resp.T, diff, diff) / nk[:, None, None]
        cov += self.reg_covar * np.eye(x.shape[1])
        chol = np.linalg.cholesky(cov)
        self.prec_chol = np.transpose(np.linalg.inv(chol), (0, 2, 1))
        self.means = means
        self.weights = nk / len(x) if init else nk / nk.sum()

    def _weighted_log_prob(self, x: np.ndarray) -> np.ndarray:
        assert self.weights is not None
        k, d = self.means.shape
        p = self.prec_chol  # (K, D, D)
        y = (x @ p.transpose(1, 0, 2).reshape(d, k * d)).reshape(len(x), k, d)
        y -= np.einsum("kd,kde->ke", self.means, p)[None]
        log_det = np.log(np.diagonal(p, axis1=1, axis2=2)).sum(axis=1)
        log_prob = -0.5 * (d * math.log(2 * math.pi) + np.einsum("nkd,nkd->nk", y, y))
        return np.asarray(log_prob + log_det + np.log(self.weights))

    def _e_step(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = self._weighted_log_prob(x)
        norm = _logsumexp(w)
        return norm, w - norm[:, None]


def fit_all(models: Sequence[ColourGmm], data: Sequence[np.ndarray]) -> None:
    """Fit each model to its (M_i, D) samples as ``models[i].fit(data[i])`` does, the EM steps
    of all models with the same number of components, dimension and ``max_iter`` run as one
    batched operation (a model stops updating when its own stopping rule holds).

    The MRF refits a GMM per label every round: one call per label spent most of its time in
    numpy's per-call overhead on ~600 × 3 arrays, not in the arithmetic.
    """
    xs = [np.asarray(x, dtype=np.float64) for x in data]
    lower = np.empty(len(models))
    groups: dict[tuple[int, int, int], list[int]] = {}
    for i, (g, x) in enumerate(zip(models, xs, strict=True)):
        if g.weights is None:
            g._m_step(x, g._kmeans_resp(x), init=True)
            lower[i] = -math.inf
        else:
            lower[i] = g.lower_bound
        groups.setdefault((g.n_components, x.shape[1], g.max_iter), []).append(i)
    for (_, d, max_iter), idx in groups.items():
        _em_batch([models[i] for i in idx], [xs[i] for i in idx], lower[idx], d, max_iter)


def _em_batch(
    models: list[ColourGmm], xs: list[np.ndarray], lower: np.ndarray, d: int, max_iter: int
) -> None:
    """EM on G models at once: samples padded to the longest set, padded rows weigh 0."""
    g_n = len(models)
    counts = np.array([len(x) for x in xs])
    x = np.zeros((g_n, int(counts.max()), d))
    valid = np.zeros(x.shape[:2])
    for i, xi in enumerate(xs):
        x[i, : len(xi)] = xi
        valid[i, : len(xi)] = 1.0
    means = np.stack([m.means for m in models])
    prec_chol = np.stack([m.prec_chol for m in models])
    weights = np.stack([np.asarray(m.weights) for m in models])
    tols = np.array([m.tol for m in models])
    reg = np.array([m.reg_covar for m in models])[:, None, None, None] * np.eye(d)
    active = np.ones(g_n, dtype=bool)
    for _ in range(max_iter):
        a = np.flatnonzero(active)
        if not len(a):
            break
        w = _batch_log_prob(x[a], means[a], prec_chol[a], weights[a])
        m = last_max(w)[..., None]
        norm = np.log(last_sum(np.exp(w - m))) + m[..., 0]
        resp = np.exp(w - norm[..., None]) * valid[a][..., None]  # (A, M, K)
        nk = resp.sum(axis=1) + 10 * _EPS  # (A, K)
        mu = np.matmul(resp.transpose(0, 2, 1), x[a]) / nk[..., None]  # (A, K, D)
        diff = x[a][:, None] - mu[:, :, None]  # (A, K, M, D)
        wdiff = diff * resp.transpose(0, 2, 1)[..., None]
        cov = np.matmul(wdiff.transpose(0, 1, 3, 2), diff) / nk[..., None, None] + reg[a]
        chol = np.linalg.cholesky(cov)
        prec_chol[a] = np.linalg.inv(chol).transpose(0, 1, 3, 2)
        means[a] = mu
        weights[a] = nk / nk.sum(axis=1, keepdims=True)
        new = (norm * valid[a]).sum(axis=1) / counts[a]
        done = np.abs(new - lower[a]) < tols[a]
        lower[a] = new
        active[a[done]] = False
    for i, model in enumerate(models):
        model.means, model.prec_chol, model.weights = means[i], prec_chol[i], weights[i]
        model.lower_bound = float(lower[i])


def _batch_log_prob(
    x: np.ndarray, means: np.ndarray, prec_chol: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """(G, M, K) weighted log-densities of (G, M, D) samples under G mixtures."""
    g_n, k, d = means.shape
    p = prec_chol.transpose(0, 2, 1, 3).reshape(g_n, d, k * d)  # (G, D, K·D)
    y = np.matmul(x, p).reshape(g_n, x.shape[1], k, d)
    y -= np.einsum("gkd,gkde->gke", means, prec_chol)[:, None]
    log_det = np.log(np.diagonal(prec_chol, axis1=2, axis2=3)).sum(axis=2)  # (G, K)
    log_prob = -0.5 * (d * math.log(2 * math.pi) + last_sum(y * y))
    return np.asarray(log_prob + (log_det + np.log(weights))[:, None, :])
