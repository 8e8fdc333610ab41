"""The neighbours a push flung or turned over are said (issue 31: a push that toppled or
flung a neighbour went unsaid in the log)."""

from __future__ import annotations

import numpy as np

from perception.push.session import disturbed, disturbed_words
from perception.push.types import Hypothesis, HypothesisOutcome, PushAnalysis


def _hyp(hid: int, centre: tuple[float, float, float]) -> Hypothesis:
    pts = np.asarray(centre) + np.random.default_rng(hid).uniform(-0.02, 0.02, (20, 3))
    z = np.zeros((20, 3), np.float32)
    return Hypothesis(hid, pts, z, z, np.arange(20), np.zeros(20, np.int32), "unicolour")


def _motion(shift: tuple[float, float, float], tilt_deg: float = 0.0) -> np.ndarray:
    a = np.radians(tilt_deg)
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]
    T[:3, 3] = shift
    return T


def _outcome(h: Hypothesis, T: np.ndarray, accepted: bool = True) -> HypothesisOutcome:
    moved = h.points_world @ T[:3, :3].T + T[:3, 3]
    motion = float(np.mean(np.linalg.norm(moved - h.points_world, axis=1)))
    return HypothesisOutcome(
        h.id, h.source, T, motion, 0.0, 1.0, accepted, "", np.ones(len(h), bool), before=h
    )


def test_a_flung_and_a_toppled_neighbour_are_said_and_one_pushed_along_is_not() -> None:
    pushed, part, along, flung, fell = (_hyp(i, (0.1 * i, 0.0, 0.05)) for i in range(1, 6))
    push = np.array([0.05, 0.0, 0.0])
    outcomes = [
        _outcome(pushed, _motion((0.05, 0.0, 0.0))),
        _outcome(part, _motion((0.051, 0.0, 0.0))),  # a part of the pushed object: the same
        _outcome(along, _motion((0.04, 0.0, 0.0))),  # pushed along, no farther than the push
        _outcome(flung, _motion((0.20, 0.05, 0.0))),  # 4× the push
        _outcome(fell, _motion((0.01, 0.0, 0.0), tilt_deg=80.0)),  # fell over where it stood
        _outcome(_hyp(6, (0.6, 0.0, 0.05)), _motion((0.5, 0.0, 0.0)), accepted=False),
    ]
    analysis = PushAnalysis(True, "", None, outcomes, objects=[pushed])
    found = disturbed(analysis, push)
    assert [(d.hypothesis_id, d.how) for d in found] == [(4, "flung"), (5, "toppled")]
    words = disturbed_words(found)
    assert "the push flung a neighbour: it moved 0.21 m, 4.1× the push's 0.05 m" in words
    assert "the push toppled a neighbour" in words and "tilted 80°" in words
    # a push that moved only the pushed object and what it pushed along disturbed nothing
    calm = PushAnalysis(True, "", None, outcomes[:3], objects=[pushed])
    assert disturbed(calm, push) == [] and disturbed_words([]) == ""
