"""Cutting off what a neighbour moving differently verified (``TrackerConfig.cut_claimed``):
a hypothesis that verified onto the followed object's own points landed on it and claims
nothing."""

from __future__ import annotations

import numpy as np
import pytest

import perception.push.tracker as tracker_module
from perception.push.tracker import PushTracker, TrackerConfig
from perception.push.tracking.claims import cut_claimed
from perception.push.tracking.config import TrackerConfig as Config
from perception.push.types import Hypothesis, HypothesisOutcome

from . import push_scenes as ps
from .test_push_follow import _pushed_and_neighbour


def test_a_claim_verified_onto_the_objects_own_points_is_ignored() -> None:
    # it verified 32 of the object's confirmed pixels and 32 of its candidates: it landed
    # on the object itself, so the candidates are not the neighbour's
    pixels = np.r_[np.arange(32, 64), np.arange(64, 96)]
    for overlap, kept in ((1.0, 96), (0.2, 128)):
        tracker = PushTracker(TrackerConfig(cut_claimed=True, claim_overlap=overlap))
        pushed, res, nb = _pushed_and_neighbour(pixels)
        assert len(cut_claimed(res, [pushed, nb], tracker.config)) == kept, overlap
    # a neighbour that verified only the candidates is still cut off
    tracker = PushTracker(TrackerConfig(cut_claimed=True, claim_overlap=0.2))
    pushed, res, nb = _pushed_and_neighbour(np.arange(64, 128))
    assert len(cut_claimed(res, [pushed, nb], tracker.config)) == 64


def test_a_poorly_matched_hypothesis_claims_nothing() -> None:
    for max_score_m, kept in ((1.0, 64), (0.003, 128)):
        tracker = PushTracker(TrackerConfig(cut_claimed=True, claim_max_score_m=max_score_m))
        pushed, res, nb = _pushed_and_neighbour(np.arange(64, 128))
        nb.score_m = 0.004  # matched at 4 mm
        assert len(cut_claimed(res, [pushed, nb], tracker.config)) == kept, max_score_m


def test_claims_are_cut_only_while_following_an_object(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []

    def record(obj: Hypothesis, outcomes: list[HypothesisOutcome], cfg: Config) -> Hypothesis:
        calls.append(tracker.pushes)
        return obj

    monkeypatch.setattr(tracker_module, "cut_claimed", record)
    tracker = PushTracker(TrackerConfig(cut_claimed=True))
    box = ps.RED
    frames = [ps.scene()]
    for m in [(0.07, 0.03, 0.4), (-0.05, 0.06, -0.3)]:
        box = box.moved(*m)
        frames.append(ps.scene([box, ps.BLUE, ps.GREEN]))
    tracker.observe_before(frames[0])
    for k in (1, 2):
        assert tracker.observe_after(frames[k]).objects
    assert calls == [2]  # not at push 1, when no object was followed yet
