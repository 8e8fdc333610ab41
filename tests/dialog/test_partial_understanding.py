"""An answer only partly understood never changes the segmentation (issue 33).

Each class of language in several forms of our own (none taken from the blind sets): a
negation inside a "no" phrase scoping over what follows, a denial with a remainder no phrase
reads, reversing words left unparsed, an object said to be fine, a reference that does not
single out a candidate, relation synonyms, hedges and fillers, "one" as a pronoun after an
adjective, compounds with hyphens.
"""

from __future__ import annotations

import pytest
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.contextualizer import CHANGING, Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.session import DialogSession

INTERP = Interpreter()


def answer(ctx: str, text: str) -> DialogAct | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    return c.contextualize(INTERP.interpret(tokenize(text)), text)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("rel_top", "no, they're not stacked"),
        ("rel_top", "no, they are not on top of each other"),
        ("rel_top", "they aren't stacked, no"),
        ("rel_top", "no it is not on top"),
        ("merge", "um, no, they aren't the same object"),
        ("merge", "no, it is not one object"),
        ("merge", "no they are not part of one object"),
        ("split_green", "no, it is not two objects"),
    ],
)
def test_a_no_phrase_ending_in_not_negates_what_follows(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


def test_a_negated_relation_inside_a_no_phrase_is_corrected_by_the_next() -> None:
    act = answer("rel_top", "no, they're not stacked, they are side by side")
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert act.relation == Relation.NEXT_TO


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("merge", "no, the red one is a cup and the blue one is a box"),
        ("merge", "no, the blue is part of the yellow"),
        ("merge", "no, the blue one sits on the red one"),
        ("check", "yes, except the yellow one"),
        ("split_green", "no, the other one"),
        ("count2", "yes, two, but one of them is really two"),
        ("rel_top", "yes, the top one is smaller"),
        ("rel_top", "yes, the blue one is on the red one"),
        ("which", "the green one"),
        ("which", "the one in the middle"),
        ("which", "the bigger one"),
        ("split_green", "yes, but not the way you think"),
        ("merge", "yes, apart from the handle"),
    ],
)
def test_a_partly_understood_answer_changes_nothing(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in CHANGING, act


@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ("the green one is fine", ActKind.NEG_FEEDBACK),
        ("no, the green one looks okay", ActKind.NEG_FEEDBACK),
        ("leave the green one alone", ActKind.NEG_FEEDBACK),
        ("no, that one is fine", ActKind.NEG_FEEDBACK),
        ("no, the green one is correct, split the yellow one", ActKind.ASSERT_RESEGMENT),
    ],
)
def test_an_object_said_to_be_fine_is_not_split(text: str, kind: ActKind) -> None:
    act = answer("split_green", text)
    assert act is not None and act.kind == kind, act
    if kind == ActKind.ASSERT_RESEGMENT:
        assert act.object is not None and act.object.color == "yellow"


