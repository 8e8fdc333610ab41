"""Answer classes of issue 33's fourth round, each in several forms written for the test.

A correlative "one … another / the other" (two parts, never the number one), "the wrong
one" (a no, and the segment meant may follow), "why don't you …" (a suggestion, not a
negation), handing the choice back ("you choose", "either one"), enumerations and totals as
counts ("one green and one yellow", "…, so three"), a count said to be beside the robot's
("more than that"), a part told by the other ("a box with another on top"), "each is its own
object", a bare "right" to a which-question, "that one on the left", "X should be two
objects", and "X is wrong" as "X needs splitting" after every one of the six questions.
"""

from __future__ import annotations

import pytest
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct, Relation
from dialog.contextualizer import DECISIVE, Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter, correlative_ones

INTERP = Interpreter()
SPLIT, MERGE, SCENE = ActKind.ASSERT_RESEGMENT, ActKind.ASSERT_MERGE, ActKind.ASSERT_SCENE
NEG, CONFIRM, EXPLORE = ActKind.NEG_FEEDBACK, ActKind.CONFIRM_SCENE, ActKind.EXPLORE


def answer(ctx: str, text: str) -> DialogAct | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    return c.contextualize(INTERP.interpret(tokenize(text)), text)


def test_correlative_one_is_found_only_with_its_partner() -> None:
    assert correlative_ones(tokenize("one box sitting on another")) == {0}
    assert correlative_ones(tokenize("it is one on top of the other")) == {2}
    assert correlative_ones(tokenize("it is one object")) == set()
    # too far from its partner, or another "one" first: each starts its own phrase
    assert correlative_ones(tokenize("one segment is right and the yellow is the other")) == set()
    assert correlative_ones(tokenize("one and one more than the other")) == {2}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "color"),
    [
        ("rel_top", "yes, it's one box on another box", None),
        ("rel_top", "one box is stacked on another", None),
        ("rel_top", "there is one box resting on another one", None),
        ("rel_top", "yes, one sits on top of the other", None),
        ("split_green", "yes, it's one box on another", "green"),
        ("count2", "no, the yellow thing is one box sitting on another", "yellow"),
        ("check", "the yellow one is one block on top of another", "yellow"),
    ],
)
def test_one_on_another_is_two_parts_stacked(ctx: str, text: str, color: str | None) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == SPLIT, act
    assert act.nobjects == 2 and act.relation == Relation.TOP_OF
    assert act.object is not None
    if color is None:
        assert act.object.id == CONTEXTS[ctx].object.id  # type: ignore[union-attr]
    else:
        assert act.object.color == color


@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("split_green", "it is one object", NEG),
        ("merge", "yes, they are one object", MERGE),
        ("merge", "they are one thing", MERGE),
        ("count2", "no, there is one object", SCENE),
    ],
)
def test_one_without_a_partner_still_counts(ctx: str, text: str, kind: ActKind) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act


@pytest.mark.parametrize(
    ("text", "kind", "color"),
    [
        ("wrong one, the yellow", SPLIT, "yellow"),
        ("wrong one, it's the yellow", SPLIT, "yellow"),
        ("you picked the wrong segment, split the yellow one", SPLIT, "yellow"),
        ("that's the wrong one", NEG, None),
        ("wrong segment", NEG, None),
    ],
)
def test_the_wrong_one_is_a_no_and_names_the_one_meant(
    text: str, kind: ActKind, color: str | None
) -> None:
    act = answer("split_green", text)
    assert act is not None and act.kind == kind, act
    if color is not None:
        assert act.object is not None and act.object.color == color and act.nobjects == 2


@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("split_green", "why don't you split it", SPLIT),
        ("split_green", "why not split it", SPLIT),
        ("check", "why don't you push it", EXPLORE),
        ("count2", "why don't you look more closely", EXPLORE),
        ("split_green", "don't split it", NEG),
        ("merge", "don't merge them", NEG),
    ],
)
def test_why_dont_you_suggests(ctx: str, text: str, kind: ActKind) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act


@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("which", "you choose"),
        ("which", "either one"),
        ("which", "either, you pick"),
        ("check", "look more carefully"),
        ("check", "you should figure that out yourself"),
        ("count2", "you decide"),
    ],
)
def test_handing_the_choice_back_is_explore(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == EXPLORE, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "kind", "n"),
    [
        ("that's right, one green and one yellow", CONFIRM, None),
        ("yes, a red one and a blue one", CONFIRM, None),
        ("no, a green one, a yellow one and a red one", SCENE, 3),
        ("no, there are two objects stacked on the right, so three", SCENE, 3),
        ("that makes four", SCENE, 4),
        ("no, three in total", SCENE, 3),
        ("there are more than that, there are four", SCENE, 4),
        ("no, there are fewer than that", NEG, None),
    ],
)
def test_enumerations_totals_and_comparisons_count(text: str, kind: ActKind, n: int | None) -> None:
    act = answer("count2", text)
    assert act is not None and act.kind == kind, act
    if n is not None:
        assert act.nobjects == n


@pytest.mark.parametrize(
    ("ctx", "text", "relation"),
    [
        ("check", "no, the yellow one is a box with another box sitting on it", Relation.TOP_OF),
        ("check", "the yellow one is actually a box with a smaller box on top", Relation.TOP_OF),
        ("count2", "the yellow one is a box with another one next to it", Relation.NEXT_TO),
    ],
)
def test_a_part_told_by_the_other(ctx: str, text: str, relation: Relation) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == SPLIT, act
    assert act.object is not None and act.object.color == "yellow"
    assert act.relation == relation and act.nobjects == 2


