"""Answer classes of issue 33's fifth round, each in several forms written for the test.

Informal spellings ("eachother", "pls", "ya"), clause links before a reason or a
description ("because", "since", "where"), verbs of appearance and composition ("seems like",
"consists of"), a segment named in "X is wrong" and then called "it", "it's N objects" to a
scene check, a "no" followed by editing terms, a relative clause of place ("the one that's on
the left"), how an object looks ("two colours") counting no objects, and one segment said to
be a part of the other ("the lid of it").
"""

from __future__ import annotations

import pytest
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct, Relation
from dialog.contextualizer import CHANGING, Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter, attribute_words

INTERP = Interpreter()
SPLIT, MERGE, SCENE = ActKind.ASSERT_RESEGMENT, ActKind.ASSERT_MERGE, ActKind.ASSERT_SCENE
NEG, CONFIRM = ActKind.NEG_FEEDBACK, ActKind.CONFIRM_SCENE


def answer(ctx: str, text: str) -> DialogAct | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    return c.contextualize(INTERP.interpret(tokenize(text)), text)


def test_informal_spellings_are_the_words_they_spell() -> None:
    assert tokenize("on top of eachother pls") == ["on", "top", "of", "each", "other", "please"]
    assert tokenize("ya, cuz it's ontop") == ["yeah", "because", "it", "is", "on", "top"]
    assert tokenize("it consists of two") == ["it", "contains", "two"]
    assert tokenize("it seems like two") == ["it", "is", "two"]
    # a bare "looks" is the grammar's own word ("looks good")
    assert tokenize("looks good") == ["looks", "good"]


@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("count2", "ya", CONFIRM),
        ("count2", "yea that's right", CONFIRM),
        ("check", "yah", CONFIRM),
        ("check", "everything seems fine", CONFIRM),
        ("check", "it looks right to me", CONFIRM),
        ("check", "yeah, appears fine", CONFIRM),
        ("rel_top", "nah, they're beside eachother", SPLIT),
        ("rel_top", "yep, stacked ontop of eachother", SPLIT),
    ],
)
def test_informal_yes_no_and_relations(ctx: str, text: str, kind: ActKind) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "color", "place", "relation"),
    [
        ("which", "right one plz", "green", "rightmost", None),
        ("which", "the left one thx", "green", "leftmost", None),
        ("which", "the left one, cuz it's two objects", "green", "leftmost", None),
        ("which", "the right one, since they are next to each other", "green", "rightmost", "N"),
        ("which", "the left one, where one sits on the other", "green", "leftmost", "T"),
        ("split_green", "no, the yellow one, cos one box sits on the other", "yellow", None, "T"),
        ("split_green", "no, the yellow one since it holds two boxes", "yellow", None, None),
    ],
)
def test_a_reason_after_the_object_named(
    ctx: str, text: str, color: str, place: str | None, relation: str | None
) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == SPLIT, act
    assert act.object is not None and act.object.color == color and act.object.place == place
    want = {"T": Relation.TOP_OF, "N": Relation.NEXT_TO, None: None}[relation]
    assert act.relation == want


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "color", "n"),
    [
        ("check", "the red one is wrong, it has three objects in it", "red", 3),
        ("count2", "no, the blue segment is wrong, it contains two boxes", "blue", 2),
        ("check", "the green one is wrong, there are two objects in it", "green", 2),
        ("count2", "No, the yellow segment consists of two objects", "yellow", 2),
        ("check", "the yellow one is made up of two boxes", "yellow", 2),
    ],
)
def test_the_segment_said_wrong_is_the_it_after(ctx: str, text: str, color: str, n: int) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == SPLIT, act
    assert act.object is not None and act.object.color == color and act.nobjects == n


