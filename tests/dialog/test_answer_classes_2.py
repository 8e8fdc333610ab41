"""More kinds of answer issue 33's second blind set found misread, each in several forms.

Requests framed by a modal ("you should split …"), a "not" negating the words before it,
idioms of agreement and of not knowing, how an object looks, answers to "which one …?" that
name no candidate, rows and stacks, a pair said to be several objects, a count inside a
segment, and "the other one, the X".
"""

from __future__ import annotations

import pytest
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct
from dialog.contextualizer import CHANGING, Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter

INTERP = Interpreter()


def answer(ctx: str, text: str) -> DialogAct | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    return c.contextualize(INTERP.interpret(tokenize(text)), text)


def kind(ctx: str, text: str) -> ActKind | None:
    act = answer(ctx, text)
    return act.kind if act is not None else None


@pytest.mark.slow
@pytest.mark.parametrize("ctx", ["split_green", "count2", "check"])
@pytest.mark.parametrize(
    "text",
    [
        "you should split the blue one",
        "you need to split the blue one",
        "you have to divide the blue segment",
        "could you please split the blue one",
        "go ahead and split the blue one",
        "I want you to cut the blue one",
        "no, you'd better split the blue one",
    ],
)
def test_a_modal_frame_asks_for_the_action(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.object is not None and act.object.color == "blue"


@pytest.mark.parametrize(
    "text",
    [
        "you don't need to split it",
        "you shouldn't split it",
        "no need to split it",
        "you should not divide it",
        "I would not split it",
    ],
)
def test_a_negated_modal_frame_refuses(text: str) -> None:
    assert kind("split_green", text) == ActKind.NEG_FEEDBACK


@pytest.mark.slow
@pytest.mark.parametrize("ctx", ["check", "count2"])
@pytest.mark.parametrize(
    "text",
    ["that's not right", "it isn't correct", "this is not fine", "it's not ok", "it is not good"],
)
def test_not_after_it_is_negates_the_answer(ctx: str, text: str) -> None:
    assert kind(ctx, text) == ActKind.NEG_FEEDBACK


@pytest.mark.parametrize("text", ["mm-hmm", "Mmhmm.", "m-hm", "mhm, yes"])
def test_the_murmured_yes(text: str) -> None:
    assert kind("check", text) == ActKind.CONFIRM_SCENE


def test_a_hesitation_is_not_a_yes() -> None:
    assert kind("check", "hmm") is None
    assert kind("check", "hmm, mm") is None


@pytest.mark.slow
@pytest.mark.parametrize("ctx", ["check", "count2"])
@pytest.mark.parametrize(
    "text",
    [
        "you got it",
        "spot on",
        "that sounds good",
        "everything looks fine",
        "that's the correct count",
        "yes, it is the right answer",
        "it looks right to me",
        "yes, it seems fine",
    ],
)
def test_idioms_of_agreement_confirm(ctx: str, text: str) -> None:
    assert kind(ctx, text) == ActKind.CONFIRM_SCENE


@pytest.mark.parametrize(
    "text",
    [
        "the green one looks fine",
        "it seems okay",
        "the green segment looks right",
        "it looks good",
        "yes, it looks alright",
    ],
)
def test_how_the_asked_object_looks_is_never_a_split_of_it(text: str) -> None:
    act = answer("split_green", text)
    assert act is None or act.kind == ActKind.NEG_FEEDBACK, act


def test_another_object_said_to_look_fine_is_no_confirmation() -> None:
    assert kind("check", "the blue one looks fine") is None


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("almost", ActKind.NEG_FEEDBACK),
        ("nearly right", ActKind.NEG_FEEDBACK),
        ("not exactly", ActKind.NEG_FEEDBACK),
        ("partly correct", ActKind.NEG_FEEDBACK),
        ("nearly, but the blue one is two objects", ActKind.ASSERT_RESEGMENT),
    ],
)
def test_almost_right_is_not_right(text: str, want: ActKind) -> None:
    assert kind("check", text) == want


