"""How far predicted probabilities are from observed frequencies: reliability bins and the ECE.

A predictor of a binary event is calibrated when, of the cases it gives probability ``p``, a
fraction ``p`` happen. The reliability bins group cases by predicted probability and compare,
per bin, the mean prediction with the observed frequency of the event; the expected calibration
error (ECE) is the mean of the bins' absolute differences weighted by their share of the cases
(Naeini, Cooper and Hauskrecht, AAAI 2015; Guo et al., ICML 2017).

Bins hold equal counts: the cases, sorted by predicted probability (stably), are cut into
``n_bins`` consecutive groups whose sizes differ by at most one. Equal-width bins would leave
the middle of [0, 1] with a handful of cases each when, as with the ranker, predictions pile up
near 0 and 1, and a bin of a few cases contributes mostly noise.

Even a perfectly calibrated predictor shows a positive ECE on a finite sample;
:func:`ece_noise_floor` estimates how large, so that a measured ECE can be read against it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: Bins of the reliability diagram and the ECE (10: the usual choice, and at least ten cases per
#: bin from a hundred cases on).
N_BINS = 10
#: How the cases are binned (the only scheme implemented; recorded with the figures).
BINNING = "equal-count"


@dataclass(frozen=True)
class ReliabilityBin:
    """One bin of a reliability diagram.

    Attributes:
        p_lo: smallest predicted probability in the bin (0–1).
        p_hi: largest predicted probability in the bin (0–1).
        n: cases in the bin.
        mean_predicted: mean predicted probability of its cases (0–1).
        observed: fraction of its cases where the event happened (0–1).
    """

    p_lo: float
    p_hi: float
    n: int
    mean_predicted: float
    observed: float

    @property
    def gap(self) -> float:
        """``|observed − mean_predicted|`` (0–1)."""
        return abs(self.observed - self.mean_predicted)

    def to_json(self) -> dict[str, Any]:
        """The bin as a JSON-friendly dict."""
        return {
            "p_lo": self.p_lo,
            "p_hi": self.p_hi,
            "n": self.n,
            "mean_predicted": self.mean_predicted,
            "observed": self.observed,
        }


def _checked(p: np.ndarray, y: np.ndarray, n_bins: int) -> tuple[np.ndarray, np.ndarray]:
    prob = np.asarray(p, dtype=np.float64)
    lab = np.asarray(y)
    if prob.ndim != 1 or lab.shape != prob.shape:
        raise ValueError(
            f"probabilities and outcomes must be (N,) arrays of one length, got {prob.shape} "
            f"and {lab.shape}"
        )
    if not np.all((prob >= 0.0) & (prob <= 1.0)):
        raise ValueError("probabilities must lie in [0, 1] (and not be NaN)")
    if not np.all((lab == 0) | (lab == 1)):
        raise ValueError(f"outcomes must be 0 or 1, got values {np.unique(lab)[:5].tolist()}")
    if n_bins < 1:
        raise ValueError(f"n_bins must be >= 1, got {n_bins}")
    return prob, lab.astype(np.float64)


def reliability_bins(p: np.ndarray, y: np.ndarray, n_bins: int = N_BINS) -> list[ReliabilityBin]:
    """Equal-count reliability bins of predictions and outcomes.

    Args:
        p: (N,) float predicted probabilities of the event, 0–1.
        y: (N,) int outcomes, 1 = the event happened.
        n_bins: number of bins; fewer come back when there are fewer than ``n_bins`` cases.

    Returns:
        The non-empty bins in order of predicted probability.

    Raises:
        ValueError: shapes that differ, probabilities outside [0, 1], outcomes not 0/1.
    """
    prob, lab = _checked(p, y, n_bins)
    order = np.argsort(prob, kind="stable")
    out: list[ReliabilityBin] = []
    for idx in np.array_split(order, n_bins):
        if len(idx) == 0:
            continue
        out.append(
            ReliabilityBin(
                p_lo=float(prob[idx].min()),
                p_hi=float(prob[idx].max()),
                n=len(idx),
                mean_predicted=float(prob[idx].mean()),
                observed=float(lab[idx].mean()),
            )
        )
    return out


def expected_calibration_error(p: np.ndarray, y: np.ndarray, n_bins: int = N_BINS) -> float:
    """The ECE of :func:`reliability_bins`: ``Σ n_b / N · |observed_b − mean_predicted_b|``.

    Args:
        p: (N,) float predicted probabilities, 0–1.
        y: (N,) int outcomes, 1 = the event happened.
        n_bins: number of equal-count bins.

    Returns:
        The ECE, 0–1 (0 for no cases).
    """
    bins = reliability_bins(p, y, n_bins)
    total = sum(b.n for b in bins)
    if total == 0:
        return 0.0
    return float(sum(b.n * b.gap for b in bins) / total)


def ece_noise_floor(p: np.ndarray, n_bins: int = N_BINS, draws: int = 200, seed: int = 0) -> float:
    """Mean ECE a perfectly calibrated predictor would show on these predictions.

    Outcomes are drawn as Bernoulli(``p``) ``draws`` times and the ECE of each draw is
    averaged: what the ECE of ``len(p)`` cases is from sampling alone. A measured ECE near
    this floor cannot be told apart from perfect calibration at this sample size.

    Args:
        p: (N,) float predicted probabilities, 0–1.
        n_bins: number of equal-count bins.
        draws: simulated outcome sets (200: the floor to about ±0.002 for 100 cases).
        seed: random seed of the draws.
    """
    prob, _ = _checked(p, np.zeros(np.shape(p), dtype=np.int64), n_bins)
    if len(prob) == 0:
        return 0.0
    rng = np.random.default_rng(seed)
    eces = [
        expected_calibration_error(prob, (rng.random(len(prob)) < prob).astype(np.int64), n_bins)
        for _ in range(draws)
    ]
    return float(np.mean(eces))
