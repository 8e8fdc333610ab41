"""A pushed hypothesis that landed on a static same-coloured twin is searched for elsewhere
(``VerifyConfig.max_foreign_unchanged``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import perception.push.tracking.relocalisation as tracker_module
from bus.messages import RgbdFrame
from perception.push.change import detect_change
from perception.push.cloud import organise
from perception.push.colour_icp import ColourTree, IcpConfig, IcpResult, Relocalisation
from perception.push.hypotheses import hypothesis_from_pixels
from perception.push.synthetic import SyntheticBox, render
from perception.push.tracker import PushTracker, TrackerConfig
from perception.push.verify import VerifyConfig, verify_points

from . import push_scenes as ps

PUSHED = SyntheticBox((-0.08, 0.0), (0.06, 0.06, 0.08), 0.0, (200, 40, 40))
TWIN = SyntheticBox((0.08, 0.0), (0.06, 0.06, 0.08), 0.0, (200, 40, 40))
MOVED = PUSHED.moved(0.0, 0.12, 0.0)


def _frames() -> tuple[RgbdFrame, RgbdFrame]:
    return render([PUSHED, TWIN], ps.W, ps.H), render([MOVED, TWIN], ps.W, ps.H)


def _onto_twin() -> np.ndarray:
    return TWIN.pose() @ np.linalg.inv(PUSHED.pose())


def _true_motion() -> np.ndarray:
    return MOVED.pose() @ np.linalg.inv(PUSHED.pose())


def test_points_landing_on_a_twin_that_stayed_are_foreign_unchanged() -> None:
    before, after = _frames()
    cb, ca = organise(before), organise(after)
    hyp = hypothesis_from_pixels(
        cb, np.flatnonzero((ps.lab(before).reshape(-1) == 1) & cb.valid), "test", 1
    )
    change = detect_change(cb, ca)
    valid = np.flatnonzero(ca.valid)
    icp = IcpConfig()
    tree = ColourTree(ca.points_world[valid], ca.chroma[valid], icp.colour_weight_m)
    cfg = VerifyConfig(max_foreign_unchanged=0.25)
    on_twin = verify_points(hyp, _onto_twin(), ca, tree, valid, change.changed_after, cfg, icp)
    true = verify_points(hyp, _true_motion(), ca, tree, valid, change.changed_after, cfg, icp)
    assert on_twin.score_m < cfg.max_score_m  # the twin fits as well as the object itself
    assert on_twin.foreign_unchanged > 0.8
    assert true.foreign_unchanged < 0.05
    never = VerifyConfig(max_foreign_unchanged=1.0)
    off = verify_points(hyp, _onto_twin(), ca, tree, valid, change.changed_after, never, icp)
    assert off.foreign_unchanged == 0.0  # not computed when the limit is off


@pytest.mark.parametrize("limit", [1.0, 0.25])
@pytest.mark.slow
def test_a_pushed_box_placed_on_its_static_twin_is_searched_for_elsewhere(
    monkeypatch: pytest.MonkeyPatch, limit: float
) -> None:
    real = tracker_module.relocalise
    calls = {"n": 0}

    def first_onto_twin(points: np.ndarray, *args: object, **kwargs: object) -> Relocalisation:
        # the multi-start search of the pushed hypothesis (analysed first) settles on the twin
        calls["n"] += 1
        if calls["n"] == 1:
            return Relocalisation(IcpResult(_onto_twin(), 0.0, 0.0, 1.0, 0), "twin", 1, 0.0)
        return real(points, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(tracker_module, "relocalise", first_onto_twin)
    before, after = _frames()
    base = TrackerConfig()
    config = dataclasses.replace(
        base, verify=dataclasses.replace(base.verify, max_foreign_unchanged=limit)
    )
    tracker = PushTracker(config)
    hyps = tracker.observe_before(before)
    lab = ps.lab(before).reshape(-1)
    pushed = max((int((lab[h.pixel_index] == 1).sum()), h.id) for h in hyps)[1]
    analysis = tracker.observe_after(after, pushed)
    first = next(o for o in analysis.outcomes if o.hypothesis_id == pushed)
    ratio, fp = ps.ratio_fp(analysis.segment_mask, ps.lab(after), 1)
    if limit < 1.0:  # found where it went, and followed there
        assert first.relocalisation_start.startswith("elsewhere/") and first.accepted
        assert np.linalg.norm(first.T_motion[:3, 3] - _true_motion()[:3, 3]) < 0.02
        assert ratio > 0.8 and fp < 0.1
    else:  # without the limit its outcome is the twin's place, rejected (nothing changed there)
        assert first.relocalisation_start == "twin" and not first.accepted
