"""Calibration of the ranker: ECE and reliability bins, the calibration stage, the recorded
held-out figures and ``calibration_shown``, and the rank reply that carries it."""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bus.codec import decode, encode, registered
from bus.errors import CodecError
from perception.calibration import (
    ece_noise_floor,
    expected_calibration_error,
    reliability_bins,
)
from perception.features import FEATURE_NAMES
from perception.ranker import (
    MAX_ECE,
    Ranker,
    RankerModelError,
    held_out_figures,
)
from perception.ranker_examples import domain_weights
from perception.recalibration import SigmoidMap

F = len(FEATURE_NAMES)

# ----------------------------------------------------------------------------- ECE and bins


def _reference_ece(p: np.ndarray, y: np.ndarray, n_bins: int) -> float:
    """The ECE written out: equal-count bins of the sorted cases, weighted |gap|."""
    order = np.argsort(p, kind="stable")
    total = 0.0
    for idx in np.array_split(order, n_bins):
        if len(idx):
            total += len(idx) * abs(y[idx].mean() - p[idx].mean())
    return total / len(p)


def test_calibrated_bins_give_zero() -> None:
    p = np.array([0.2] * 5 + [0.8] * 5)
    y = np.array([1, 0, 0, 0, 0, 1, 1, 0, 1, 1])
    bins = reliability_bins(p, y, n_bins=2)
    assert [b.n for b in bins] == [5, 5]
    assert [b.observed for b in bins] == pytest.approx([0.2, 0.8])
    assert [(b.p_lo, b.p_hi) for b in bins] == [(0.2, 0.2), (0.8, 0.8)]
    assert expected_calibration_error(p, y, n_bins=2) == pytest.approx(0.0, abs=1e-12)


def test_overconfident_predictions_give_a_large_ece() -> None:
    p = np.array([0.01] * 10 + [0.99] * 10)
    y = np.array([0, 1] * 10)  # half of each group wrong
    assert expected_calibration_error(p, y, n_bins=10) == pytest.approx(0.49)


def test_perfectly_calibrated_sample_is_near_zero_and_near_its_floor() -> None:
    rng = np.random.default_rng(5)
    p = rng.random(20000)
    y = (rng.random(20000) < p).astype(np.int64)
    ece = expected_calibration_error(p, y)
    assert ece < 0.015
    floor = ece_noise_floor(p, draws=20)
    assert 0.0 < floor < 0.015
    # the floor grows as the sample shrinks
    assert ece_noise_floor(p[:100], draws=50) > 3 * floor


def test_equal_count_bins_and_reference() -> None:
    rng = np.random.default_rng(1)
    p = rng.random(23)
    y = (rng.random(23) < 0.4).astype(np.int64)
    bins = reliability_bins(p, y, n_bins=10)
    assert [b.n for b in bins] == [3, 3, 3, 2, 2, 2, 2, 2, 2, 2]
    assert all(b.p_lo <= b.mean_predicted <= b.p_hi for b in bins)
    assert all(a.p_hi <= b.p_lo for a, b in itertools.pairwise(bins))
    np.testing.assert_allclose(expected_calibration_error(p, y), _reference_ece(p, y, 10))
    assert len(reliability_bins(p[:4], y[:4], n_bins=10)) == 4  # fewer cases than bins


@pytest.mark.slow
@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(0.0, 1.0), min_size=1, max_size=60, unique=True),
    st.randoms(use_true_random=False),
)
def test_ece_is_bounded_and_does_not_depend_on_case_order(probs: list[float], rnd: Any) -> None:
    p = np.array(probs)
    y = np.array([rnd.randint(0, 1) for _ in probs])
    perm = np.array(rnd.sample(range(len(p)), len(p)))
    e = expected_calibration_error(p, y)
    assert 0.0 <= e <= 1.0
    assert expected_calibration_error(p[perm], y[perm]) == pytest.approx(e, abs=1e-12)


