"""The kinds of answer issue 33 found misread, each in several forms.

Negation scoping over what follows it, "one" as a pronoun, restrictive adverbs, pairs named
in an answer, and rephrasings of stacking.
"""

from __future__ import annotations

import pytest
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct
from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter

INTERP = Interpreter()


def answer(ctx: str, text: str) -> DialogAct | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    return c.contextualize(INTERP.interpret(tokenize(text)), text)


@pytest.mark.slow
@pytest.mark.parametrize(
    "text",
    [
        "no, they are separate objects",
        "no, they're two separate things",
        "no, they are different things",
        "no, don't merge them",
        "no, do not join them",
        "they are not one object",
        "no, not the same",
        "no, the red and the blue are different objects",
        "no, the red one and the blue one are separate objects",
        "no, it's two objects",
        "no, they are two independent objects",
        "nope, they are not the same object",
    ],
)
def test_a_no_to_a_merge_question_is_never_a_merge(text: str) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ("not on top of each other", ActKind.NEG_FEEDBACK),
        ("no, they're not stacked, they're side by side", ActKind.ASSERT_RESEGMENT),
        ("not stacked, side by side", ActKind.ASSERT_RESEGMENT),
    ],
)
def test_not_negates_the_relation_it_precedes(text: str, kind: ActKind) -> None:
    act = answer("rel_top", text)
    assert act is not None and act.kind == kind
    if kind == ActKind.ASSERT_RESEGMENT:
        assert act.relation is not None and act.relation.value == "NextTo"


@pytest.mark.parametrize(
    ("text", "color"),
    [
        ("the yellow segment, not the green one", "yellow"),
        ("not the green, the yellow", "yellow"),
        ("not the green segment but the yellow one", "yellow"),
    ],
)
def test_a_negated_object_is_the_one_not_meant(text: str, color: str) -> None:
    act = answer("split_green", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert act.object is not None and act.object.color == color


@pytest.mark.parametrize("text", ["no, don't split it", "no, it is one", "no, it's only one thing"])
def test_a_refused_split_is_not_a_split(text: str) -> None:
    act = answer("split_green", text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "relation"),
    [
        ("one is on the other", "TopOf"),
        ("yes, one is on top of the other", "TopOf"),
        ("yeah, one sits on top of the other", "TopOf"),
        ("no, one is next to the other", "NextTo"),
        ("no, one is right next to the other", "NextTo"),
        ("no, one is behind the other", "InFrontOf"),
        ("no, one stands behind the other one", "InFrontOf"),
        ("no, one is to the left of the other", "NextTo"),
    ],
)
def test_one_as_a_pronoun_is_not_a_count(text: str, relation: str) -> None:
    act = answer("rel_top", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert act.nobjects == 2 and act.relation is not None and act.relation.value == relation


def test_one_as_a_pronoun_in_a_count_answer() -> None:
    act = answer("count2", "no, there are three, one is on top of another")
    assert act is not None and (act.kind, act.nobjects) == (ActKind.ASSERT_SCENE, 3)
    act = answer("which", "the one on the left")
    assert act is not None and act.object is not None and act.object.place == "leftmost"


@pytest.mark.slow
@pytest.mark.parametrize(
    "text",
    ["yes, only two", "just two, yes", "there are just two", "there's only two", "yep, two"],
)
def test_restrictive_words_confirm_the_robot_count(text: str) -> None:
    act = answer("count2", text)
    assert act is not None and act.kind == ActKind.CONFIRM_SCENE


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "kind", "n"),
    [
        ("count2", "no, only one", ActKind.ASSERT_SCENE, 1),
        ("count2", "no, there are exactly three", ActKind.ASSERT_SCENE, 3),
        ("check", "no, there are only two", ActKind.ASSERT_SCENE, 2),
        ("merge", "yes, just one object", ActKind.ASSERT_MERGE, None),
        ("merge", "yes, only one object", ActKind.ASSERT_MERGE, None),
        ("split_green", "no, just the yellow segment", ActKind.ASSERT_RESEGMENT, 2),
        ("which", "only the left one", ActKind.ASSERT_RESEGMENT, 2),
        ("check", "exactly", ActKind.CONFIRM_SCENE, None),
    ],
)
def test_restrictive_words_keep_the_phrase_they_modify(
    ctx: str, text: str, kind: ActKind, n: int | None
) -> None:
    act = answer(ctx, text)
    assert act is not None and (act.kind, act.nobjects) == (kind, n)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "colors"),
    [
        ("yes, the red and the blue are the same object", ["red", "blue"]),
        ("the red and the blue boxes are one object", ["red", "blue"]),
        ("the red and the green segments belong together", ["red", "green"]),
        ("no, the red and the green are", ["red", "green"]),
        ("no, the blue and the green are the same object", ["blue", "green"]),
        ("no, but the blue and the yellow are", ["blue", "yellow"]),
        ("not those, the green and the yellow are one object", ["green", "yellow"]),
    ],
)
def test_a_named_pair_keeps_both_segments(text: str, colors: list[str]) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == ActKind.ASSERT_MERGE
    assert [o.color for o in act.objects] == colors


def test_a_named_pair_outside_a_merge_question() -> None:
    act = answer("check", "no, the red and the blue boxes are the same object")
    assert act is not None and act.kind == ActKind.ASSERT_MERGE
    assert [o.color for o in act.objects] == ["red", "blue"]


def test_never_the_same_segment_twice() -> None:
    c = Contextualizer()
    c.robot_said(CONTEXTS["split_green"], 8, 8, 8)
    act = c.contextualize(INTERP.interpret(tokenize("merge it and it")), "merge it and it")
    assert act is None or act.kind != ActKind.ASSERT_MERGE


@pytest.mark.slow
@pytest.mark.parametrize(
    "text",
    [
        "yes, one is sitting on the other",
        "yes, they are sitting on each other",
        "one is resting on top of the other one",
        "yes, one object is placed on the other",
        "yes, one is stacked on top of the other",
        "they are piled on each other",
        "yes, one is lying on the other",
        "yes, the smaller one is on top",
    ],
)
def test_stacking_rephrasings(text: str) -> None:
    act = answer("rel_top", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert act.object is not None and act.object.id == 47
    assert act.relation is not None and act.relation.value == "TopOf" and act.nobjects == 2
