"""≥ 200 user utterances in context: ≥ 97 % must give the expected contextualized act."""

from __future__ import annotations

import pytest
from dialog_paraphrases import CASES, CONTEXTS

from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter


@pytest.mark.slow
def test_paraphrase_set_accuracy() -> None:
    assert len(CASES) >= 200
    interp = Interpreter()
    wrong = []
    for ctx, text, (kind, args) in CASES:
        c = Contextualizer()
        c.robot_said(CONTEXTS[ctx], 8, 8, 8)
        act = c.contextualize(interp.interpret(tokenize(text)), text)
        got = (act.kind.value, act.args()) if act is not None else None
        if got != (kind, args):
            wrong.append((ctx, text, got))
    accuracy = 1 - len(wrong) / len(CASES)
    assert accuracy >= 0.97, wrong
