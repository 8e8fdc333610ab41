"""The SVM ranker: labelling rule, order independence, save/load and refusal."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.features import FEATURE_NAMES
from perception.ranker import (
    Ranker,
    RankerModelError,
    load_default,
)
from perception.ranker_examples import (
    ground_truth_hypotheses,
    segment_correctness,
    training_examples,
)
from perception.types import SceneCloud


@dataclass
class Labelled:
    cloud: SceneCloud
    labels: np.ndarray


def _box(lo: tuple[float, float, float], size: tuple[float, float, float]) -> np.ndarray:
    axes = [np.arange(lo[k], lo[k] + size[k] + 1e-9, 0.01) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def four_boxes() -> tuple[SceneCloud, np.ndarray]:
    specs = [
        ((0, 0, 0), (1, 0, 0)),
        ((0.06, 0, 0), (0, 1, 0)),
        ((0.3, 0, 0), (0, 0, 1)),
        ((0.3, 0.2, 0), (1, 1, 0)),
    ]
    pts = np.concatenate(
        [_box(lo, (0.05, 0.05, 0.05 + 0.02 * k)) for k, (lo, _) in enumerate(specs)]
    )
    sizes = [len(_box(lo, (0.05, 0.05, 0.05 + 0.02 * k))) for k, (lo, _) in enumerate(specs)]
    colors = np.concatenate(
        [np.tile(c, (n, 1)) for (_, c), n in zip(specs, sizes, strict=True)]
    ).astype(np.float32)
    gt = np.concatenate([np.full(n, k + 1) for k, n in enumerate(sizes)]).astype(np.int32)
    return SceneCloud(pts, colors, np.arange(len(pts)), (1, len(pts))), gt


def test_labelling_rule() -> None:
    gt = np.array([1] * 10 + [2] * 10 + [0] * 5)
    lab = np.array([1] * 10 + [2] * 10 + [0] * 5)
    assert segment_correctness(lab, gt) == {1: True, 2: True}
    lab2 = np.array([1] * 10 + [1] * 10 + [0] * 5)  # two objects in one: purity 50 %
    assert segment_correctness(lab2, gt) == {1: False}
    lab3 = np.array([1] * 7 + [3] * 3 + [2] * 10 + [0] * 5)  # 70 % of object 1
    assert segment_correctness(lab3, gt) == {1: False, 2: True, 3: False}
    lab4 = np.array([1] * 10 + [2] * 8 + [1] * 2 + [0] * 5)  # 1: purity 10/12 = 83 %
    assert segment_correctness(lab4, gt) == {1: True, 2: True}
    lab5 = np.array([0] * 20 + [1] * 5)  # background only
    assert segment_correctness(lab5, gt) == {1: False}


def _fitted() -> Ranker:
    cloud, gt = four_boxes()
    pairs = [training_examples(h, gt) for h in ground_truth_hypotheses(cloud, gt)]
    X = np.concatenate([p[0] for p in pairs])
    y = np.concatenate([p[1] for p in pairs])
    assert set(y) == {0, 1}
    return Ranker().fit(np.concatenate([X, X + 1e-3]), np.concatenate([y, y]))


def test_ground_truth_hypotheses() -> None:
    cloud, gt = four_boxes()
    hyps = ground_truth_hypotheses(cloud, gt)
    # objects; boxes 1+2 merged (1 cm apart) — 3 and 4 are 15 cm apart; largest halved
    assert len(hyps) == 3
    assert [int(h.labels.max()) for h in hyps] == [4, 3, 5]


RANKER = _fitted()


@pytest.mark.slow
@settings(max_examples=15, deadline=None)
@given(st.permutations([1, 2, 3, 4]))
def test_rank_does_not_depend_on_segment_order(perm: list[int]) -> None:
    cloud, gt = four_boxes()
    lut = np.array([0, *perm])
    a = RANKER.rank(Labelled(cloud, gt))
    b = RANKER.rank(Labelled(cloud, lut[gt].astype(np.int32)))
    assert sorted(p for _, p in a) == pytest.approx(sorted(p for _, p in b))
    pa = dict(a)
    for sid, p in b:
        assert p == pytest.approx(pa[perm.index(sid) + 1])
    assert [p for _, p in a] == sorted((p for _, p in a), reverse=True)


@pytest.mark.slow
def test_save_load_roundtrip(tmp_path: Path) -> None:
    cloud, gt = four_boxes()
    path = tmp_path / "m.json"
    RANKER.save(path)
    back = Ranker.load(path)
    a, b = back.rank(Labelled(cloud, gt)), RANKER.rank(Labelled(cloud, gt))
    assert dict(a) == pytest.approx(dict(b), abs=1e-6)
    assert back.to_json()["feature_names"] == list(FEATURE_NAMES)


def test_mismatching_models_are_refused(tmp_path: Path) -> None:
    data = RANKER.to_json()
    for key, value in (("feature_version", 999), ("feature_names", ["hue"]), ("format_version", 7)):
        bad = dict(data, **{key: value})
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(RankerModelError, match=r"bad\.json"):
            Ranker.load(tmp_path / "bad.json")
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(RankerModelError, match="cannot read"):
        Ranker.load(tmp_path / "junk.json")
    with pytest.raises(RankerModelError, match="no such"):
        Ranker.load(tmp_path / "missing.json")
    with pytest.raises(RankerModelError, match="both classes"):
        Ranker().fit(np.zeros((4, len(FEATURE_NAMES))), np.zeros(4))
    with pytest.raises(RankerModelError, match="not trained"):
        Ranker().predict_proba(np.zeros((1, len(FEATURE_NAMES))))


def test_shipped_model_loads_and_ranks() -> None:
    ranker = load_default()
    assert ranker.feature_names == FEATURE_NAMES
    assert ranker.meta.get("n_examples", 0) >= 50
    cloud, gt = four_boxes()
    ranking = ranker.rank(Labelled(cloud, gt))
    assert sorted(i for i, _ in ranking) == [1, 2, 3, 4]
    assert all(0.0 <= p <= 1.0 for _, p in ranking)


@pytest.mark.slow
def test_split_aucs_as_in_the_paper() -> None:
    from behaviours.commands.ranker.evaluate import split_aucs
    from bus.errors import InputError

    rng = np.random.default_rng(0)
    y = (np.arange(200) % 2).astype(np.int64)
    X = rng.normal(size=(200, len(FEATURE_NAMES))) + 1.5 * y[:, None]
    splits = split_aucs(X, y, n_splits=5, n_train=50)
    assert len(splits) == 5
    assert all(s["n_train"] == 50 and s["n_test"] == 150 for s in splits)
    # 25 wrong + 25 correct to train, as in the paper: 75 wrong left to test
    assert all(s["n_wrong_test"] == 75 for s in splits)
    rand = split_aucs(X, y, n_splits=5, n_train=50, balanced=False, tune=False)
    assert len({s["n_wrong_test"] for s in rand}) > 1
    assert np.mean([s["auc"] for s in splits]) > 0.9
    noise = split_aucs(rng.normal(size=(200, len(FEATURE_NAMES))), y)
    assert np.mean([s["auc"] for s in noise]) < 0.7
    with pytest.raises(InputError):
        split_aucs(X[:40], y[:40])
    with pytest.raises(InputError, match="each class"):
        split_aucs(X[:80], np.r_[np.ones(10), np.zeros(70)].astype(np.int64))


def test_hypotheses_share_segments_once() -> None:
    cloud, gt = four_boxes()
    hyps = ground_truth_hypotheses(cloud, gt)
    every = sum(len(training_examples(h, gt)[1]) for h in hyps)
    seen: set[bytes] = set()
    once = [training_examples(h, gt, seen) for h in hyps]
    # objects 4; the merge adds one new segment (3 and 4 repeat); the halving adds two
    assert every == 4 + 3 + 5
    assert [len(y) for _, y in once] == [4, 1, 2]
    assert list(once[1][1]) == [1] and list(once[2][1]) == [1, 1]


def test_probability_follows_the_decision_value() -> None:
    rng = np.random.default_rng(1)
    y = (np.arange(60) % 2).astype(np.int64)
    X = rng.normal(size=(60, len(FEATURE_NAMES))) + 0.8 * y[:, None]
    r = Ranker().fit(X, y)
    Xq = rng.normal(size=(40, len(FEATURE_NAMES))) + 0.4
    d, p = r.decision_function(Xq), r.predict_proba(Xq)
    assert r.platt.a > 0
    np.testing.assert_array_equal(np.argsort(d, kind="stable"), np.argsort(p, kind="stable"))
    assert np.all((p > 0) & (p < 1))
    assert d[np.argmax(p)] == d.max()


@pytest.mark.slow
def test_tuning_picks_from_the_grid_and_is_saved(tmp_path: Path) -> None:
    from perception.ranker import TUNE_C, TUNE_GAMMA

    rng = np.random.default_rng(2)
    y = (np.arange(50) % 2).astype(np.int64)
    X = rng.normal(size=(50, len(FEATURE_NAMES))) + 1.0 * y[:, None]
    r = Ranker(tune=True).fit(X, y)
    assert r.C in TUNE_C and r.gamma in TUNE_GAMMA
    r.save(tmp_path / "t.json")
    back = Ranker.load(tmp_path / "t.json")
    assert (back.C, back.gamma, back.tune) == (r.C, r.gamma, False)
    np.testing.assert_allclose(back.predict_proba(X), r.predict_proba(X))


def test_align_moments() -> None:
    from perception.ranker_examples import align_moments

    rng = np.random.default_rng(3)
    src = rng.normal(size=(80, 3)) * [0.01, 2.0, 1.0] + [0.0, 5.0, -1.0]
    src[:, 2] = 4.0  # a constant feature stays at the reference mean
    ref = rng.normal(size=(120, 3)) * [0.2, 1.0, 3.0] + [0.6, 7.0, 2.0]
    out = align_moments(src, ref)
    np.testing.assert_allclose(out[:, :2].mean(axis=0), ref[:, :2].mean(axis=0), atol=1e-9)
    np.testing.assert_allclose(out[:, :2].std(axis=0), ref[:, :2].std(axis=0), rtol=1e-9)
    np.testing.assert_allclose(out[:, 2], ref[:, 2].mean())
    np.testing.assert_array_equal(np.argsort(out[:, 0]), np.argsort(src[:, 0]))
    with pytest.raises(ValueError, match="do not match"):
        align_moments(src, ref[:, :2])
