"""Answers a blind tester found not understood or wrongly handled, round 12 (#33 items 2–4):
a count check asked for ever, which questions of more than two candidates and their answers,
stacking said as an answer, and a "no" that keeps what follows it."""

from __future__ import annotations

import pytest
from dialog_helpers import FakeOps, fake_segmentation
from dialog_paraphrases import CONTEXTS

from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.runner import ScriptChannel, converse
from dialog.session import DialogSession
from perception.analysis import SceneAnalysis

INTERP = Interpreter()


def _act(ctx: str, text: str) -> tuple[str, dict[str, object]] | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    act = c.contextualize(INTERP.interpret(tokenize(text)), text)
    return (act.kind.value, act.args()) if act is not None else None


def _analysis(colors: list[str]) -> SceneAnalysis:
    seg = fake_segmentation(colors)
    return SceneAnalysis(seg, lambda s: [(i.id, 0.5) for i in s.segments], FakeOps())


# ------------------------------------------------------------ d. the count check, once more


@pytest.mark.parametrize(
    "answers",
    [
        ["no", "no", "no", "no", "no", "no"],
        ["no", "no", "no", "nope, still wrong", "no", "no"],
        ["no", "no", "no", "no, there are three objects", "no", "no"],
    ],
)
def test_a_question_asked_again_with_nothing_changed_ends_in_a_give_up(
    answers: list[str],
) -> None:
    sa = _analysis(["green", "yellow"])
    ch = ScriptChannel(answers)
    res = converse(DialogSession(), sa, ch)
    assert res.reason == "gave_up" and not res.confirmed and not sa.done
    assert ch.said[-1] == "Sorry, I will leave it as it is."
    assert not any("thank" in line.lower() for line in ch.said)
    # the count check is said at most twice (the opening, once after the splits ran out)
    assert sum(line.startswith("I think there are") for line in ch.said) <= 2
    assert res.turns <= 4


def test_a_question_after_a_change_is_not_a_repeat() -> None:
    sa = _analysis(["green", "yellow"])
    ch = ScriptChannel(["no, there are three objects", "yes", "yes", "yes"])
    res = converse(DialogSession(), sa, ch)
    assert res.confirmed and [op.kind for op in sa.operations] == ["split"]
