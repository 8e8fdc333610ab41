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
overhead was most of a first fit's time.
"""

from __future__ import annotations

import math

import numpy as np

_EPS = float(np.finfo(np.float64).eps)


def _logsumexp(a: np.ndarray) -> np.ndarray:
    """(N,) log Σ_k exp(a[:, k]) of (N, K) ``a``, stable."""
    m = a.max(axis=1)
    shift = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.asarray(np.log(np.exp(a - shift[:, None]).sum(axis=1)) + shift)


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