@pytest.mark.parametrize(
    ("ctx", "text", "n"),
    [
        ("check", "no, it's four objects", 4),
        ("count2", "no, it's three objects", 3),
        ("check", "seems like three objects to me", 3),
        ("check", "no, it's one object", 1),
    ],
)
def test_it_is_the_scene_when_nothing_is_named(ctx: str, text: str, n: int) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == SCENE and act.nobjects == n, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "place"),
    [
        ("the right one - no, sorry, the left one", "leftmost"),
        ("the left one, no wait, the right one", "rightmost"),
        ("the left one no sorry the right one", "rightmost"),
        ("the one that's on the right", "rightmost"),
        ("the ones which are over on the left side", "leftmost"),
        ("the green one which is sitting on the right", "rightmost"),
    ],
)
def test_editing_runs_and_relative_clauses_of_place(text: str, place: str) -> None:
    act = answer("which", text)
    assert act is not None and act.kind == SPLIT, act
    assert act.object is not None and act.object.place == place


def test_a_place_beside_a_landmark_is_not_the_place() -> None:
    # "next to the left one" names the one beside it, which the robot cannot tell
    assert answer("which", "the one that is next to the left one") is None


def test_how_an_object_looks_is_left_out() -> None:
    words = tokenize("yes it is one object, it just has two colours")
    assert {words[k] for k in attribute_words(words)} == {"it", "just", "has", "two", "colours"}
    assert attribute_words(tokenize("it is two objects")) == frozenset()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("merge", "yes, it's one object with two different colours", MERGE),
        ("merge", "yes, one thing, it just has two colors", MERGE),
        ("merge", "no, it's two objects with different labels", NEG),
        ("merge", "not really, the red one has two colours", NEG),
        ("count2", "yes, two objects with different colours", CONFIRM),
        ("split_green", "no, it's one object with two colours", NEG),
    ],
)
def test_a_number_of_colours_counts_no_objects(ctx: str, text: str, kind: ActKind) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act


def test_two_boxes_of_two_colours_are_still_two_boxes() -> None:
    act = answer("split_green", "yes, it's two boxes of different colours")
    assert act is not None and act.kind == SPLIT and act.nobjects == 2


@pytest.mark.parametrize(
    "text",
    [
        "yes, the red part is the lid of it",
        "yes, the blue bit is the cap of the other one",
        "yes same object, the blue piece is the handle of it",
        "the blue is the lid of it",
    ],
)
def test_a_part_of_the_other_is_one_object(text: str) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == MERGE, act
    assert sorted(str(o.color) for o in act.objects) == ["blue", "red"]


@pytest.mark.slow
@pytest.mark.parametrize(
    "text",
    [
        "no, the blue one is the lid of the green one",
        "no, the blue part is not the lid of it",
        "the blue is the lid of the green one",
    ],
)
def test_a_part_of_another_segment_or_denied_never_merges(text: str) -> None:
    act = answer("merge", text)
    assert act is None or act.kind not in CHANGING, act


@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("split_green", "it seems okay"),
        ("split_green", "yes, it looks fine"),
        ("split_green", "it looks fine to me"),
        ("merge", "they look fine to me"),
    ],
)
def test_how_it_looks_is_no_consent_to_a_change(ctx: str, text: str) -> None:
    # said of "it" / "they": the segments as they are; with no subject ("looks good") the
    # proposal is assessed, a yes (test_answer_classes_8)
    act = answer(ctx, text)
    assert act is None or act.kind not in CHANGING, act


def test_a_proposal_that_sounds_good_is_a_yes() -> None:
    act = answer("split_green", "sounds good")
    assert act is not None and act.kind == SPLIT, act


@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("merge", "yes they're the same colour but two objects"),
        ("merge", "it's the same colour, but not the same object"),
        ("merge", "they have the same colour, but they are two things"),
        ("check", "the yellow one is fine, it's two boxes"),
        ("merge", "no, the red one is the lid of a different box"),
    ],
)
def test_the_same_colour_is_not_the_same_object(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in CHANGING, act
