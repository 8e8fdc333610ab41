"""Generalisation to answers written blind to the grammar (tests/dialog/blind_paraphrases.py).

The held-out half is scored, never tuned on; ``tests/dialog/blind_scoring.py --held`` prints
its figures per context.
"""

from __future__ import annotations

import blind_paraphrases_2 as second
import pytest
from blind_paraphrases import CASES, QUESTIONS, split
from blind_scoring import score_all, summary

from bus.acts import ActKind, DialogAct
from dialog.contextualizer import Contextualizer

# measured held-out accuracy 0.938, less a margin of about six answers in 160
HELD_OUT_ACCURACY = 0.90
# measured on the held-out half; the target is 0 (see the strict xfail below)
HELD_OUT_DANGEROUS = 1


def test_the_halves_are_fixed_and_cover_every_context() -> None:
    dev, held = split()
    assert len(CASES) >= 300
    assert len(dev) + len(held) == len(CASES)
    assert not {(c, t) for c, t, _ in dev} & {(c, t) for c, t, _ in held}
    assert {c for c, _, _ in held} == set(QUESTIONS) == {c for c, _, _ in dev}
    assert split() == (dev, held)


@pytest.mark.slow
def test_development_half() -> None:
    acc, _, dangerous = summary(score_all(split()[0]))
    assert acc >= 0.97 and dangerous == 0


@pytest.mark.slow
def test_held_out_half_does_not_regress() -> None:
    acc, per, dangerous = summary(score_all(split()[1]))
    assert acc >= HELD_OUT_ACCURACY, per
    assert dangerous <= HELD_OUT_DANGEROUS


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="held out: 1 dangerous error remains; the target is 0")
def test_held_out_half_has_no_dangerous_error() -> None:
    assert summary(score_all(split()[1]))[2] == 0


@pytest.mark.slow
def test_scoring_catches_a_contextualizer_that_merges_everything(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def always_merge(self: Contextualizer, interp: object, text: str = "") -> DialogAct:
        return DialogAct(ActKind.ASSERT_MERGE, speaker="user")

    monkeypatch.setattr(Contextualizer, "contextualize", always_merge)
    acc, _, dangerous = summary(score_all(split()[1]))
    assert acc < HELD_OUT_ACCURACY and dangerous > HELD_OUT_DANGEROUS


# the second blind set: measured held-out accuracy 0.945, less a margin of about six in 219
SECOND_HELD_OUT_ACCURACY = 0.92
SECOND_HELD_OUT_DANGEROUS = 1


@pytest.mark.slow
def test_second_set_development_half() -> None:
    acc, _, dangerous = summary(score_all(second.split()[0]))
    assert acc >= 0.97 and dangerous == 0


@pytest.mark.slow
def test_second_set_held_out_half_does_not_regress() -> None:
    acc, per, dangerous = summary(score_all(second.split()[1]))
    assert acc >= SECOND_HELD_OUT_ACCURACY, per
    assert dangerous <= SECOND_HELD_OUT_DANGEROUS
