"""Answers a blind tester found not understood or wrongly handled, round 12 (#33 items 2–4):
a count check asked for ever, which questions of more than two candidates and their answers,
stacking said as an answer, and a "no" that keeps what follows it."""

from __future__ import annotations

import pytest
from dialog_helpers import FakeOps, act_after, fake_segmentation, session_turns
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct
from dialog.runner import ScriptChannel, converse
from dialog.session import DialogSession
from perception.analysis import SceneAnalysis
from perception.attributes import distinguishing_refs


def _act(ctx: str, text: str) -> tuple[str, dict[str, object]] | None:
    return act_after(CONTEXTS[ctx], text)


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
    check = DialogAct(ActKind.CHECK_SCENE, nobjects=4)
    return session_turns(distinguishing_refs(BLUES), check, answers)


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


# ------------------------------------------------ a. stacking said as an answer


@pytest.mark.parametrize(
    "text",
    [
        "one is stacked on top of the other",
        "they're stacked",
        "one sits on the other",
        "one is behind the other",
        "the red one is sitting on the blue one",
        "the blue one sits on top of the red one",
        "the box is sitting on the can",
        "the cup is on top of the box",
        "no, the cup is on the box",
        "no, the red one is sitting on the blue one",
    ],
)
def test_a_placement_to_a_merge_question_is_a_no(text: str) -> None:
    assert _act("merge", text) == ("NegFeedback", {})


@pytest.mark.parametrize(
    "text",
    [
        # a yes and two objects placed: the robot asks again, it never merges
        "yes, one is on top of the other",
        "yes, they are stacked",
        "it's a box sitting on a can",
        # another pair placed: nothing said of the pair asked
        "the green one is on the yellow one",
    ],
)
def test_a_placement_that_contradicts_or_misses_the_merge_changes_nothing(text: str) -> None:
    assert _act("merge", text) is None


@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        # one segment placed on another is never a split of either
        ("split_green", "the yellow one is sitting on the green one"),
        ("count2", "the yellow one is sitting on the green one"),
        ("check", "the green one is stacked on the yellow one"),
    ],
)
def test_two_segments_placed_one_on_the_other_split_neither(ctx: str, text: str) -> None:
    assert _act(ctx, text) is None


@pytest.mark.parametrize(
    ("ctx", "text", "expected"),
    [
        ("count2", "there are three, the box is sitting on the can", ("AssertScene", 3)),
        ("count2", "no, three, the cup is on the box", ("AssertScene", 3)),
        ("split_green", "no, the cup is on the box", ("NegFeedback", None)),
        ("split_green", "no, the yellow one is sitting on the green one", ("NegFeedback", None)),
        ("rel_top", "the box is sitting on the can", ("AssertResegment", "TopOf")),
        ("rel_top", "yes, the cup is on the box", ("AssertResegment", "TopOf")),
        ("rel_top", "no, the cup is next to the box", ("AssertResegment", "NextTo")),
    ],
)
def test_stacking_with_object_words_in_other_answers(
    ctx: str, text: str, expected: tuple[str, object]
) -> None:
    got = _act(ctx, text)
    assert got is not None and got[0] == expected[0]
    said = got[1].get("nobjects") if expected[0] == "AssertScene" else got[1].get("relation")
    assert expected[1] is None or said == expected[1]


# ------------------------------------------ b. a "no" keeps the claim after it


@pytest.mark.parametrize(
    ("ctx", "text", "pair"),
    [
        ("merge", "no, the red and the yellow are one", ["red", "yellow"]),
        ("merge", "no, the blue one and the green one are the same object", ["blue", "green"]),
        ("check", "no, the green and the yellow are one object", ["green", "yellow"]),
        ("count2", "no, the green and the yellow one are one", ["green", "yellow"]),
    ],
)
def test_a_no_then_another_pair_merges_that_pair(ctx: str, text: str, pair: list[str]) -> None:
    got = _act(ctx, text)
    assert got is not None and got[0] == "AssertMerge"
    assert sorted(o["color"] for o in got[1]["objects"]) == sorted(pair)  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("ctx", "text", "colour"),
    [
        ("merge", "no, split the red one along the middle", "red"),
        ("merge", "no, cut the blue one in half", "blue"),
        ("count2", "no, split the yellow one down the middle", "yellow"),
        ("check", "no, divide the green one vertically", "green"),
        ("split_green", "no, split the yellow one through the middle", "yellow"),
    ],
)
def test_a_no_then_a_split_said_with_how_to_cut_splits_that_segment(
    ctx: str, text: str, colour: str
) -> None:
    assert _act(ctx, text) == ("AssertResegment", {"object": {"color": colour}, "nobjects": 2})


@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        # the no answers the proposal; how to cut "it" is no consent to it
        ("split_green", "no, split it along the middle"),
        ("split_green", "no, split it in half"),
        ("merge", "no, split it along the middle"),
        ("merge", "no, the red and the blue are one"),
    ],
)
def test_a_no_is_never_turned_into_consent(ctx: str, text: str) -> None:
    got = _act(ctx, text)
    assert got is None or got[0] == "NegFeedback"
