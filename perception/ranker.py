"""Ranking segments by the probability of being wrong (dialog paper §V-B).

An RBF support vector machine behind a standard scaler maps the features of
:mod:`perception.features` to ``p_wrong``, the probability that a segment is not exactly one
object. The probability is Platt's sigmoid of the SVM decision value, fitted on decision
values of a 5-fold cross-validation of the training set (what libsvm's ``-b 1`` does) but
with the slope kept positive, so the ranking always follows the decision value (libsvm's
own fit inverted it on some 50-example training sets, giving a ROC AUC below 0.5).
``C`` and ``gamma`` are either given or chosen by a 5-fold cross-validation on the training
set alone (``tune=True``; the chosen values are saved, a loaded model is not re-tuned).
Training examples may carry weights (:func:`domain_weights`: twin and real scenes count
alike however many of each there are).

Calibration stage (:meth:`Ranker.calibrate`): the sigmoid is refitted on the decision values
of a calibration set disjoint from the training set and gives the probabilities from then on
(the training-CV sigmoid is kept, to compare the two on held-out data). Whether the
probabilities were *shown* calibrated is recorded in the model's metadata: the ECE
(:mod:`perception.calibration`) on held-out real and twin scenes, with the data it was
measured on (:func:`held_out_figures`), read back by :meth:`Ranker.calibration_shown`.

Labelling rule ("correct"): a segment is **correct** when at least 80 % of its points lie on
one ground-truth object *and* at least 80 % of that object's points lie in the segment;
every other segment (two objects in one, a fragment of an object, mostly background) is
**wrong** (label 1, the positive class).

Model files are JSON (no pickle): the feature names, feature version, package version,
SVM hyper-parameters, the training set itself with its weights, the calibration sigmoid and
the metadata; loading refits the SVM on that set with a fixed random seed (well under a
second for several hundred examples), so the same file gives the same model on every
machine and scikit-learn version. A file whose feature definition or format does not match
this code is refused with :class:`RankerModelError`.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.linear_model import LogisticRegression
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
from perception.types import SceneCloud

log = logging.getLogger(__name__)

MODEL_FORMAT = "interseg-ranker"
MODEL_FORMAT_VERSION = 2
#: Older format versions still read: 1 (no example weights, no calibration stage).
READ_FORMAT_VERSIONS = (1, 2)
#: The model shipped with the package.
DEFAULT_MODEL_PATH = Path(__file__).resolve().parent / "models" / "ranker.json"
#: Thresholds of the labelling rule.
PURITY_MIN = 0.8
COVERAGE_MIN = 0.8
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


def segment_correctness(labels: np.ndarray, gt: np.ndarray) -> dict[int, bool]:
    """Apply the labelling rule to every segment.

    Args:
        labels: (N,) int segment labels, 0 = background.
        gt: (N,) int ground-truth object ids of the same points, 0 = no object.

    Returns:
        ``{segment id: True if correct}`` (see the module docstring for the rule).
    """
    lab = np.asarray(labels).astype(np.int64)
    g = np.asarray(gt).astype(np.int64)
    if lab.shape != g.shape:
        raise ValueError(f"labels {lab.shape} and gt {g.shape} differ in shape")
    obj_size = np.bincount(g, minlength=int(g.max(initial=0)) + 1)
    out: dict[int, bool] = {}
    for sid in np.unique(lab):
        if sid <= 0:
            continue
        inside = g[lab == sid]
        counts = np.bincount(inside, minlength=len(obj_size))
        counts[0] = 0  # background is never "the object"
        best = int(np.argmax(counts))
        purity = counts[best] / max(len(inside), 1)
        coverage = counts[best] / max(int(obj_size[best]), 1) if best > 0 else 0.0
        out[int(sid)] = bool(best > 0 and purity >= PURITY_MIN and coverage >= COVERAGE_MIN)
    return out


def _contiguous(labels: np.ndarray) -> np.ndarray:
    """Relabel so the segment ids are 1…n (0 stays background)."""
    lab = np.asarray(labels)
    ids = np.unique(lab[lab > 0])
    lut = np.zeros(int(lab.max(initial=0)) + 1, dtype=np.int32)
    lut[ids] = np.arange(1, len(ids) + 1, dtype=np.int32)
    return np.asarray(lut[lab], dtype=np.int32)


@dataclass
class _Labelled:
    cloud: SceneCloud
    labels: np.ndarray


def training_examples(
    seg: LabelledCloud, gt: np.ndarray, seen: set[bytes] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Features and wrong-labels of every segment of a segmentation.

    Args:
        seg: the segmentation (cloud and labels).
        gt: (N,) int ground-truth object per cloud point, 0 = none.
        seen: point sets already used (several hypotheses of one scene share most of their
            segments: every object of the ground truth is in each merged-pair hypothesis);
            segments whose point set is in it are left out, the others are added to it.
            ``None``: keep every segment.

    Returns:
        ``(X, y)``: (S, F) float64 features and (S,) int64, 1 = wrong, 0 = correct.
    """
    ids, X = all_segment_features(seg)
    correct = segment_correctness(seg.labels, gt)
    y = np.array([0 if correct[i] else 1 for i in ids], dtype=np.int64)
    if seen is not None and ids:
        lab = np.asarray(seg.labels)
        keep = []
        for k, i in enumerate(ids):
            key = np.flatnonzero(lab == i).astype(np.int64).tobytes()
            if key not in seen:
                seen.add(key)
                keep.append(k)
        X, y = X[keep], y[keep]
    return X, y


