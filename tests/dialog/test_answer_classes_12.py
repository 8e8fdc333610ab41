"""Answers a blind tester found not understood or wrongly handled, round 12 (#33 items 2–4):
a count check asked for ever, which questions of more than two candidates and their answers,
stacking said as an answer, and a "no" that keeps what follows it."""

from __future__ import annotations

import pytest
from dialog_helpers import FakeOps, fake_segmentation
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct
from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.runner import ScriptChannel, converse
from dialog.session import DialogSession
from perception.analysis import SceneAnalysis
from perception.attributes import distinguishing_refs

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


# ------------------------------------------- e. every candidate named; c. answers by order

#: three blue segments in a row and a red one in front
BLUES = [
    (1, "blue", ["leftmost"], (-0.2, 0.0), 1e-3),
    (2, "blue", ["middle"], (0.0, 0.0), 1e-3),
    (3, "blue", ["rightmost"], (0.2, 0.0), 1e-3),
    (4, "red", ["front"], (0.0, -0.2), 1e-3),
]
ASK_BLUES = (
    "Which one do you mean, the leftmost blue segment, the middle blue segment or the "
    "rightmost blue segment?"
)


def _talk(answers: list[str]) -> list[tuple[list[str], list[DialogAct]]]:
    """(what the robot said, what went to the analysis) after each answer to "I think there
    are four objects." in :data:`BLUES`."""
    s = DialogSession()
    opening = [DialogAct(ActKind.SCENE, objects=distinguishing_refs(BLUES))]
    for u in s.from_analysis([*opening, DialogAct(ActKind.CHECK_SCENE, nobjects=4)]):
        s.delivered(u)
    out = []
    for a in answers:
        t = s.hear_text(a)
        for u in t.utterances:
            s.delivered(u)
        out.append(([u.text for u in t.utterances], t.to_analysis))
    return out


def _ids(acts: list[DialogAct]) -> list[tuple[str, list[int | None]]]:
    return [(a.kind.value, [o.id for o in (a.object, *a.objects) if o is not None]) for a in acts]


@pytest.mark.parametrize(
    "claim", ["the blue one is two objects", "split the blue one", "the blue segment is wrong"]
)
def test_a_which_question_names_every_segment_the_description_fits(claim: str) -> None:
    ((said, sent),) = _talk([claim])
    assert said == [ASK_BLUES] and sent == []


@pytest.mark.parametrize(
    ("answer", "sid"),
    [
        ("the second one", 2),
        ("the third one", 3),
        ("the last one", 3),
        ("the first", 1),
        ("the last", 3),
        ("the middle one", 2),
        ("the one on the right", 3),
        ("neither, the red one", 4),
    ],
)
def test_the_answer_to_a_which_question_of_three_by_order_or_place(answer: str, sid: int) -> None:
    _, (said, sent) = _talk(["the blue one is two objects", answer])
    assert _ids(sent) == [("AssertResegment", [sid])], said


@pytest.mark.parametrize(
    ("answer", "sid"), [("the second one", 2), ("the last one", 3), ("the left one", 1)]
)
def test_a_merge_with_three_segments_of_the_colour_named_lists_them_all(
    answer: str, sid: int
) -> None:
    (said, sent), (_, merged) = _talk(["the red one and the blue one are one object", answer])
    assert said == [ASK_BLUES] and sent == []
    assert _ids(merged) == [("AssertMerge", [4, sid])]


@pytest.mark.parametrize("answer", ["yes", "the blue one", "the fifth one"])
def test_an_answer_naming_none_of_the_three_changes_nothing(answer: str) -> None:
    _, (said, sent) = _talk(["the blue one is two objects", answer])
    assert sent == [] and said[-1] == ASK_BLUES


@pytest.mark.parametrize(
    ("text", "place"),
    [
        ("the second one", "rightmost"),
        ("the last one", "rightmost"),
        ("the last", "rightmost"),
        ("the first", "leftmost"),
        ("the former", "leftmost"),
        # another segment than the two listed, in their colour: resolved among all segments
        ("neither, the one in the middle", "middle"),
        ("no, the middle one", "middle"),
    ],
)
def test_which_answers_by_the_order_the_robot_listed(text: str, place: str) -> None:
    assert _act("which", text) == (
        "AssertResegment",
        {"object": {"color": "green", "place": place}, "nobjects": 2},
    )


@pytest.mark.parametrize("text", ["the third one", "the green one", "neither"])
def test_which_answers_that_name_no_one_segment_change_nothing(text: str) -> None:
    got = _act("which", text)
    assert got is None or got[0] == "NegFeedback"


@pytest.mark.parametrize("text", ["the last one", "the third one"])
def test_an_order_with_no_list_to_count_in_is_not_understood(text: str) -> None:
    assert _act("split_green", text) is None
