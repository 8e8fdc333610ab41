"""Ranking segments by the probability of being wrong (dialog paper §V-B).

An RBF support vector machine behind a standard scaler maps the features of
:mod:`perception.features` to ``p_wrong``, the probability that a segment is not exactly one
object. The probability is Platt's sigmoid of the SVM decision value, fitted on decision
values of a 5-fold cross-validation of the training set (what libsvm's ``-b 1`` does) but
with the slope kept positive, so the ranking always follows the decision value (libsvm's
own fit inverted it on some 50-example training sets, giving a ROC AUC below 0.5).
``C`` and ``gamma`` are either given or chosen by a 5-fold cross-validation on the training
set alone (``tune=True``; the chosen values are saved, a loaded model is not re-tuned).
Training examples may carry weights (:func:`perception.ranker_examples.domain_weights`: twin
and real scenes count alike however many of each there are).

Calibration stage: a map of decision values to probabilities (:mod:`perception.recalibration`:
Platt's sigmoid or isotonic regression) fitted where the SVM was not, and used from then on
(the training-CV sigmoid is kept, to compare on held-out data): either on a calibration set
disjoint from the training set (:meth:`Ranker.calibrate`), or on the out-of-fold decision
values of the training set itself with folds that leave whole groups out, e.g. scene
categories (:meth:`Ranker.calibrate_out_of_fold`), the map chosen by its ECE on the groups it
was not fitted on. Grouped folds show the map how the SVM's scores degrade on a kind of scene
it never saw, which a calibration set drawn from the training kinds cannot. Whether the
probabilities were *shown* calibrated is recorded in the model's metadata: the ECE
(:mod:`perception.calibration`) on held-out real and twin scenes, with the data it was
measured on (:func:`held_out_figures`), read back by :meth:`Ranker.calibration_shown`.

Training examples and their labels (which segment is wrong) are built in
:mod:`perception.ranker_examples`.

Model files are JSON (no pickle): the feature names, feature version, package version,
SVM hyper-parameters, the training set itself with its weights, the calibration map and
the metadata; loading refits the SVM on that set with a fixed random seed (well under a
second for several hundred examples), so the same file gives the same model on every
machine and scikit-learn version. A file whose feature definition or format does not match
this code is refused with :class:`RankerModelError`.

Over 500 lines because the model file is one format read and written here: the SVM, its
calibration, the held-out figures that say whether the calibration was shown, and loading the
shipped model with its version checks.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.metrics import roc_auc_score
from sklearn.model_selection import GridSearchCV, StratifiedKFold, cross_val_predict
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from bus.errors import IntersegError
from perception.calibration import (
    BINNING,
    N_BINS,
    ece_noise_floor,
    expected_calibration_error,
    reliability_bins,
)
from perception.features import (
    FEATURE_NAMES,
    FEATURE_VERSION,
    LabelledCloud,
    all_segment_features,
)
from perception.recalibration import (
    METHODS,
    IsotonicMap,
    SigmoidMap,
    choose_map,
    fit_map,
    fit_sigmoid,
    map_from_json,
)

log = logging.getLogger(__name__)

MODEL_FORMAT = "interseg-ranker"
MODEL_FORMAT_VERSION = 3
#: Older format versions still read: 1 (no example weights, no calibration stage), 2 (a
#: calibration sigmoid only).
READ_FORMAT_VERSIONS = (1, 2, 3)
#: How a calibration map was fitted (:attr:`Ranker.calibration_fit`).
CALIBRATION_SPLIT = "calibration-split"
OUT_OF_FOLD = "out-of-fold"
TRAINING_CV = "training-cv"
#: The model shipped with the package.
DEFAULT_MODEL_PATH = Path(__file__).resolve().parent / "models" / "ranker.json"
#: Grid of the inner cross-validation (``Ranker(tune=True)``), on standardised features.
TUNE_C: tuple[float, ...] = (0.3, 1.0, 3.0, 10.0)
TUNE_GAMMA: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2)
#: Held-out sets whose calibration :meth:`Ranker.calibration_shown` asks for.
HELD_OUT_SETS: tuple[str, ...] = ("real", "twin")
#: Largest held-out ECE that counts as calibration shown (the bound of the exploration's rule
#: that the ranker alone may make a segment confident).
MAX_ECE = 0.05
#: Fewest held-out cases per set for a recorded ECE to count (ten per bin: fewer, and a bin's
#: observed frequency is too noisy to show anything).
MIN_HELD_OUT = 100


class RankerModelError(IntersegError):
    """A ranker model file is missing, malformed, or made for other features."""


def package_version() -> str:
    """The installed interseg version (``0.0.0+checkout`` when not installed)."""
    try:
        from importlib.metadata import version

        return version("interseg")
    except Exception:  # not installed: running from a checkout
        return "0.0.0+checkout"


class Ranker:
    """Scaler + RBF SVM with probability estimates: features → probability of being wrong.

    Args:
        C: SVM regularisation.
        gamma: RBF width (``"scale"`` or a float), on standardised features.
        random_state: seed of the calibration folds (deterministic fits).
        tune: choose ``C`` and ``gamma`` by a 5-fold stratified cross-validation (ROC AUC)
            of the training set over :data:`TUNE_C` × :data:`TUNE_GAMMA` at :meth:`fit`;
            the chosen values replace ``C`` and ``gamma``.
    """

    def __init__(
        self,
        C: float = 1.0,
        gamma: float | str = 0.1,
        random_state: int = 0,
        tune: bool = False,
    ):
        self.C = C
        self.gamma = gamma
        self.random_state = random_state
        self.tune = tune
        #: The sigmoid fitted on the training set's 5-fold cross-validated decision values.
        self.platt = SigmoidMap(1.0, 0.0)
        #: The map fitted where the SVM was not (:meth:`calibrate`,
        #: :meth:`calibrate_out_of_fold`), or None.
        self.calibration: SigmoidMap | IsotonicMap | None = None
        #: How it was fitted: :data:`CALIBRATION_SPLIT` or :data:`OUT_OF_FOLD`.
        self.calibration_fit = ""
        #: Examples it was fitted on.
        self.calibration_n = 0
        #: Each candidate method's ECE on the groups it was not fitted on (out-of-fold only).
        self.calibration_choice: dict[str, float] = {}
        self.feature_names: tuple[str, ...] = FEATURE_NAMES
        self.feature_version = FEATURE_VERSION
        self.meta: dict[str, Any] = {}
        self._X: np.ndarray | None = None
        self._y: np.ndarray | None = None
        self._w: np.ndarray | None = None
        self._model: Pipeline | None = None

    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` (or :meth:`load`) has run."""
        return self._model is not None

    def _checked(
        self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None, what: str
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y).astype(np.int64)
        if X.ndim != 2 or X.shape[1] != len(self.feature_names) or y.shape != (X.shape[0],):
            raise RankerModelError(
                f"{what} must be (S, {len(self.feature_names)}) features and (S,) "
                f"labels, got {X.shape} and {y.shape}"
            )
        w = None
        if sample_weight is not None:
            w = np.asarray(sample_weight, dtype=np.float64)
            if w.shape != y.shape or not np.all(np.isfinite(w) & (w > 0)):
                raise RankerModelError(
                    f"{what}: weights must be (S,) = {y.shape} positive numbers, got {w.shape}"
                )
        if len(np.unique(y)) < 2:
            raise RankerModelError(f"{what} needs both classes, got only {np.unique(y)}")
        return X, y, w

    def fit(self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None) -> Ranker:
        """Train on (S, F) features and (S,) labels (1 = wrong, 0 = correct).

        Args:
            X: (S, F) float64 features.
            y: (S,) int labels, 1 = wrong.
            sample_weight: optional (S,) positive example weights (e.g. ``domain_weights``),
                used by the SVM, the tuning and the training-CV sigmoid.

        Raises:
            RankerModelError: wrong shapes or a single class. A calibration set by
                :meth:`calibrate` is dropped (it was fitted to the previous SVM).
        """
        X, y, w = self._checked(X, y, sample_weight, "training set")
        if self.tune:
            self.C, self.gamma = self._tuned(X, y, w)
        model = self._pipeline(self.C, self.gamma)
        model.fit(X, y, svm__sample_weight=w)
        self.platt = self._platt(X, y, w)
        self._model, self._X, self._y, self._w = model, X, y, w
        self._set_calibration(None, "", 0, {})
        return self

    def _set_calibration(
        self,
        cal: SigmoidMap | IsotonicMap | None,
        fit: str,
        n: int,
        choice: dict[str, float],
    ) -> None:
        self.calibration, self.calibration_fit = cal, fit
        self.calibration_n, self.calibration_choice = n, choice

    def calibrate(
        self,
        X: np.ndarray,
        y: np.ndarray,
        sample_weight: np.ndarray | None = None,
        method: str = "sigmoid",
    ) -> Ranker:
        """Fit the probability map on a calibration set the SVM was not trained on.

        Args:
            X: (S, F) float64 features of the calibration set.
            y: (S,) int labels, 1 = wrong.
            sample_weight: optional (S,) positive weights (e.g. ``domain_weights``).
            method: ``"sigmoid"`` or ``"isotonic"`` (:func:`perception.recalibration.fit_map`).

        Raises:
            RankerModelError: an untrained ranker, wrong shapes, a single class, or a set on
                which larger decision values are not more often wrong (a sigmoid that would
                invert the ranking).
        """
        X, y, w = self._checked(X, y, sample_weight, "calibration set")
        try:
            cal = fit_map(method, self.decision_function(X), y, w)
        except ValueError as exc:
            raise RankerModelError(f"calibration set: {exc}; not calibrating on it") from exc
        self._set_calibration(cal, CALIBRATION_SPLIT, len(y), {})
        return self

    def out_of_fold_decisions(self, groups: np.ndarray) -> np.ndarray:
        """(S,) decision values of each training example by an SVM fitted (same ``C``,
        ``gamma`` and weights) on the examples of the other groups only.

        Args:
            groups: (S,) group of each training example (e.g. its scene category).

        Raises:
            RankerModelError: an untrained ranker, groups not matching the training set, fewer
                than two groups, or a group whose complement holds a single class.
        """
        if self._X is None or self._y is None:
            raise RankerModelError("the ranker is not trained: fit() or load() it first")
        g = np.asarray(groups)
        if g.shape != self._y.shape:
            raise RankerModelError(
                f"groups must be one per training example, {self._y.shape}, got {g.shape}"
            )
        if len(np.unique(g)) < 2:
            raise RankerModelError("out-of-fold calibration needs at least two groups")
        d = np.zeros(len(g), dtype=np.float64)
        for grp in np.unique(g):
            held, rest = g == grp, g != grp
            if len(np.unique(self._y[rest])) < 2:
                raise RankerModelError(f"without group {grp!r} the training set has one class")
            w = None if self._w is None else self._w[rest]
            model = self._pipeline(self.C, self.gamma).fit(
                self._X[rest], self._y[rest], svm__sample_weight=w
            )
            sign = 1.0 if int(model.classes_[1]) == 1 else -1.0
            d[held] = sign * np.asarray(model.decision_function(self._X[held]))
        return d

    def calibrate_out_of_fold(
        self, groups: np.ndarray, methods: tuple[str, ...] = METHODS
    ) -> Ranker:
        """Fit the probability map on the training set's out-of-fold decision values, folds
        leaving one group out (:meth:`out_of_fold_decisions`), the method chosen among
        ``methods`` by its ECE on groups it was not fitted on
        (:func:`perception.recalibration.choose_map`).

        Args:
            groups: (S,) group of each training example; at least two.
            methods: candidate maps (``"sigmoid"``, ``"isotonic"``).

        Raises:
            RankerModelError: as :meth:`out_of_fold_decisions`, or no map fits.
        """
        d = self.out_of_fold_decisions(groups)
        assert self._y is not None
        try:
            cal, eces = choose_map(d, self._y, np.asarray(groups), self._w, methods)
        except ValueError as exc:
            raise RankerModelError(f"out-of-fold calibration: {exc}") from exc
        self._set_calibration(cal, OUT_OF_FOLD, len(self._y), eces)
        return self

    def _pipeline(self, C: float, gamma: float | str) -> Pipeline:
        svm = SVC(kernel="rbf", C=C, gamma=gamma, class_weight="balanced")
        return Pipeline([("scale", StandardScaler()), ("svm", svm)])

    def _folds(self, y: np.ndarray) -> StratifiedKFold:
        n = int(min(5, np.bincount(y).min()))
        return StratifiedKFold(max(n, 2), shuffle=True, random_state=self.random_state)

    def _tuned(self, X: np.ndarray, y: np.ndarray, w: np.ndarray | None) -> tuple[float, float]:
        if int(np.bincount(y).min()) < 2:
            return float(self.C), float(self.gamma) if not isinstance(self.gamma, str) else 0.1
        grid = GridSearchCV(
            self._pipeline(1.0, 0.1),
            {"svm__C": list(TUNE_C), "svm__gamma": list(TUNE_GAMMA)},
            cv=self._folds(y),
            scoring="roc_auc",
        )
        grid.fit(X, y, svm__sample_weight=w)
        best = grid.best_params_
        log.info("ranker: C=%g gamma=%g by cross-validation", best["svm__C"], best["svm__gamma"])
        return float(best["svm__C"]), float(best["svm__gamma"])

    def _platt(self, X: np.ndarray, y: np.ndarray, w: np.ndarray | None) -> SigmoidMap:
        """Sigmoid ``p = 1 / (1 + exp(-(a d + b)))`` of the decision value ``d``, ``a`` > 0."""
        if int(np.bincount(y).min()) < 2:
            return SigmoidMap(1.0, 0.0)
        d = cross_val_predict(
            self._pipeline(self.C, self.gamma),
            X,
            y,
            cv=self._folds(y),
            method="decision_function",
            params={"svm__sample_weight": w},
        )
        try:
            return fit_sigmoid(d, y, w)
        except ValueError:  # the folds disagree with the full fit: plain logistic of d
            return SigmoidMap(1.0, 0.0)

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """(S,) float64 SVM decision values of (S, F) feature rows (larger = more doubtful)."""
        if self._model is None:
            raise RankerModelError("the ranker is not trained: fit() or load() it first")
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != len(self.feature_names):
            raise RankerModelError(
                f"features must be (S, {len(self.feature_names)}), got {X.shape}"
            )
        if X.shape[0] == 0:
            return np.zeros(0, dtype=np.float64)
        d = np.asarray(self._model.decision_function(X), dtype=np.float64)
        sign = 1.0 if int(self._model.classes_[1]) == 1 else -1.0
        return sign * d

    def predict_proba(self, X: np.ndarray, calibrated: bool = True) -> np.ndarray:
        """(S,) float64 probability that each of (S, F) feature rows is a wrong segment.

        Args:
            X: (S, F) float64 features.
            calibrated: use the calibration map when there is one (as :meth:`rank` does);
                False: the training-CV sigmoid, to compare the two.
        """
        d = self.decision_function(X)
        use = self.calibration if calibrated and self.calibration is not None else self.platt
        return use(d)

    def rank(self, seg: LabelledCloud) -> list[tuple[int, float]]:
        """Every segment with its probability of being wrong, the most doubtful first.

        Equal probabilities (an isotonic map's steps) are ordered by decision value, then by
        segment id, so the result does not depend on segment order.
        """
        ids, X = all_segment_features(seg)
        d = self.decision_function(X)
        p = self.predict_proba(X)
        order = sorted(range(len(ids)), key=lambda k: (-round(p[k], 12), -d[k], ids[k]))
        return [(int(ids[k]), float(p[k])) for k in order]

    def calibration_shown(self, max_ece: float = MAX_ECE, min_samples: int = MIN_HELD_OUT) -> bool:
        """Whether the metadata records a held-out ECE ≤ ``max_ece`` on every set of
        :data:`HELD_OUT_SETS`, each measured on at least ``min_samples`` cases.

        The figures are those :func:`held_out_figures` wrote into ``meta["held_out"]`` when the
        model was trained; a model without them (or with a set missing) has not shown it.
        """
        held = self.meta.get("held_out")
        if not isinstance(held, dict):
            return False
        for name in HELD_OUT_SETS:
            fig = held.get(name)
            if not isinstance(fig, dict):
                return False
            ece, n = fig.get("ece"), fig.get("n")
            if not isinstance(ece, (int, float)) or not isinstance(n, int):
                return False
            if not (n >= min_samples and ece <= max_ece):
                return False
        return True

    # ------------------------------------------------------------------ persistence

    def to_json(self) -> dict[str, Any]:
        """The model as a JSON-friendly dict (training set, weights and calibration included)."""
        if self._X is None or self._y is None:
            raise RankerModelError("cannot save an untrained ranker")
        return {
            "format": MODEL_FORMAT,
            "format_version": MODEL_FORMAT_VERSION,
            "feature_names": list(self.feature_names),
            "feature_version": self.feature_version,
            "package_version": package_version(),
            "params": {"C": self.C, "gamma": self.gamma, "random_state": self.random_state},
            "calibration": None
            if self.calibration is None
            else {
                "fit": self.calibration_fit,
                "n": self.calibration_n,
                "choice": self.calibration_choice,
                "map": self.calibration.to_json(),
            },
            "meta": self.meta,
            "X": [[float(v) for v in row] for row in self._X],
            "y": [int(v) for v in self._y],
            "sample_weight": None if self._w is None else [float(v) for v in self._w],
        }

    def save(self, path: str | Path) -> None:
        """Write the model file (JSON)."""
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(self.to_json(), indent=None, separators=(",", ":")))

    @classmethod
    def from_json(cls, data: Any, source: str = "<dict>") -> Ranker:
        """Rebuild (refit) a ranker from :meth:`to_json` output.

        Raises:
            RankerModelError: wrong format, or features that differ from this code's.
        """
        if not isinstance(data, dict) or data.get("format") != MODEL_FORMAT:
            raise RankerModelError(f"{source}: not an interseg ranker model")
        if data.get("format_version") not in READ_FORMAT_VERSIONS:
            raise RankerModelError(
                f"{source}: model format version {data.get('format_version')!r}, this code "
                f"reads {', '.join(map(str, READ_FORMAT_VERSIONS))}"
            )
        names = tuple(data.get("feature_names", ()))
        if names != FEATURE_NAMES or data.get("feature_version") != FEATURE_VERSION:
            raise RankerModelError(
                f"{source}: model made for features {list(names)} version "
                f"{data.get('feature_version')!r} (package {data.get('package_version')!r}); "
                f"this code computes {list(FEATURE_NAMES)} version {FEATURE_VERSION}: "
                "retrain it with `interseg ranker train`"
            )
        if data.get("package_version") != package_version():
            log.info(
                "%s: model saved by interseg %s, running %s (same features, accepted)",
                source,
                data.get("package_version"),
                package_version(),
            )
        try:
            params = data["params"]
            ranker = cls(
                C=float(params["C"]),
                gamma=params["gamma"]
                if isinstance(params["gamma"], str)
                else float(params["gamma"]),
                random_state=int(params["random_state"]),
            )
            X = np.asarray(data["X"], dtype=np.float64)
            y = np.asarray(data["y"], dtype=np.int64)
            raw_w = data.get("sample_weight")
            w = None if raw_w is None else np.asarray(raw_w, dtype=np.float64)
            cal = data.get("calibration")
            calibration = None
            if cal is not None:  # format 2 holds the sigmoid's fields at the top
                calibration = map_from_json(cal.get("map", cal))
                fit = str(cal.get("fit", CALIBRATION_SPLIT))
                choice = {str(k): float(v) for k, v in dict(cal.get("choice", {})).items()}
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise RankerModelError(f"{source}: malformed model: {exc}") from exc
        try:
            ranker.fit(X, y, w)
        except RankerModelError as exc:
            raise RankerModelError(f"{source}: {exc}") from exc
        ranker.meta = dict(data.get("meta", {}))
        if cal is not None:
            ranker._set_calibration(calibration, fit, int(cal["n"]), choice)
        return ranker

    @classmethod
    def load(cls, path: str | Path) -> Ranker:
        """Read a model file written by :meth:`save`.

        Raises:
            RankerModelError: missing, unreadable or mismatching file.
        """
        try:
            data = json.loads(Path(path).read_text())
        except FileNotFoundError as exc:
            raise RankerModelError(f"{path}: no such ranker model file") from exc
        except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise RankerModelError(f"{path}: cannot read ranker model: {exc}") from exc
        return cls.from_json(data, str(path))


