"""Grammar, concepts and the robust interpreter."""

from __future__ import annotations

import pytest

from bus.errors import ConfigError
from dialog.concepts import Concept, isa, number
from dialog.grammar import DEFAULT_GRAMMAR, Grammar, Phrase, parse_pattern, tokenize
from dialog.interpreter import Interpreter
from dialog.iu import IU, Edit, EditType, Pipeline
from dialog.modules import InterpreterModule, TypedRecognizerModule
from dialog.payloads import Hypothesis, TextLine, Word


def _interp(text: str) -> list[str]:
    return [str(c) for c in Interpreter().interpret(tokenize(text)).concepts]


def test_concept_inheritance() -> None:
    assert isa("Red", "Color") and isa("Red", "Concept") and not isa("Red", "Place")
    assert Concept("Anaphora").isa("Object")
    assert isa("NextTo", "Relation") and isa("Yes", "Feedback")


def test_pattern_syntax_errors_name_the_pattern() -> None:
    with pytest.raises(ConfigError, match="missing"):
        parse_pattern("(a | b")
    with pytest.raises(ConfigError, match="unknown slot type"):
        parse_pattern("{x:Colour}")


def test_slot_accepts_subtypes_of_its_type() -> None:
    g = Grammar(
        [Phrase("Red", "red"), Phrase("Blue", "blue"), Phrase("Object", "the {color:Color} one")]
    )
    got = Interpreter(g).interpret(["the", "blue", "one"])
    assert got.concepts == (Concept("Object", {"color": Concept("Blue")}),)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("No, the yellow one!", ["No", "Object(color:Yellow)"]),
        ("No, next to each other", ["No", "NextTo"]),
        ("no there are three objects", ["No", "Count(nobjects:Number(value:3))"]),
        ("uh, well, um, the yellow one", ["Object(color:Yellow)"]),
        ("the the yellow one", ["Object(color:Yellow)"]),
        ("the yel- yellow one", ["Object(color:Yellow)"]),
        ("the green, I mean the yellow one", ["Object(color:Yellow)"]),
        ("the green no the yellow one", ["Object(color:Yellow)"]),
        ("two, uh, three objects", ["Count(nobjects:Number(value:3))"]),
        ("on top, no, next to each other", ["NextTo"]),
        ("split the red one, I mean the blue one", ["Split(object:Object(color:Blue))"]),
        ("yes, I mean no", ["No"]),
        ("the one on the left", ["Object(place:Leftmost)"]),
        ("the right one", ["Object(place:Rightmost)"]),
        ("right", ["Yes"]),
        ("that's right", ["Yes"]),
        ("it", ["Anaphora"]),
    ],
)
def test_fillers_hesitations_corrections(text: str, want: list[str]) -> None:
    assert _interp(text) == want


def test_unknown_words_are_skipped_and_reported() -> None:
    got = Interpreter().interpret(tokenize("blorp the yellow one zzz"))
    assert [str(c) for c in got.concepts] == ["Object(color:Yellow)"]
    assert got.skipped == ("blorp", "zzz")
    assert not Interpreter().interpret(tokenize("blah blah")).understood


def test_generation_uses_the_same_phrases() -> None:
    count = Concept("Count", {"nobjects": number(3)})
    words = DEFAULT_GRAMMAR.generate(count)
    assert words == ["there", "are", "three", "objects"]
    assert Interpreter().interpret(words).concepts == (count,)
    with pytest.raises(ConfigError):
        DEFAULT_GRAMMAR.generate(Concept("Explore", {"nobjects": number(1)}))


def test_jsgf_is_generated_from_the_grammar() -> None:
    js = DEFAULT_GRAMMAR.to_jsgf(known_words=None)
    assert js.startswith("#JSGF V1.0;")
    assert "public <utterance>" in js and "<color> = red |" in js
    assert " 3 " not in js  # digits are typed, not spoken


def test_incremental_interpretation_revokes_and_commits() -> None:
    edits: list[Edit] = []
    p = Pipeline([TypedRecognizerModule(), InterpreterModule()], taps=[edits.append])
    out = p.push([Edit(EditType.ADD, IU(TextLine("no the yellow one"), "test"))])
    hyps = [e for e in edits if isinstance(e.iu.payload, Hypothesis)]
    adds = [e for e in hyps if e.type == EditType.ADD]
    assert len(adds) == 4  # one hypothesis per word
    assert sum(e.type == EditType.REVOKE for e in hyps) == 3
    assert [str(c) for c in adds[1].iu.payload.interp.concepts] == ["No"]
    final = [e for e in out if e.type == EditType.COMMIT]
    assert len(final) == 1 and final[0].iu is adds[-1].iu
    words = [u for u in final[0].iu.grounded_in if isinstance(u.payload, Word)]
    assert [w.payload.word for w in words] == ["no", "the", "yellow", "one"]
    assert isinstance(words[0].grounding()[0].payload, TextLine)