def test_an_object_said_to_be_fine_is_not_the_one_chosen() -> None:
    act = answer("which", "the right one, the left one is fine")
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert act.object is not None and act.object.place == "rightmost"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "relation"),
    [
        ("yes, one is sitting on the other", Relation.TOP_OF),
        ("yeah, one's resting on top of the other", Relation.TOP_OF),
        ("yes they're piled on each other", Relation.TOP_OF),
        ("the small one is on the big one", Relation.TOP_OF),
        ("yes, the little box sits on the large box", Relation.TOP_OF),
        ("no, they stand next to each other", Relation.NEXT_TO),
        ("no, they're standing side by side", Relation.NEXT_TO),
        ("no, one is leaning against the other", Relation.NEXT_TO),
        ("no, they just touch each other", Relation.NEXT_TO),
        ("no, the left one is next to the right one", Relation.NEXT_TO),
        ("no, one stands behind the other", Relation.IN_FRONT_OF),
        ("no, the front box is in front of the back box", Relation.IN_FRONT_OF),
    ],
)
def test_relation_synonyms(text: str, relation: Relation) -> None:
    act = answer("rel_top", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.relation == relation
    assert act.object is not None and act.object.id == 47


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("count2", "I think so", ActKind.CONFIRM_SCENE),
        ("check", "I guess so", ActKind.CONFIRM_SCENE),
        ("merge", "I'd say so", ActKind.ASSERT_MERGE),
        ("merge", "I don't think so", ActKind.NEG_FEEDBACK),
        ("split_green", "yes, it's kind of two objects", ActKind.ASSERT_RESEGMENT),
        ("check", "no, the yellow one is still two objects", ActKind.ASSERT_RESEGMENT),
        ("count2", "uh, three maybe", None),  # a hedged count: asked again
        ("rel_top", "um, well, no, they are beside each other", ActKind.ASSERT_RESEGMENT),
        ("merge", "no, definitely not one object", ActKind.NEG_FEEDBACK),
        ("count2", "maybe", None),
    ],
)
def test_hedges_and_fillers(ctx: str, text: str, kind: ActKind | None) -> None:
    act = answer(ctx, text)
    assert (act.kind if act is not None else None) == kind, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "place"),
    [
        ("right one", "rightmost"),
        ("left one, please", "leftmost"),
        ("the right-hand one", "rightmost"),
        ("the one on the left hand side", "leftmost"),
        ("the left one, split it in three", "leftmost"),
    ],
)
def test_one_after_a_place_word_is_a_pronoun(text: str, place: str) -> None:
    act = answer("which", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.object is not None and (act.object.color, act.object.place) == ("green", place)
    assert act.nobjects == (3 if "three" in text else 2)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("text", "pair"),
    [
        ("the blue and the red are the same object", ["blue", "red"]),
        ("the red segment and the blue segment belong together", ["blue", "red"]),
        ("yes, they are both parts of one box", ["blue", "red"]),
        ("no, the red one and the green one belong together", ["green", "red"]),
        ("no, the blue one and the green one are the same", ["blue", "green"]),
    ],
)
def test_coordinated_references_name_the_pair(text: str, pair: list[str]) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == ActKind.ASSERT_MERGE, act
    assert sorted(str(o.color) for o in act.objects) == pair


@pytest.mark.parametrize("text", ["no, it's one object", "it's just one box", "only one thing"])
def test_one_object_to_a_count_check_is_a_count(text: str) -> None:
    act = answer("count2", text)
    assert act is not None and (act.kind, act.nobjects) == (ActKind.ASSERT_SCENE, 1), act


def test_hyphenated_compounds_are_split_and_cut_off_words_dropped() -> None:
    assert tokenize("the right-hand one, side-by-side") == [
        "the",
        "right",
        "one",
        "side",
        "by",
        "side",
    ]
    assert tokenize("the yel- yellow one") == ["the", "yellow", "one"]


def test_a_partial_answer_makes_the_robot_ask_again() -> None:
    s = DialogSession()
    segs = [ObjectRef(id=1, color="red"), ObjectRef(id=2, color="blue")]
    for u in s.from_analysis(
        [
            DialogAct(ActKind.SCENE, objects=segs),
            DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=1), ObjectRef(id=2)]),
        ]
    ):
        s.delivered(u)
    t = s.hear_text("yes, apart from the handle")
    assert not t.to_analysis
    assert [u.text for u in t.utterances] == [
        "Sorry, I did not understand.",
        "Are the red segment and the blue segment one object?",
    ]


@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("merge", "of course not"),
        ("merge", "absolutely not"),
        ("split_green", "certainly not"),
        ("count2", "definitely not"),
    ],
)
def test_a_yes_word_negated_is_a_no(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


@pytest.mark.parametrize("text", ["two is wrong", "two is not right", "two? no"])
def test_the_robots_count_denied_is_a_no(text: str) -> None:
    act = answer("count2", text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


@pytest.mark.slow
@pytest.mark.parametrize(
    "text", ["no, split the yellow one instead", "split the yellow one instead of the green one"]
)
def test_instead(text: str) -> None:
    act = answer("split_green", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.object is not None and act.object.color == "yellow"