def held_out_figures(
    ranker: Ranker, X: np.ndarray, y: np.ndarray, n_bins: int = N_BINS
) -> dict[str, Any]:
    """What the ranker's probabilities are worth on a held-out set: ROC AUC, ECE, bins.

    Args:
        ranker: a trained ranker.
        X: (S, F) float64 features of segments the ranker was neither trained nor
            calibrated on.
        y: (S,) int labels, 1 = wrong.
        n_bins: equal-count bins of the ECE and the reliability diagram.

    Returns:
        ``{"n", "n_wrong", "auc"`` (None with one class)``, "ece", "bins", "ece_floor",
        "map", "candidates", "binning", "n_bins"}``: ``ece`` and ``bins`` of the
        probabilities the ranker ranks with (``map``: :func:`map_name` of the map in use);
        ``candidates`` the ECE and bins of each map it has (the training-CV sigmoid and the
        calibration map); ``ece_floor`` what a perfectly calibrated predictor would show on
        as many cases (:func:`perception.calibration.ece_noise_floor`).
    """
    lab = np.asarray(y).astype(np.int64)
    d = ranker.decision_function(X)
    maps: dict[str, SigmoidMap | IsotonicMap] = {map_name(TRAINING_CV, ranker.platt): ranker.platt}
    if ranker.calibration is not None:
        maps[map_name(ranker.calibration_fit, ranker.calibration)] = ranker.calibration
    candidates = {}
    for name, m in maps.items():
        p = m(d)
        candidates[name] = {
            "ece": expected_calibration_error(p, lab, n_bins),
            "bins": [bin_.to_json() for bin_ in reliability_bins(p, lab, n_bins)],
        }
    used = list(maps)[-1]
    return {
        "n": len(lab),
        "n_wrong": int(lab.sum()),
        "auc": float(roc_auc_score(lab, d)) if 0 < lab.sum() < len(lab) else None,
        "ece": candidates[used]["ece"],
        "bins": candidates[used]["bins"],
        "ece_floor": ece_noise_floor(ranker.predict_proba(X), n_bins),
        "map": used,
        "candidates": candidates,
        "binning": BINNING,
        "n_bins": n_bins,
    }


