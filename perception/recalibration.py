"""Maps from a classifier's decision values to probabilities, and the choice between them.

A map is fitted on decision values of examples the classifier was not fitted on (a separate
calibration set, or the out-of-fold values of a grouped cross-validation) and is monotone
non-decreasing, so it never reorders the cases:

- :class:`SigmoidMap` — Platt's sigmoid ``p = 1 / (1 + exp(-(a d + b)))`` with ``a > 0``
  (Platt 1999), two parameters: smooth, little variance on a few hundred cases;
- :class:`IsotonicMap` — the isotonic regression of the outcome on ``d`` (Zadrozny and Elkan,
  KDD 2002), a non-decreasing step function interpolated linearly between its knots: no shape
  assumed, more variance.

:func:`choose_map` picks between them by the ECE each gives on groups it was not fitted on
(leave one group out over the calibration values), never by its fit to the values it was
fitted on, which always favours the isotonic map.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from perception.calibration import expected_calibration_error

__all__ = [
    "METHODS",
    "IsotonicMap",
    "ProbabilityMap",
    "SigmoidMap",
    "choose_map",
    "fit_map",
    "fit_sigmoid",
    "held_out_predictions",
    "map_from_json",
]

#: The maps :func:`choose_map` compares.
METHODS: tuple[str, ...] = ("sigmoid", "isotonic")


class ProbabilityMap(Protocol):
    """A monotone map of decision values to probabilities of the positive class."""

    method: str

    def __call__(self, d: np.ndarray) -> np.ndarray:
        """(S,) float64 probabilities (0–1) of (S,) decision values."""
        ...

    def to_json(self) -> dict[str, Any]:
        """The map as a JSON-friendly dict (``"method"`` and its parameters)."""
        ...


@dataclass(frozen=True)
class SigmoidMap:
    """``p = 1 / (1 + exp(-(a d + b)))``.

    Attributes:
        a: slope (> 0 when fitted by :func:`fit_map`), per unit of decision value.
        b: offset.
    """

    a: float
    b: float
    method: str = "sigmoid"

    def __call__(self, d: np.ndarray) -> np.ndarray:
        z = self.a * np.asarray(d, dtype=np.float64) + self.b
        return np.asarray(1.0 / (1.0 + np.exp(-z)), dtype=np.float64)

    def to_json(self) -> dict[str, Any]:
        return {"method": self.method, "a": self.a, "b": self.b}


@dataclass(frozen=True)
class IsotonicMap:
    """A non-decreasing piecewise-linear map through its knots, constant beyond the ends.

    Attributes:
        d: knots' decision values, increasing.
        p: knots' probabilities (0–1), non-decreasing.
    """

    d: tuple[float, ...]
    p: tuple[float, ...]
    method: str = "isotonic"

    def __call__(self, d: np.ndarray) -> np.ndarray:
        x = np.asarray(d, dtype=np.float64)
        return np.asarray(np.interp(x, self.d, self.p), dtype=np.float64)

    def to_json(self) -> dict[str, Any]:
        return {"method": self.method, "d": list(self.d), "p": list(self.p)}


def fit_sigmoid(
    d: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None
) -> SigmoidMap:
    """Platt's sigmoid of (S,) decision values for (S,) 0/1 outcomes, by weighted logistic
    regression (nearly unregularised: ``C`` = 100).

    Raises:
        ValueError: larger ``d`` is not more often positive (slope ≤ 0: it would invert the
            order).
    """
    from sklearn.linear_model import LogisticRegression

    x = np.asarray(d, dtype=np.float64).reshape(-1, 1)
    lr = LogisticRegression(C=100.0).fit(x, y, sample_weight=sample_weight)
    a, b = float(lr.coef_[0, 0]), float(lr.intercept_[0])
    if not a > 1e-6:
        raise ValueError(
            f"{len(x)} values: positives do not have larger decision values (slope {a:.3g})"
        )
    return SigmoidMap(a, b)


def fit_map(
    method: str, d: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None
) -> SigmoidMap | IsotonicMap:
    """Fit a map of decision values ``d`` to the probability that ``y`` is 1.

    Args:
        method: ``"sigmoid"`` or ``"isotonic"``.
        d: (S,) float decision values (larger = more likely positive).
        y: (S,) int outcomes, 0 or 1, both present.
        sample_weight: optional (S,) positive weights.

    Raises:
        ValueError: an unknown method, mismatched shapes, a single class, or (sigmoid) values
            where larger ``d`` is not more often positive (a map that would invert the order).
    """
    x = np.asarray(d, dtype=np.float64).ravel()
    t = np.asarray(y).astype(np.int64).ravel()
    if x.shape != t.shape or len(np.unique(t)) < 2:
        raise ValueError(f"need (S,) values of both classes, got {x.shape} and {np.unique(t)}")
    if method == "sigmoid":
        return fit_sigmoid(x, t, sample_weight)
    if method == "isotonic":
        from sklearn.isotonic import IsotonicRegression

        iso = IsotonicRegression(y_min=0.0, y_max=1.0, increasing=True, out_of_bounds="clip")
        iso.fit(x, t.astype(np.float64), sample_weight=sample_weight)
        return IsotonicMap(
            tuple(float(v) for v in iso.X_thresholds_), tuple(float(v) for v in iso.y_thresholds_)
        )
    raise ValueError(f"unknown calibration method {method!r} (one of {', '.join(METHODS)})")


def map_from_json(data: Any) -> SigmoidMap | IsotonicMap:
    """Rebuild a map from :meth:`ProbabilityMap.to_json` (``"platt"`` reads as a sigmoid).

    Raises:
        ValueError: not a map of a known method, or malformed parameters.
    """
    if not isinstance(data, dict):
        raise ValueError(f"a calibration map must be an object, got {type(data).__name__}")
    method = data.get("method")
    try:
        if method in ("sigmoid", "platt"):
            return SigmoidMap(float(data["a"]), float(data["b"]))
        if method == "isotonic":
            d = tuple(float(v) for v in data["d"])
            p = tuple(float(v) for v in data["p"])
            if len(d) != len(p) or not d or np.any(np.diff(d) < 0) or np.any(np.diff(p) < 0):
                raise ValueError("isotonic knots must be as many d as p, both non-decreasing")
            return IsotonicMap(d, p)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"malformed {method} calibration map: {exc}") from exc
    raise ValueError(f"unknown calibration method {method!r}")


def held_out_predictions(
    method: str,
    d: np.ndarray,
    y: np.ndarray,
    groups: np.ndarray,
    sample_weight: np.ndarray | None = None,
) -> np.ndarray:
    """(S,) probabilities of each case by a map fitted on the other groups' cases only.

    A group whose complement holds a single class (nothing to fit) gets the complement's
    weighted positive rate.
    """
    x = np.asarray(d, dtype=np.float64)
    t = np.asarray(y).astype(np.int64)
    g = np.asarray(groups)
    w = np.ones(len(t)) if sample_weight is None else np.asarray(sample_weight, dtype=np.float64)
    out = np.zeros(len(t), dtype=np.float64)
    for grp in np.unique(g):
        held = g == grp
        rest = ~held
        try:
            out[held] = fit_map(method, x[rest], t[rest], w[rest])(x[held])
        except ValueError:
            out[held] = float(np.average(t[rest], weights=w[rest])) if rest.any() else 0.5
    return out


def choose_map(
    d: np.ndarray,
    y: np.ndarray,
    groups: np.ndarray,
    sample_weight: np.ndarray | None = None,
    methods: tuple[str, ...] = METHODS,
) -> tuple[SigmoidMap | IsotonicMap, dict[str, float]]:
    """The map whose leave-one-group-out ECE is lowest, fitted on all the cases.

    Args:
        d: (S,) decision values of cases the classifier was not fitted on.
        y: (S,) int outcomes, 0 or 1.
        groups: (S,) group of each case (e.g. its scene category); at least two groups.
        sample_weight: optional (S,) positive weights of the fits (the ECE is unweighted).
        methods: the candidates, in order of preference on a tie.

    Returns:
        ``(map, {method: held-out ECE})``.

    Raises:
        ValueError: fewer than two groups, or no candidate that can be fitted on all cases.
    """
    g = np.asarray(groups)
    if len(np.unique(g)) < 2:
        raise ValueError("choosing a calibration map needs cases of at least two groups")
    t = np.asarray(y).astype(np.int64)
    eces = {
        m: expected_calibration_error(held_out_predictions(m, d, t, g, sample_weight), t)
        for m in methods
    }
    for m in sorted(methods, key=lambda k: (eces[k], methods.index(k))):
        try:
            return fit_map(m, d, t, sample_weight), eces
        except ValueError:
            continue
    raise ValueError(f"no calibration map ({', '.join(methods)}) fits these {len(t)} cases")