@pytest.mark.slow
@pytest.mark.parametrize(
    "text",
    ["no, each is its own object", "each one is its own thing", "they are their own objects"],
)
def test_each_its_own_object_is_no_merge(text: str) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == NEG, act


@pytest.mark.parametrize(
    ("text", "place"),
    [
        ("right", "rightmost"),
        ("the right", "rightmost"),
        ("right, the left one", "leftmost"),
        ("that one on the left", "leftmost"),
        ("this one on the right", "rightmost"),
        ("the other one, on the right", "rightmost"),
    ],
)
def test_which_question_answered_by_a_place(text: str, place: str) -> None:
    act = answer("which", text)
    assert act is not None and act.kind == SPLIT, act
    assert act.object is not None and act.object.place == place


def test_a_bare_right_is_still_a_yes_elsewhere() -> None:
    act = answer("check", "right")
    assert act is not None and act.kind == CONFIRM
    assert answer("which", "yes") is None  # a yes does not choose between two


@pytest.mark.parametrize(
    ("text", "color", "n"),
    [
        ("it's wrong, the yellow one should be two objects", "yellow", 2),
        ("the green segment must be three objects", "green", 3),
        ("the yellow one needs to be two things", "yellow", 2),
    ],
)
def test_should_be_n_objects_is_a_split(text: str, color: str, n: int) -> None:
    act = answer("check", text)
    assert act is not None and act.kind == SPLIT, act
    assert act.object is not None and act.object.color == color and act.nobjects == n


def test_a_time_adverbial_leaves_the_yes() -> None:
    for text in ("yeah you got it right this time", "you got it right", "got it right this time"):
        act = answer("check", text)
        assert act is not None and act.kind == CONFIRM, text


# "X is wrong" / "the X segment is not right": X needs splitting after every question. The
# segment named per context: one the robot asked about, and one it did not.
_WRONG_FORMS = (
    "the {x} one is wrong",
    "the {x} segment is not right",
    "the {x} segment is wrong",
    "no, the {x} one is wrong",
    "I think the {x} one is wrong",
)
_NAMED = {
    "count2": ["yellow", "green"],
    "check": ["yellow", "green"],
    "split_green": ["green", "yellow"],
    "rel_top": ["yellow", "green"],
    "merge": ["red", "blue", "yellow"],
    "which": ["left", "right"],
}


@pytest.mark.slow
@pytest.mark.parametrize("ctx", sorted(_NAMED))
@pytest.mark.parametrize("form", _WRONG_FORMS)
def test_x_is_wrong_means_x_needs_splitting_in_every_context(ctx: str, form: str) -> None:
    for x in _NAMED[ctx]:
        text = form.format(x=x)
        act = answer(ctx, text)
        if ctx == "split_green" and x == "green" and text.startswith("no"):
            # "no" to "should I split the green one?" and "the green one is wrong": the two
            # contradict each other, the robot asks again
            assert act is None, act
            continue
        assert act is not None and act.kind == SPLIT, (text, act)
        assert act.object is not None and act.nobjects == 2
        if ctx == "which":
            assert act.object.place == f"{x}most" and act.object.color == "green", text
        else:
            assert act.object.color == x, (text, act.object)


# ---- changes to the segmentation only on what the person positively said


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("split_green", "i'm not sure it is two objects"),
        ("merge", "I'm not sure they are one object"),
        ("count2", "no idea, there are three"),
        ("check", "sort of right"),
        ("check", "kind of correct"),
        ("count2", "roughly three"),
    ],
)
def test_not_knowing_and_hedges_beside_a_claim_change_nothing(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in DECISIVE, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("which", "the left one, no wait, not that one", NEG),
        ("split_green", "the yellow one, not that one", NEG),
        ("split_green", "the green one, not the yellow one", SPLIT),
        ("split_green", "yes, the green one, not the yellow", SPLIT),
        ("which", "the left one, not the right one", SPLIT),
    ],
)
def test_a_negated_reference_takes_back_or_contrasts(ctx: str, text: str, kind: ActKind) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act
    if kind == SPLIT:
        assert act.object is not None
        assert act.object.color == "green"
        assert ctx != "which" or act.object.place == "leftmost"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ("the red and the blue", None),
        ("red and blue are two", NEG),
        ("the red and the blue are two", NEG),
        ("the red and the blue are one", MERGE),
        ("yes, the red and the blue", MERGE),
        ("the red and the blue, yes", MERGE),
    ],
)
def test_the_pair_asked_about_is_merged_only_when_said_to_be_one(
    text: str, kind: ActKind | None
) -> None:
    act = answer("merge", text)
    assert (act.kind if act is not None else None) == kind, act


@pytest.mark.parametrize(("ctx", "text"), [("split_green", "stop"), ("which", "rigth")])
def test_a_slip_alone_changes_nothing(ctx: str, text: str) -> None:
    assert answer(ctx, text) is None


@pytest.mark.slow
def test_a_slip_with_words_around_it_is_read() -> None:
    act = answer("split_green", "the yelow one")
    assert act is not None and act.object is not None and act.object.color == "yellow"
    act = answer("count2", "there are thre objects")
    assert act is not None and act.nobjects == 3


def test_a_single_one_is_one_object() -> None:
    act = answer("split_green", "a single one")
    assert act is not None and act.kind == NEG
