"""Probability maps fitted where the classifier was not, and the choice between them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.features import FEATURE_NAMES
from perception.ranker import Ranker, RankerModelError
from perception.recalibration import (
    IsotonicMap,
    SigmoidMap,
    choose_map,
    fit_map,
    held_out_predictions,
    map_from_json,
)


def _scores(n: int, seed: int, slope: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Decision values and outcomes drawn from a known sigmoid ``p = σ(slope · d)``."""
    rng = np.random.default_rng(seed)
    d = rng.normal(0.0, 1.5, n)
    y = (rng.random(n) < 1.0 / (1.0 + np.exp(-slope * d))).astype(np.int64)
    return d, y


@pytest.mark.parametrize(("method", "atol"), [("sigmoid", 0.03), ("isotonic", 0.12)])
def test_maps_are_monotone_and_recover_a_known_sigmoid(method: str, atol: float) -> None:
    d, y = _scores(4000, 0)
    m = fit_map(method, d, y)
    grid = np.linspace(-4, 4, 81)
    p = m(grid)
    assert np.all(np.diff(p) >= 0) and p.min() >= 0 and p.max() <= 1
    inner = np.abs(grid) <= 1.5  # where the cases are
    np.testing.assert_allclose(p[inner], 1 / (1 + np.exp(-2 * grid[inner])), atol=atol)
    back = map_from_json(json.loads(json.dumps(m.to_json())))
    np.testing.assert_allclose(back(grid), p)


def test_bad_fits_and_files_are_refused() -> None:
    d, y = _scores(200, 1)
    with pytest.raises(ValueError, match="larger decision values"):
        fit_map("sigmoid", d, 1 - y)
    with pytest.raises(ValueError, match="unknown calibration method"):
        fit_map("beta", d, y)
    with pytest.raises(ValueError, match="both classes"):
        fit_map("isotonic", d, np.zeros_like(y))
    with pytest.raises(ValueError, match="non-decreasing"):
        map_from_json({"method": "isotonic", "d": [0.0, 1.0], "p": [0.9, 0.1]})
    assert map_from_json({"method": "platt", "a": 2.0, "b": 0.0}) == SigmoidMap(2.0, 0.0)


@pytest.mark.slow
def test_held_out_predictions_never_see_their_own_group() -> None:
    d, y = _scores(300, 2)
    groups = np.arange(300) % 3
    p = held_out_predictions("sigmoid", d, y, groups)
    for g in range(3):
        rest = groups != g
        expect = fit_map("sigmoid", d[rest], y[rest])(d[groups == g])
        np.testing.assert_allclose(p[groups == g], expect)


@pytest.mark.slow
def test_choice_is_by_held_out_ece_not_by_fit() -> None:
    # Outcomes follow a sigmoid; the isotonic map fits its own cases better but its steps do
    # not carry over to the groups it was not fitted on as well as two parameters do.
    d, y = _scores(240, 3)
    groups = np.arange(240) % 4
    m, eces = choose_map(d, y, groups)
    assert set(eces) == {"sigmoid", "isotonic"}
    assert m.method == min(eces, key=lambda k: eces[k])
    with pytest.raises(ValueError, match="two groups"):
        choose_map(d, y, np.zeros(240))


def _examples(n: int, seed: int, shift: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.arange(n) % 2
    X = rng.normal(0.0, 1.0, (n, len(FEATURE_NAMES)))
    X[:, :2] += (1.2 + shift) * y[:, None]
    return X, y


@pytest.mark.slow
def test_out_of_fold_calibration_is_fitted_on_scores_of_models_without_the_group() -> None:
    X, y = _examples(120, 4)
    groups = np.repeat(np.array(["a", "b", "c"]), 40)
    r = Ranker().fit(X, y)
    d = r.out_of_fold_decisions(groups)
    alone = Ranker().fit(X[40:], y[40:]).decision_function(X[:40])
    np.testing.assert_allclose(d[:40], alone)
    r.calibrate_out_of_fold(groups)
    assert r.calibration_fit == "out-of-fold" and r.calibration_n == 120
    assert isinstance(r.calibration, (SigmoidMap, IsotonicMap))
    # the order of the decision values is kept
    Xt, _ = _examples(50, 5)
    dt, pt = r.decision_function(Xt), r.predict_proba(Xt)
    assert np.all(np.diff(pt[np.argsort(dt)]) >= -1e-12)
    with pytest.raises(RankerModelError, match="one per training example"):
        r.out_of_fold_decisions(groups[:10])
    with pytest.raises(RankerModelError, match="two groups"):
        r.calibrate_out_of_fold(np.zeros(120))


@pytest.mark.slow
def test_an_isotonic_calibration_survives_a_save(tmp_path) -> None:  # type: ignore[no-untyped-def]
    X, y = _examples(120, 6)
    r = Ranker().fit(X, y).calibrate_out_of_fold(np.arange(120) % 3, methods=("isotonic",))
    assert isinstance(r.calibration, IsotonicMap)
    r.save(tmp_path / "m.json")
    back = Ranker.load(tmp_path / "m.json")
    assert back.calibration == r.calibration and back.calibration_fit == "out-of-fold"
    assert back.calibration_choice == pytest.approx(r.calibration_choice)
    np.testing.assert_allclose(back.predict_proba(X), r.predict_proba(X))
