"""Answer classes a blind tester found in issue 33's sixth round, each in several forms
written for the test: a yes that restates the count confirms (never a new split), relative
quantities ("one more than that") are computed from the robot's count or not understood,
never read as the bare number.
"""

from __future__ import annotations

import pytest
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct
from dialog.contextualizer import CHANGING, Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter

INTERP = Interpreter()
SCENE, CONFIRM = ActKind.ASSERT_SCENE, ActKind.CONFIRM_SCENE


def answer(ctx: str, text: str) -> DialogAct | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    return c.contextualize(INTERP.interpret(tokenize(text)), text)


@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("check", "yes that is three objects"),
        ("check", "yes it is three objects"),
        ("check", "yeah, this is four things"),
        ("check", "yes, they are three objects"),
        ("count2", "yes that is two objects"),
        ("count2", "yep it's two things"),
    ],
)
def test_a_yes_restating_the_count_confirms(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == CONFIRM, act


@pytest.mark.parametrize(
    "text", ["yes that is three objects", "yes, it is four things", "yeah three"]
)
def test_a_yes_with_another_count_never_changes_the_scene(text: str) -> None:
    act = answer("count2", text)  # "I think there are two objects."
    assert act is None or act.kind not in CHANGING, act


@pytest.mark.parametrize(
    ("text", "total"),
    [
        ("one more than that", 3),
        ("two more than you said", 4),
        ("there are one more than you think", 3),
        ("one less than that", 1),
        ("one fewer than you counted", 1),
        ("one more", 3),
    ],
)
def test_a_relative_quantity_is_computed_from_the_robots_count(text: str, total: int) -> None:
    act = answer("count2", text)  # "I think there are two objects."
    assert act is not None and act.kind == SCENE and act.nobjects == total, act


@pytest.mark.parametrize(
    "text", ["one more than that", "two fewer than that", "one more, I think", "two more"]
)
def test_a_relative_quantity_with_no_count_said_is_never_the_bare_number(text: str) -> None:
    act = answer("check", text)  # "Is this correct?": no count to add to
    assert act is None or act.kind not in CHANGING, act


@pytest.mark.parametrize(
    "text",
    ["that looks right to me", "yes that looks correct", "that seems right", "looks good"],
)
def test_an_assessment_answers_a_relation_question_as_a_yes(text: str) -> None:
    act = answer("rel_top", text)  # "Are the objects on top of each other?"
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.relation is not None and act.relation.value == "TopOf"


@pytest.mark.parametrize("ctx", ["check", "count2"])
@pytest.mark.parametrize("text", ["that looks right to me", "that seems right"])
def test_an_assessment_confirms_a_scene_check(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == CONFIRM, act


def test_no_and_an_assessment_is_no_to_a_relation_question() -> None:
    act = answer("rel_top", "no that does not look right")
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


@pytest.mark.parametrize(
    "text",
    [
        "they are not one object but the yellow and the green are",
        "they are not the same object but the yellow and the green are one object",
        "they are separate but the yellow and the green are the same object",
    ],
)
def test_a_denial_ends_at_but_and_the_pair_after_it_is_kept(text: str) -> None:
    act = answer("merge", text)  # "Are the red segment and the blue segment one object?"
    assert act is not None and act.kind == ActKind.ASSERT_MERGE, act
    assert {o.color for o in act.objects} == {"yellow", "green"}, act


@pytest.mark.parametrize(
    "text", ["they are not one object", "they are not one object but they are touching"]
)
def test_a_denial_with_no_pair_after_but_is_a_no(text: str) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act
