"""A "no" with a relation, said to a split proposal, denies the split (#33, a blind tester's
class: nine answers of this kind split a segment the person had said no to)."""

from __future__ import annotations

import pytest
from dialog_helpers import act_after
from dialog_paraphrases import CONTEXTS


def _act(ctx: str, text: str) -> tuple[str, dict[str, object]] | None:
    return act_after(CONTEXTS[ctx], text)


@pytest.mark.parametrize(
    "text",
    [
        "no, stacked: one sits on top of the other",
        "no, one is on top of the other",
        "no, they are next to each other",
        "no, one is behind the other",
        "nah, side by side",
        "no, they are stacked",
        "no, the blue one is in front of it",
        "no, it's on top of the blue one",
        "no, that one is fine, it's next to the blue one",
    ],
)
def test_a_no_with_a_relation_to_a_split_proposal_is_a_no(text: str) -> None:
    assert _act("split_green", text) == ("NegFeedback", {})


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        # no "no": the relation says how the two objects in it lie
        (
            "yes, they are next to each other",
            {"object": {"id": 32, "color": "green"}, "nobjects": 2, "relation": "NextTo"},
        ),
        (
            "one is on top of the other",
            {"object": {"id": 32, "color": "green"}, "nobjects": 2, "relation": "TopOf"},
        ),
        # a no that corrects which segment, then the relation of its two objects
        (
            "no, the yellow one, they are next to each other",
            {"object": {"color": "yellow"}, "nobjects": 2, "relation": "NextTo"},
        ),
        (
            "no, the yellow one is two objects, one is on top of the other",
            {"object": {"color": "yellow"}, "nobjects": 2, "relation": "TopOf"},
        ),
        # a count said of it: the person says what the split is
        (
            "no, it's three objects next to each other",
            {
                "object": {"id": 32, "color": "green", "ref": "anaphora"},
                "nobjects": 3,
                "relation": "NextTo",
            },
        ),
    ],
)
def test_a_relation_with_a_yes_a_correction_or_a_count_still_splits(
    text: str, expected: dict[str, object]
) -> None:
    assert _act("split_green", text) == ("AssertResegment", expected)


@pytest.mark.parametrize(
    ("text", "relation"),
    [("no, next to each other", "NextTo"), ("no, one is behind the other", "InFrontOf")],
)
def test_to_a_relation_question_a_no_with_another_relation_is_that_relation(
    text: str, relation: str
) -> None:
    got = _act("rel_top", text)
    assert got is not None and got[0] == "AssertResegment" and got[1]["relation"] == relation


@pytest.mark.parametrize("ctx", ["check", "count2"])
@pytest.mark.parametrize(
    "text",
    [
        "yes, the blue one is in front of it",
        "right, the blue one is in front",
        "yes, the red one is next to it",
        "yes, the green one sits on top of it",
    ],
)
def test_a_yes_with_a_relation_to_a_scene_check_confirms(ctx: str, text: str) -> None:
    # a blind tester's "yes, the blue one is in front of it" split the blue segment (3 times)
    assert _act(ctx, text) == ("ConfirmScene", {})


@pytest.mark.parametrize(
    "text",
    [
        "yes, the blue one is two objects, one in front of the other",
        "the blue one is in front of it",
    ],
)
def test_a_split_said_with_a_relation_to_a_scene_check_stays_a_split(text: str) -> None:
    got = _act("check", text)
    assert got is not None and got[0] == "AssertResegment"