def align_moments(X_source: np.ndarray, X_reference: np.ndarray) -> np.ndarray:
    """Give each feature of ``X_source`` the mean and standard deviation it has in the reference.

    Unsupervised domain alignment (no labels used): the twin renders objects in flat
    colours, so the hue entropy of a single twin object is about 0 where a real textured
    one has 0.35–0.8, and twin objects are smaller (fewer points, lower tops). A scaler fit
    on twin examples puts every real segment several standard deviations away from all
    support vectors; matching the first two moments per feature keeps each domain's order.

    Args:
        X_source: (S, F) float64 features of one domain (e.g. twin segments).
        X_reference: (R, F) float64 features of the domain to match (e.g. real segments).

    Returns:
        (S, F) float64 aligned copy of ``X_source``.
    """
    src = np.asarray(X_source, dtype=np.float64)
    ref = np.asarray(X_reference, dtype=np.float64)
    if src.ndim != 2 or ref.ndim != 2 or src.shape[1] != ref.shape[1]:
        raise ValueError(f"feature arrays {src.shape} and {ref.shape} do not match")
    if len(src) == 0 or len(ref) == 0:
        return src.copy()
    s_std = src.std(axis=0)
    z = (src - src.mean(axis=0)) / np.where(s_std > 1e-12, s_std, 1.0)
    return np.asarray(z * ref.std(axis=0) + ref.mean(axis=0), dtype=np.float64)