def pooled_figures(
    sets: Sequence[tuple[np.ndarray, np.ndarray]], n_bins: int = N_BINS
) -> dict[str, Any]:
    """The figures of :func:`held_out_figures` for the probabilities of several held-out sets
    taken together, each set's from its own ranker (e.g. one per left-out category).

    Args:
        sets: ``(y, p)`` pairs: (S,) int labels, 1 = wrong, and (S,) probabilities of wrong.
        n_bins: equal-count bins.

    Returns:
        As :func:`held_out_figures`, with ``map`` ``"pooled"`` its only candidate; ``auc`` ranks
        the probabilities of different rankers against each other.
    """
    y = np.concatenate([np.asarray(t).astype(np.int64) for t, _ in sets])
    p = np.concatenate([np.asarray(q, dtype=np.float64) for _, q in sets])
    bins = [bin_.to_json() for bin_ in reliability_bins(p, y, n_bins)]
    ece = expected_calibration_error(p, y, n_bins)
    return {
        "n": len(y),
        "n_wrong": int(y.sum()),
        "auc": float(roc_auc_score(y, p)) if 0 < y.sum() < len(y) else None,
        "ece": ece,
        "bins": bins,
        "ece_floor": ece_noise_floor(p, n_bins),
        "map": "pooled",
        "candidates": {"pooled": {"ece": ece, "bins": bins}},
        "binning": BINNING,
        "n_bins": n_bins,
    }


def map_name(fit: str, m: SigmoidMap | IsotonicMap) -> str:
    """A calibration map's name in figures: how it was fitted and its method, e.g.
    ``"out-of-fold isotonic"``."""
    return f"{fit} {m.method}"


_DEFAULT: Ranker | None = None


def load_default() -> Ranker:
    """The model shipped in ``perception/models/ranker.json`` (loaded once, then cached)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = Ranker.load(DEFAULT_MODEL_PATH)
    return _DEFAULT


def calibration_shown(max_ece: float = MAX_ECE) -> bool:
    """:meth:`Ranker.calibration_shown` of the shipped model (:func:`load_default`)."""
    return load_default().calibration_shown(max_ece)


def fit_examples(examples: Sequence[tuple[np.ndarray, np.ndarray]], **kwargs: Any) -> Ranker:
    """Fit a ranker on several ``(X, y)`` pairs stacked together."""
    X = np.concatenate([x for x, _ in examples]) if examples else np.zeros((0, len(FEATURE_NAMES)))
    y = np.concatenate([t for _, t in examples]) if examples else np.zeros(0, dtype=np.int64)
    return Ranker(**kwargs).fit(X, y)