def test_bad_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match="one length"):
        reliability_bins(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        reliability_bins(np.array([0.5, 1.5]), np.array([0, 1]))
    with pytest.raises(ValueError, match="0 or 1"):
        reliability_bins(np.array([0.5, 0.5]), np.array([0, 2]))
    with pytest.raises(ValueError, match="n_bins"):
        reliability_bins(np.array([0.5]), np.array([1]), n_bins=0)
    assert expected_calibration_error(np.zeros(0), np.zeros(0)) == 0.0


# ----------------------------------------------------------------------------- the ranker


def _data(n: int, seed: int, shift: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = (np.arange(n) % 2).astype(np.int64)
    return rng.normal(size=(n, F)) + shift * y[:, None], y


def _figures(ece: float, n: int) -> dict[str, Any]:
    return {"ece": ece, "n": n, "auc": 0.9, "data": {}}


def _calibrated_ranker() -> Ranker:
    X, y = _data(80, 0)
    dom = np.array(["real"] * 20 + ["twin"] * 60)
    r = Ranker().fit(X, y, domain_weights(dom))
    Xc, yc = _data(60, 1)
    return r.calibrate(Xc, yc, domain_weights(dom[:60]))


def test_domain_weights() -> None:
    w = domain_weights(np.array(["twin", "twin", "twin", "real"]))
    np.testing.assert_allclose(w, [2 / 3, 2 / 3, 2 / 3, 2.0])
    assert w.mean() == pytest.approx(1.0)
    assert len(domain_weights(np.array([], dtype=str))) == 0


@pytest.mark.slow
def test_calibration_stage_keeps_the_order_and_the_training_cv_sigmoid() -> None:
    r = _calibrated_ranker()
    assert isinstance(r.calibration, SigmoidMap) and r.calibration.a > 0
    assert r.calibration_n == 60 and r.calibration_fit == "calibration-split"
    X, _ = _data(40, 2, shift=0.5)
    d = r.decision_function(X)
    p1, p0 = r.predict_proba(X), r.predict_proba(X, calibrated=False)
    np.testing.assert_array_equal(np.argsort(d), np.argsort(p1))
    a, b = r.platt.a, r.platt.b
    np.testing.assert_allclose(p0, 1.0 / (1.0 + np.exp(-(a * d + b))))
    assert not np.allclose(p0, p1)
    with pytest.raises(RankerModelError, match="do not have larger"):
        r.calibrate(X, 1 - (d > np.median(d)).astype(np.int64))  # inverted outcomes
    with pytest.raises(RankerModelError, match="weights"):
        r.calibrate(X, (d > 0).astype(np.int64), np.zeros(len(d)))
    # a refit drops the calibration fitted to the previous SVM
    assert Ranker().fit(*_data(30, 3)).calibration is None


@pytest.mark.slow
def test_held_out_figures_report_both_sigmoids() -> None:
    r = _calibrated_ranker()
    X, y = _data(100, 4)
    fig = held_out_figures(r, X, y)
    assert fig["n"] == 100 and fig["n_wrong"] == 50 and fig["auc"] > 0.9
    assert fig["map"] == "calibration-split sigmoid" and fig["binning"] == "equal-count"
    assert set(fig["candidates"]) == {"training-cv sigmoid", "calibration-split sigmoid"}
    assert fig["ece"] == pytest.approx(expected_calibration_error(r.predict_proba(X), y))
    assert fig["candidates"]["training-cv sigmoid"]["ece"] == pytest.approx(
        expected_calibration_error(r.predict_proba(X, calibrated=False), y)
    )
    assert [b["n"] for b in fig["bins"]] == [10] * 10
    json.dumps(fig)  # JSON-friendly
    one_class = held_out_figures(r, X[y == 1], y[y == 1])
    assert one_class["auc"] is None


@pytest.mark.slow
def test_model_metadata_round_trip(tmp_path: Path) -> None:
    r = _calibrated_ranker()
    X, y = _data(100, 5)
    r.meta = {
        "held_out": {"real": held_out_figures(r, X, y), "twin": held_out_figures(r, X, y)},
        "train": {"frames": ["mosd-learn/learn0.pcd"], "twin": {"seed": 0, "scenes": 3}},
    }
    r.save(tmp_path / "m.json")
    back = Ranker.load(tmp_path / "m.json")
    assert back.meta == json.loads(json.dumps(r.meta))
    assert back.calibration == r.calibration and back.calibration_n == r.calibration_n
    np.testing.assert_allclose(back.predict_proba(X), r.predict_proba(X))
    np.testing.assert_allclose(
        back.predict_proba(X, calibrated=False), r.predict_proba(X, calibrated=False)
    )
    assert back.calibration_shown() == r.calibration_shown()


@pytest.mark.slow
def test_format_1_models_still_load(tmp_path: Path) -> None:
    data = Ranker().fit(*_data(40, 6)).to_json()
    data["format_version"] = 1
    del data["calibration"], data["sample_weight"]
    (tmp_path / "v1.json").write_text(json.dumps(data))
    back = Ranker.load(tmp_path / "v1.json")
    assert back.calibration is None and not back.calibration_shown()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("held", "kwargs", "shown"),
    [
        (None, {}, False),
        ({"real": _figures(0.03, 500), "twin": _figures(0.01, 1000)}, {}, True),
        ({"real": _figures(0.08, 500), "twin": _figures(0.01, 1000)}, {}, False),
        ({"real": _figures(0.08, 500), "twin": _figures(0.01, 1000)}, {"max_ece": 0.1}, True),
        ({"real": _figures(0.03, 500)}, {}, False),  # no twin figures
        ({"real": _figures(0.03, 40), "twin": _figures(0.01, 1000)}, {}, False),  # too few
        ({"real": {"n": 500}, "twin": _figures(0.01, 1000)}, {}, False),  # no ECE
    ],
)
def test_calibration_shown(
    held: dict[str, Any] | None, kwargs: dict[str, Any], shown: bool
) -> None:
    r = Ranker().fit(*_data(30, 7))
    if held is not None:
        r.meta["held_out"] = held
    assert r.calibration_shown(**kwargs) is shown
    assert MAX_ECE == 0.05


@pytest.mark.slow
def test_shipped_model_records_its_held_out_figures() -> None:
    from perception.ranker import HELD_OUT_SETS, calibration_shown, load_default

    ranker = load_default()
    held = ranker.meta["held_out"]
    for name in HELD_OUT_SETS:
        assert held[name]["n"] >= 100 and held[name]["data"]
        assert 0.0 <= held[name]["ece"] <= 1.0
        assert held[name]["binning"] == "equal-count" and len(held[name]["bins"]) == 10
    from behaviours.commands.ranker import TWIN_RANGE_SIZE, used_twin_seeds

    used = set(ranker.meta["train"]["frames"]) | set(ranker.meta["calibration"]["frames"])
    assert used.isdisjoint(held["real"]["data"]["frames"])
    twin = held["twin"]["data"]["twin"]
    lo = twin["seed"] * TWIN_RANGE_SIZE + twin.get("first", 0)
    assert all(b <= lo or lo + twin["scenes"] <= a for a, b in used_twin_seeds(ranker))
    assert calibration_shown() is ranker.calibration_shown()


# ----------------------------------------------------------------------------- the CLI parts


def test_frame_roles_and_keys() -> None:
    from behaviours.commands.ranker import frame_key, frame_roles

    assert frame_key("/d/mosd-learn/learn3.pcd") == "mosd-learn/learn3.pcd"
    assert frame_key("/d/ocid-easy/rgb/a.png") == "ocid-easy/rgb/a.png"
    roles = frame_roles([f"s/{k}.pcd" for k in range(10)])
    assert [roles[f"s/{k}.pcd"] for k in range(5)] == [
        "train",
        "train",
        "train",
        "calibration",
        "held_out",
    ]
    assert list(roles.values())[5:] == list(roles.values())[:5]


@pytest.mark.slow
def test_held_out_of_model_leaves_out_what_the_model_used(tmp_path: Path) -> None:
    from behaviours.commands.ranker import Examples
    from behaviours.commands.ranker.evaluate import held_out_of_model, plot_reliability
    from bus.errors import InputError

    r = _calibrated_ranker()
    r.meta = {
        "train": {"frames": ["s/0.pcd"], "twin": {"seed": 0, "scenes": 5}},
        "calibration": {"frames": ["s/1.pcd"], "twin": {"seed": 1, "scenes": 5}},
    }
    X, y = _data(120, 8)
    real = Examples(X, y, np.arange(120) % 3, ["s/0.pcd", "s/1.pcd", "s/2.pcd"])
    seeds: list[tuple[int, int]] = []

    def render(
        n: int, seed: int, cache: str | None, first: int = 0
    ) -> tuple[np.ndarray, np.ndarray]:
        seeds.append((seed, first))
        return _data(n * 10, 9)

    held = held_out_of_model(r, real, 12, None, None, render)
    assert held["real"]["n"] == 40 and held["real"]["data"]["frames"] == ["s/2.pcd"]
    assert held["twin"]["n"] == 120 and seeds == [(2, 0)]
    with pytest.raises(InputError, match="twin scenes 1000–1011 trained or calibrated"):
        held_out_of_model(r, real, 12, 1, None, render)
    # blocks of one range: the scenes after the calibration's are fresh, those in it are not
    r.meta["calibration"]["twin"] = {"seed": 34, "first": 333, "scenes": 40}
    held_out_of_model(r, real, 12, 34, None, render, twin_first=666)
    assert seeds[-1] == (34, 666)
    with pytest.raises(InputError, match="twin scenes 34360–34371"):
        held_out_of_model(r, real, 12, 34, None, render, twin_first=360)
    r.meta["held_out"] = {"twin": {"data": {"twin": {"seed": 34, "first": 666, "scenes": 12}}}}
    held_out_of_model(r, real, 12, None, None, render)  # the recorded block by default
    assert seeds[-1] == (34, 666)
    # a model that names only the folders it was trained on
    r.meta = {"trained_on": ["s"]}
    assert "real" not in held_out_of_model(r, real, 0, None, None, render)
    plot_reliability(held, tmp_path / "rel.png", "test")
    assert (tmp_path / "rel.png").stat().st_size > 10_000


# ----------------------------------------------------------------------------- the rank reply


def test_rank_reply_carries_calibration_shown_through_the_codec() -> None:
    from bus.perception_msgs import RankReply

    reply = RankReply("scene-1", [2, 1], [0.7, 0.1], calibration_shown=True)
    back = decode(encode(reply), RankReply)
    assert back == reply and back.calibration_shown is True
    assert decode(encode(RankReply("s")), RankReply).calibration_shown is False
    assert registered()["RankReply"] == 2
    old = bytes(encode(reply)).replace(b'"v":2', b'"v":1', 1)
    with pytest.raises(CodecError, match="version"):
        decode(old, RankReply)


@pytest.mark.slow
def test_the_service_says_whether_its_ranker_showed_calibration() -> None:
    from bus.messages import RgbdFrame
    from bus.perception_msgs import RankRequest, SegmentRequest
    from perception.segment import make_segmentation
    from perception.service import PerceptionService
    from perception.types import SceneCloud, Segmentation

    def segment(frame: RgbdFrame) -> Segmentation:
        pts = np.stack(np.meshgrid(*[np.arange(0, 0.05, 0.01)] * 3), -1).reshape(-1, 3)
        pts = np.concatenate([pts, pts + np.array([0.2, 0.0, 0.0])])
        cloud = SceneCloud(
            pts, np.full((len(pts), 3), 0.5, np.float32), np.arange(len(pts)), (25, 10)
        )
        return make_segmentation(cloud, np.repeat([1, 2], len(pts) // 2).astype(np.int32))

    frame = RgbdFrame(
        np.zeros((25, 10, 3), np.uint8), np.ones((25, 10), np.float32), np.eye(3), np.eye(4)
    )
    ranker = Ranker().fit(*_data(30, 10))
    for held, shown in (
        (None, False),
        ({"real": _figures(0.02, 200), "twin": _figures(0.01, 900)}, True),
    ):
        ranker.meta = {} if held is None else {"held_out": held}
        svc = PerceptionService(segment=segment, rank=ranker.rank)
        svc.segment(SegmentRequest(frame, rank=False))
        assert svc.rank(RankRequest()).calibration_shown is shown
    other = PerceptionService(segment=segment, rank=lambda seg: [(1, 0.1), (2, 0.0)])
    other.segment(SegmentRequest(frame, rank=False))
    assert other.rank(RankRequest()).calibration_shown is False