def ground_truth_hypotheses(
    cloud: SceneCloud, gt: np.ndarray, touch_m: float = 0.02, seed: int = 0
) -> list[LabelledCloud]:
    """Hypotheses made from the ground truth, for training: right ones and typical errors.

    One labelling with every object as its own segment (all correct), one per pair of
    touching objects merged into one segment (that segment wrong: under-segmentation), and
    one with the largest object cut in two halves across its longest horizontal axis (both
    halves wrong: over-segmentation).

    Args:
        cloud: the scene's above-table cloud.
        gt: (N,) int object per point, 0 = none.
        touch_m: two objects touch when some of their points are this close, metres.
        seed: random seed of the subsampling used for the touch test.
    """
    from scipy.spatial import cKDTree

    from perception.features import gravity_box_axes

    g = np.asarray(gt).astype(np.int64)
    objs = [int(o) for o in np.unique(g) if o > 0 and np.count_nonzero(g == o) >= 30]
    out: list[LabelledCloud] = []
    if not objs:
        return out
    base = np.zeros(len(g), dtype=np.int32)
    for k, o in enumerate(objs, start=1):
        base[g == o] = k
    out.append(_Labelled(cloud, base))
    rng = np.random.default_rng(seed)
    pts = np.asarray(cloud.points_world)
    trees = {}
    for o in objs:
        p = pts[g == o]
        if len(p) > 2000:
            p = p[rng.choice(len(p), 2000, replace=False)]
        trees[o] = (cKDTree(p), p)
    for i, a in enumerate(objs):
        for b in objs[i + 1 :]:
            d, _ = trees[a][0].query(trees[b][1], k=1, distance_upper_bound=touch_m)
            if np.isfinite(d).any():
                merged = base.copy()
                merged[g == b] = objs.index(a) + 1
                out.append(_Labelled(cloud, _contiguous(merged)))
    biggest = max(objs, key=lambda o: int(np.count_nonzero(g == o)))
    m = g == biggest
    axes = gravity_box_axes(pts[m], np.asarray(cloud.plane[:3]))
    t = pts[m] @ axes[0]
    split = base.copy()
    idx = np.flatnonzero(m)
    split[idx[t > np.median(t)]] = len(objs) + 1
    out.append(_Labelled(cloud, split))
    return out


def domain_weights(domain: np.ndarray) -> np.ndarray:
    """Example weights that give every domain the same total weight, 1 on average.

    Without them a training set of many twin segments and fewer real ones is fitted mostly
    to the twin.

    Args:
        domain: (S,) labels of each example's domain (any hashable values, e.g. "real", "twin").

    Returns:
        (S,) float64 weights: ``S / (D · count of the example's domain)`` for ``D`` domains.
    """
    dom = np.asarray(domain)
    if dom.ndim != 1:
        raise ValueError(f"domain must be an (S,) array, got {dom.shape}")
    if len(dom) == 0:
        return np.zeros(0, dtype=np.float64)
    _, inverse, counts = np.unique(dom, return_inverse=True, return_counts=True)
    return np.asarray(len(dom) / (len(counts) * counts[inverse]), dtype=np.float64)


def _sigmoid(a: float, b: float, d: np.ndarray) -> np.ndarray:
    return np.asarray(1.0 / (1.0 + np.exp(-(a * d + b))), dtype=np.float64)


