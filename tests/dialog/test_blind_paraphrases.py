"""Generalisation to answers written blind to the grammar (tests/dialog/blind_paraphrases.py).

Both halves of sets 1 and 2 are development data (``tests/dialog/blind_scoring.py --set N
--held --show`` prints and lists them); a later blind set is the held-out one.
"""

from __future__ import annotations

import blind_paraphrases_2 as second
import pytest
from blind_paraphrases import CASES, QUESTIONS, split
from blind_scoring import score_all, summary

from bus.acts import ActKind, DialogAct
from dialog.contextualizer import Contextualizer

# Both halves of the first two blind sets are development data now (a third set, scored
# elsewhere, is the held-out one): every answer of theirs is tuned on, so the bar is high.
DEVELOPMENT_ACCURACY = 0.97
# a contextualizer that merges everything scores far below, with many dangerous errors
MERGE_EVERYTHING_ACCURACY = 0.5


def test_the_halves_are_fixed_and_cover_every_context() -> None:
    dev, held = split()
    assert len(CASES) >= 300
    assert len(dev) + len(held) == len(CASES)
    assert not {(c, t) for c, t, _ in dev} & {(c, t) for c, t, _ in held}
    assert {c for c, _, _ in held} == set(QUESTIONS) == {c for c, _, _ in dev}
    assert split() == (dev, held)


@pytest.mark.slow
@pytest.mark.parametrize("which", [split, second.split], ids=["set1", "set2"])
def test_blind_sets_are_understood_without_dangerous_errors(which: object) -> None:
    dev, held = which()  # type: ignore[operator]
    acc, per, dangerous = summary(score_all(dev + held))
    assert acc >= DEVELOPMENT_ACCURACY, per
    assert dangerous == 0


@pytest.mark.slow
def test_scoring_catches_a_contextualizer_that_merges_everything(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def always_merge(self: Contextualizer, interp: object, text: str = "") -> DialogAct:
        return DialogAct(ActKind.ASSERT_MERGE, speaker="user")

    monkeypatch.setattr(Contextualizer, "contextualize", always_merge)
    acc, _, dangerous = summary(score_all(split()[1]))
    assert acc < MERGE_EVERYTHING_ACCURACY and dangerous > 10


def test_the_scorer_resolves_references_to_the_scene_s_segments() -> None:
    """A reference is right when it names the segment meant, by colour, place or both; a
    reference to another segment, or to none, is wrong."""
    from blind_scoring import _same_object

    from bus.acts import ObjectRef

    assert _same_object(ObjectRef(color="yellow"), "yellow", "rightmost", "split_green")
    assert _same_object(ObjectRef(place="rightmost"), "yellow", "rightmost", "split_green")
    assert not _same_object(ObjectRef(color="green"), "yellow", "rightmost", "split_green")
    assert not _same_object(ObjectRef(), "yellow", "rightmost", "split_green")
    # two green segments: the colour alone does not say which
    assert not _same_object(ObjectRef(color="green"), "green", "leftmost", "which")
    assert _same_object(ObjectRef(color="green", place="leftmost"), "green", "leftmost", "which")