@pytest.mark.slow
@pytest.mark.parametrize("ctx", ["count2", "check", "split_green", "rel_top", "merge", "which"])
@pytest.mark.parametrize(
    "text",
    [
        "no clue",
        "beats me",
        "hard to tell",
        "hmm, difficult to say",
        "can you check it?",
        "take a closer look",
        "I don't really know, you figure it out",
        "who knows",
    ],
)
def test_not_knowing_hands_the_question_back(ctx: str, text: str) -> None:
    assert kind(ctx, text) == ActKind.EXPLORE


@pytest.mark.parametrize("text", ["yes", "two", "yes, two objects", "stacked", "sure, do it"])
def test_an_answer_to_which_that_names_no_candidate_changes_nothing(text: str) -> None:
    act = answer("which", text)
    assert act is None or act.kind not in CHANGING, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "place"),
    [
        ("right side", "rightmost"),
        ("the left side", "leftmost"),
        ("the one over on the left", "leftmost"),
        ("on the right", "rightmost"),
        ("the one way over on the right side", "rightmost"),
        ("it's the one out on the left", "leftmost"),
    ],
)
def test_an_answer_to_which_by_side(text: str, place: str) -> None:
    act = answer("which", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.object is not None and act.object.place == place
    assert act.object.color == "green"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "relation", "n"),
    [
        ("no, they're in a row", "NextTo", 2),
        ("no, lined up next to each other", "NextTo", 2),
        ("no, they are lined up one in front of the other", "InFrontOf", 2),
        ("yes, a stack of two", "TopOf", 2),
        ("yes, it's a pile of three", "TopOf", 3),
        ("one atop the other", "TopOf", 2),
    ],
)
def test_rows_and_stacks(text: str, relation: str, n: int) -> None:
    act = answer("rel_top", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.relation is not None and act.relation.value == relation
    assert act.nobjects == n


def test_yes_with_the_asked_segment_named_by_its_colour() -> None:
    act = answer("rel_top", "yes, the blue boxes are stacked")
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert act.object is not None and act.object.color == "blue"
    assert answer("rel_top", "yes, the blue boxes") is None  # no relation: which one is meant


@pytest.mark.parametrize(
    "text",
    [
        "those are two things",
        "no, they're two objects",
        "they are two boxes that touch",
        "no, these are two objects, side by side",
    ],
)
def test_the_pair_asked_about_said_to_be_two_objects_is_a_no(text: str) -> None:
    assert kind("merge", text) == ActKind.NEG_FEEDBACK


def test_a_count_of_the_scene_to_a_merge_question_stays_a_count() -> None:
    act = answer("merge", "no, there are three objects")
    assert act is not None and act.kind == ActKind.ASSERT_SCENE and act.nobjects == 3


@pytest.mark.parametrize(
    "text",
    [
        "yes, the red and the blue together form one object",
        "yes, it's all one object",
        "they make one thing",
        "red and blue make a single object",
    ],
)
def test_a_pair_that_makes_one_object_is_a_merge(text: str) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == ActKind.ASSERT_MERGE, act
    assert sorted(str(o.color) for o in act.objects) == ["blue", "red"]


@pytest.mark.parametrize(
    ("ctx", "text", "color", "n"),
    [
        ("count2", "no, there are two boxes in the blue one", "blue", 2),
        ("check", "there are three objects inside the blue segment", "blue", 3),
        ("split_green", "yes, there are three things in the green one", "green", 3),
    ],
)
def test_a_count_inside_a_segment_splits_it(ctx: str, text: str, color: str, n: int) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.object is not None and act.object.color == color and act.nobjects == n


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "color", "place"),
    [
        ("no, the other one, the blue", "blue", None),
        ("the other segment — the yellow one", "yellow", None),
        ("no no, the other one, the left one", None, "leftmost"),
    ],
)
def test_the_other_one_named_after_it(text: str, color: str | None, place: str | None) -> None:
    act = answer("split_green", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.object is not None and (act.object.color, act.object.place) == (color, place)


@pytest.mark.parametrize("text", ["the other one", "no, the other one"])
def test_the_other_one_alone_names_nothing(text: str) -> None:
    act = answer("split_green", text)
    assert act is None or act.kind not in CHANGING, act


@pytest.mark.parametrize(
    ("text", "n"),
    [
        ("no, you missed one", 3),
        ("there's one more", 3),
        ("you are missing one object", 3),
        ("one is missing", 3),
        ("two more", 4),
        ("one too many", 1),
        ("no, one fewer", 1),
        ("there are three, you missed one", 3),
    ],
)
def test_a_count_told_from_the_robots(text: str, n: int) -> None:
    act = answer("count2", text)
    assert act is not None and act.kind == ActKind.ASSERT_SCENE and act.nobjects == n, act


@pytest.mark.parametrize("ctx", ["check", "merge", "split_green"])
def test_a_count_told_from_none_is_not_understood(ctx: str) -> None:
    assert answer(ctx, "you missed one") is None
    assert answer("count2", "four, you missed one") is None


@pytest.mark.slow
@pytest.mark.parametrize("ctx", ["split_green", "rel_top", "merge", "check"])
@pytest.mark.parametrize(
    "text", ["it's whole", "they're stuck together", "it is glued", "they are wobbly"]
)
def test_it_is_before_a_word_not_understood_is_no_yes(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in CHANGING, act


@pytest.mark.slow
@pytest.mark.parametrize("ctx", ["split_green", "rel_top", "merge"])
def test_a_plain_it_is_is_still_a_yes(ctx: str) -> None:
    for text in ("it is", "yes it is", "yes, they are", "it is, thanks"):
        act = answer(ctx, text)
        assert act is not None and act.kind in CHANGING, (text, act)


@pytest.mark.slow
@pytest.mark.parametrize("ctx", ["split_green", "rel_top", "merge", "check"])
@pytest.mark.parametrize("text", ["yes and no", "yes... no", "yeah, nope"])
def test_a_yes_and_a_no_is_not_known(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in CHANGING, act


def test_a_corrected_yes_and_no_is_the_correction() -> None:
    act = answer("rel_top", "yes, no, I mean yes")
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert kind("rel_top", "yes, no, wait, no") == ActKind.NEG_FEEDBACK


@pytest.mark.slow
@pytest.mark.parametrize("ctx", ["which", "split_green", "check"])
@pytest.mark.parametrize(
    "text",
    [
        "the one next to the red",
        "the one behind the blue one",
        "yes, the segment beside the red one",
        "the one that is closest to the red",
    ],
)
def test_a_segment_told_by_another_is_not_the_other(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in CHANGING, act


def test_the_one_on_a_side_is_still_a_place() -> None:
    act = answer("which", "the one on the left side")
    assert act is not None and act.object is not None and act.object.place == "leftmost"


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("nah, the green's fine", ActKind.NEG_FEEDBACK),
        ("the yellow's two objects", ActKind.ASSERT_RESEGMENT),
        ("the left one's wrong", ActKind.ASSERT_RESEGMENT),
    ],
)
def test_s_after_a_word_is_is(text: str, want: ActKind) -> None:
    assert kind("split_green", text) == want


@pytest.mark.parametrize(
    "text", ["there's nothing wrong", "nothing is wrong", "no mistakes", "none are wrong", "agreed"]
)
def test_nothing_wrong_is_a_yes(text: str) -> None:
    assert kind("check", text) == ActKind.CONFIRM_SCENE


@pytest.mark.parametrize(
    "text", ["nothing is wrong with the green one", "there's nothing wrong with it"]
)
def test_nothing_wrong_with_the_asked_segment_is_a_no(text: str) -> None:
    assert kind("split_green", text) == ActKind.NEG_FEEDBACK
