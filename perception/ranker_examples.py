"""Training examples of the segment ranker: which segment is wrong, hypotheses from the
ground truth, example weights and the alignment of the twin's features to the real ones'.

Labelling rule ("correct"): a segment is **correct** when at least 80 % of its points lie on
one ground-truth object *and* at least 80 % of that object's points lie in the segment;
every other segment (two objects in one, a fragment of an object, mostly background) is
**wrong** (label 1, the positive class).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.features import LabelledCloud, all_segment_features
from perception.types import SceneCloud

__all__ = [
    "COVERAGE_MIN",
    "PURITY_MIN",
    "align_moments",
    "domain_weights",
    "ground_truth_hypotheses",
    "segment_correctness",
    "training_examples",
]

#: Thresholds of the labelling rule.
PURITY_MIN = 0.8
COVERAGE_MIN = 0.8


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