def _fit_sigmoid(
    d: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None
) -> tuple[float, float]:
    """``(a, b)`` of ``p = 1 / (1 + exp(-(a d + b)))`` by weighted logistic regression on ``d``."""
    lr = LogisticRegression(C=100.0).fit(d.reshape(-1, 1), y, sample_weight=sample_weight)
    return float(lr.coef_[0, 0]), float(lr.intercept_[0])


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
        self.platt = (1.0, 0.0)
        #: ``(a, b)`` of the sigmoid fitted on a calibration set (:meth:`calibrate`), or None.
        self.calibration: tuple[float, float] | None = None
        #: Examples of that calibration set.
        self.calibration_n = 0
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
            sample_weight: optional (S,) positive example weights (e.g. :func:`domain_weights`),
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
        self.calibration, self.calibration_n = None, 0
        return self

    def calibrate(
        self, X: np.ndarray, y: np.ndarray, sample_weight: np.ndarray | None = None
    ) -> Ranker:
        """Refit the probability sigmoid on a calibration set the SVM was not trained on.

        Args:
            X: (S, F) float64 features of the calibration set.
            y: (S,) int labels, 1 = wrong.
            sample_weight: optional (S,) positive weights (e.g. :func:`domain_weights`).

        Raises:
            RankerModelError: an untrained ranker, wrong shapes, a single class, or a set on
                which larger decision values are not more often wrong (a sigmoid that would
                invert the ranking).
        """
        X, y, w = self._checked(X, y, sample_weight, "calibration set")
        a, b = _fit_sigmoid(self.decision_function(X), y, w)
        if not a > 1e-6:
            raise RankerModelError(
                f"calibration set of {len(y)} examples: wrong segments do not have larger "
                f"decision values (slope {a:.3g}); not calibrating on it"
            )
        self.calibration, self.calibration_n = (a, b), len(y)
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

    def _platt(self, X: np.ndarray, y: np.ndarray, w: np.ndarray | None) -> tuple[float, float]:
        """Sigmoid ``p = 1 / (1 + exp(-(a d + b)))`` of the decision value ``d``, ``a`` > 0."""
        if int(np.bincount(y).min()) < 2:
            return 1.0, 0.0
        d = cross_val_predict(
            self._pipeline(self.C, self.gamma),
            X,
            y,
            cv=self._folds(y),
            method="decision_function",
            params={"svm__sample_weight": w},
        )
        a, b = _fit_sigmoid(d, y, w)
        if not a > 1e-6:  # the folds disagree with the full fit: plain logistic of d
            return 1.0, 0.0
        return a, b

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
            calibrated: use the calibration-set sigmoid when there is one (as :meth:`rank`
                does); False: the training-CV sigmoid, to compare the two.
        """
        d = self.decision_function(X)
        a, b = self.calibration if calibrated and self.calibration is not None else self.platt
        return _sigmoid(a, b, d)

    def rank(self, seg: LabelledCloud) -> list[tuple[int, float]]:
        """Every segment with its probability of being wrong, the most doubtful first.

        Ties are broken by segment id, so the result does not depend on segment order.
        """
        ids, X = all_segment_features(seg)
        p = self.predict_proba(X)
        pairs = [(int(i), float(v)) for i, v in zip(ids, p, strict=True)]
        return sorted(pairs, key=lambda t: (-round(t[1], 12), t[0]))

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
                "method": "platt",
                "a": self.calibration[0],
                "b": self.calibration[1],
                "n": self.calibration_n,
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
            calibration = None if cal is None else (float(cal["a"]), float(cal["b"]))
            calibration_n = 0 if cal is None else int(cal["n"])
        except (KeyError, TypeError, ValueError) as exc:
            raise RankerModelError(f"{source}: malformed model: {exc}") from exc
        try:
            ranker.fit(X, y, w)
        except RankerModelError as exc:
            raise RankerModelError(f"{source}: {exc}") from exc
        ranker.meta = dict(data.get("meta", {}))
        ranker.calibration, ranker.calibration_n = calibration, calibration_n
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
        "sigmoid", "candidates", "binning", "n_bins"}``: ``ece`` and ``bins`` of the
        probabilities the ranker ranks with (``sigmoid``: ``"training-cv"`` or
        ``"calibration-split"``); ``candidates`` the ECE and bins of each sigmoid it has;
        ``ece_floor`` what a perfectly calibrated predictor would show on as many cases
        (:func:`perception.calibration.ece_noise_floor`).
    """
    lab = np.asarray(y).astype(np.int64)
    d = ranker.decision_function(X)
    sigmoids = {"training-cv": ranker.platt}
    if ranker.calibration is not None:
        sigmoids["calibration-split"] = ranker.calibration
    candidates = {}
    for name, (a, b) in sigmoids.items():
        p = _sigmoid(a, b, d)
        candidates[name] = {
            "ece": expected_calibration_error(p, lab, n_bins),
            "bins": [bin_.to_json() for bin_ in reliability_bins(p, lab, n_bins)],
        }
    used = "training-cv" if ranker.calibration is None else "calibration-split"
    return {
        "n": len(lab),
        "n_wrong": int(lab.sum()),
        "auc": float(roc_auc_score(lab, d)) if 0 < lab.sum() < len(lab) else None,
        "ece": candidates[used]["ece"],
        "bins": candidates[used]["bins"],
        "ece_floor": ece_noise_floor(ranker.predict_proba(X), n_bins),
        "sigmoid": used,
        "candidates": candidates,
        "binning": BINNING,
        "n_bins": n_bins,
    }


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
