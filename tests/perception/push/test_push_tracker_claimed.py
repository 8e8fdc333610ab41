"""Which neighbours may take points from the followed result (``claim_overlap``,
``claim_max_score_m``): one that verified onto the object's own points landed on it, one
that matched poorly claims nothing; the cut happens only while following an object."""

from __future__ import annotations

import numpy as np
import pytest

import perception.push.tracker as tracker_module
from perception.push.tracker import PushTracker, TrackerConfig
from perception.push.tracking.claims import cut_apart
from perception.push.types import Hypothesis, HypothesisOutcome

from . import push_scenes as ps
from .test_push_follow import _pushed_and_neighbour

#: the pushed hypothesis (1) and the neighbour (2) an earlier push moved apart
APART = {frozenset((1, 2))}


def test_a_claim_verified_onto_the_objects_own_points_is_ignored() -> None:
    # it verified 32 of the object's confirmed pixels and 32 of its candidates: it landed
    # on the object itself, so the candidates on its surface are not taken from the object
    pixels = np.r_[np.arange(32, 64), np.arange(64, 96)]
    for overlap, kept in ((1.0, 96), (0.2, 128)):
        cfg = TrackerConfig(claim_overlap=overlap)
        pushed, res, nb = _pushed_and_neighbour(pixels)
        assert len(cut_apart(res, [pushed, nb], APART, cfg)) == kept, overlap
    # a neighbour that verified only the candidates takes those on its surface (the 32 of
    # the 64 candidates nearer to it than to the object)
    pushed, res, nb = _pushed_and_neighbour(np.arange(64, 128))
    assert len(cut_apart(res, [pushed, nb], APART, TrackerConfig(claim_overlap=0.2))) == 96


def test_a_poorly_matched_hypothesis_claims_nothing() -> None:
    for max_score_m, kept in ((1.0, 96), (0.003, 128)):
        cfg = TrackerConfig(claim_max_score_m=max_score_m)
        pushed, res, nb = _pushed_and_neighbour(np.arange(64, 128))
        nb.score_m = 0.004  # matched at 4 mm
        assert len(cut_apart(res, [pushed, nb], APART, cfg)) == kept, max_score_m


def test_a_neighbour_never_told_apart_claims_nothing() -> None:
    pushed, res, nb = _pushed_and_neighbour(np.arange(64, 128))
    assert len(cut_apart(res, [pushed, nb], set(), TrackerConfig())) == 128


@pytest.mark.slow
def test_claims_are_cut_only_while_following_an_object(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []

    def record(
        obj: Hypothesis,
        outcomes: list[HypothesisOutcome],
        apart: set[frozenset[int]],
        cfg: TrackerConfig,
    ) -> Hypothesis:
        calls.append(tracker.pushes)
        return obj

    monkeypatch.setattr(tracker_module, "cut_apart", record)
    tracker = PushTracker()
    box = ps.RED
    frames = [ps.scene()]
    for m in [(0.07, 0.03, 0.4), (-0.05, 0.06, -0.3)]:
        box = box.moved(*m)
        frames.append(ps.scene([box, ps.BLUE, ps.GREEN]))
    tracker.observe_before(frames[0])
    for k in (1, 2):
        assert tracker.observe_after(frames[k]).objects
    assert calls == [2]  # not at push 1, when no object was followed yet
