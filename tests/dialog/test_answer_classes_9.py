"""Answer classes of issue 33 found on a probe written for h-dialog11 (not a blind line),
each in several forms: a degree word after "not" ("not exactly, there are four") is the
denial and the count after it stands; "just the one" is the number one; a restrictive
adverb after the count ("one object only"); "right" after an editing term that follows a
place is the place; a named pair that "should be merged" or is said "with" the other; "both
of them"; a total said after a relative count the robot never stated; "no, it's not" before a
clause or a pair of its own negates neither; "the other two" counts nothing; "one" before the
noun it counts; a pair that "belongs with" / "is attached to" the other; "one is behind";
"wouldn't" / "won't" as "would not" / "will not". And a colour the robot does not see, with
three or more segments it may mean, is a which question (item 3), not a refusal; "the other
one" to a split question is the segment besides the one asked about (a which question among
several); a negated count after a claim contrasts with it ("one object, not two"), and "N of
them are …" after a count is a part of the scene, not its count.
"""

from __future__ import annotations

import pytest
from blind_paraphrases import (
    CONFIRM,
    FRONT,
    LEFT,
    NEG,
    NEXT,
    RIGHT,
    YELLOW,
    Meant,
    merge,
    reseg,
    scene,
)
from blind_scoring import matches
from dialog_helpers import session_turns
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.session import DialogSession
from perception.attributes import distinguishing_refs

INTERP = Interpreter()


def answer(ctx: str, text: str) -> DialogAct | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    return c.contextualize(INTERP.interpret(tokenize(text)), text)


def _check(ctx: str, text: str, meant: Meant) -> None:
    got = answer(ctx, text)
    assert matches(ctx, meant, got), (text, got)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("count2", "not exactly, there are four", scene(4)),
        ("check", "not entirely, I count three", scene(3)),
        ("count2", "not exactly, three objects", scene(3)),
        ("count2", "not completely, there are five", scene(5)),
        ("check", "not quite, there's one more, three altogether", scene(3)),
        # the denial alone, or of the robot's own count, is still a no
        ("count2", "not exactly two", NEG),
        ("check", "not entirely", NEG),
        ("count2", "not totally right", NEG),
    ],
)
def test_a_degree_word_after_not_is_the_denial_and_the_count_after_it_stands(
    ctx: str, text: str, meant: Meant
) -> None:
    _check(ctx, text, meant)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("count2", "just the one", scene(1)),
        ("count2", "there's only the one object", scene(1)),
        ("check", "no, just the one", scene(1)),
        ("merge", "only the one object", merge()),
        # with a place after it "the one" is still the pronoun
        ("which", "just the one on the left", LEFT),
        ("split_green", "only the one on the right", reseg(None, "rightmost")),
    ],
)
def test_just_the_one_is_the_number_one(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("count2", "two only", CONFIRM),
        ("merge", "one object only", merge()),
        ("count2", "three objects only", scene(3)),
        ("count2", "two, exactly", CONFIRM),
        # "it is N things" said of the scene with the robot's own count: said back
        ("count2", "it's just two things", CONFIRM),
        ("count2", "it is only two objects", CONFIRM),
        ("count2", "it's three things", scene(3)),
    ],
)
def test_a_restrictive_adverb_after_the_count(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("which", "left, sorry, right", RIGHT),
        ("which", "the left one, no, right", RIGHT),
        ("which", "left, I mean right", RIGHT),
        ("split_green", "the one on the left, sorry, right", reseg(None, "rightmost")),
        # a "right" before the place is the yes it was
        ("which", "right, the left one", LEFT),
    ],
)
def test_right_after_an_editing_term_corrects_the_place(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("check", "green and yellow should be merged", merge("green", "yellow")),
        ("check", "the green one and the yellow one need to be joined", merge("green", "yellow")),
        ("check", "no, the green and the yellow have to be combined", merge("green", "yellow")),
        ("merge", "no, red and yellow should be merged", merge("red", "yellow")),
        ("merge", "they must be merged", merge()),
        ("merge", "they should not be merged", NEG),
        ("merge", "they don't have to be merged", NEG),
    ],
)
def test_a_named_pair_that_should_be_merged(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("merge", "no, merge the red one with the yellow one", merge("red", "yellow")),
        ("merge", "no, the red one with the green one", merge("red", "green")),
        ("merge", "join the blue with the yellow", merge("blue", "yellow")),
        ("check", "combine the green one with the yellow one", merge("green", "yellow")),
    ],
)
def test_a_pair_said_with_with(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)


@pytest.mark.parametrize("text", ["merge them with the green one", "merge it with the green one"])
def test_a_pronoun_with_another_segment_is_no_pair_of_two(text: str) -> None:
    """ "them with the green one" means all three: never the focus (whichever segment an
    earlier question was about) merged with the green one."""
    got = answer("merge", text)
    assert got is None or all(o.ref is None for o in got.objects), got
    assert got is None or "green" not in {o.color for o in got.objects}, got


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("count2", "yes, both of them", CONFIRM),
        ("merge", "yes, both of them are one object", merge()),
        ("merge", "no, both of them are separate", NEG),
        ("merge", "both of those are the same thing", merge()),
    ],
)
def test_both_of_them_is_the_pair(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)


def test_a_total_after_a_relative_count_the_robot_never_stated() -> None:
    _check("check", "no, one more, so four in total", scene(4))
    # with no total, "one more" than a count never said is not understood
    assert answer("check", "one more") is None


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("rel_top", "no, they're not, they're side by side", NEXT),
        ("rel_top", "no, it is not, they are next to each other", NEXT),
        ("check", "no, it isn't, there are three", scene(3)),
        ("merge", "no it is not, the red and the green are", merge("red", "green")),
        ("merge", "they're not one object, the blue and the yellow are", merge("blue", "yellow")),
        ("merge", "they are separate, red and green belong together", merge("red", "green")),
        # a predicate negated in place is still a no
        ("rel_top", "no they are not stacked", NEG),
        ("merge", "no they are not one object", NEG),
        ("merge", "no it is not, it is two objects", NEG),
        # the pair asked about named again after the denial: still a no
        ("merge", "they are separate, the red and the blue are", NEG),
    ],
)
def test_a_denial_does_not_scope_over_a_clause_of_its_own(
    ctx: str, text: str, meant: Meant
) -> None:
    _check(ctx, text, meant)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("count2", "three, one is behind the other two", scene(3)),
        ("count2", "four: one is on top of the other three", scene(4)),
        ("merge", "red and blue: one object", merge()),
        ("merge", "the red and the blue, one thing", merge()),
    ],
)
def test_one_and_numbers_that_count_nothing(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("merge", "no, it's not, the red one belongs with the green one", merge("red", "green")),
        ("merge", "the red one is attached to the blue one", merge()),
        ("check", "the green one goes with the yellow one", merge("green", "yellow")),
        ("check", "no, the yellow and the green are one", merge("yellow", "green")),
        # "no" to the pair asked, said to belong together: a no and a yes, never a merge
        ("merge", "no, the red one belongs with the blue one", NEG),
    ],
)
def test_one_of_a_pair_said_to_belong_with_the_other(ctx: str, text: str, meant: Meant) -> None:
    got = answer(ctx, text)
    if meant == NEG:
        assert got is None or got.kind.value == "NegFeedback", got
    else:
        assert matches(ctx, meant, got), (text, got)


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        ("rel_top", "no, one is behind", FRONT),
        ("rel_top", "no, one is further back", FRONT),
        ("split_green", "I wouldn't split it", NEG),
        ("split_green", "you won't need to split it", NEG),
        ("split_green", "no, there's no need", NEG),
        ("merge", "I wouldn't say they're one object", NEG),
        ("split_green", "I wouldn't split the green one, split the yellow one", YELLOW),
    ],
)
def test_bare_behind_and_negated_modals(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)


# ------------------------------------------------- an unseen colour among three or more segments

#: three segments, three colours, left to right (x right, metres)
THREE = [
    (1, "yellow", ["leftmost"], (-0.20, 0.0), 1e-3),
    (2, "red", ["middle"], (0.0, 0.0), 1e-3),
    (3, "orange", ["rightmost"], (0.20, 0.0), 1e-3),
]


def _turns(question: DialogAct, answers: list[str]) -> list[tuple[list[str], list[DialogAct]]]:
    """(what the robot said, what went to the analysis) after each answer."""
    return session_turns(distinguishing_refs(THREE), question, answers)


# every segment it may be is named (#33, round 12 e: the robot listed none of three)
ASK_THREE = "Which one do you mean, the yellow segment, the red segment or the orange segment?"


def test_an_unseen_colour_with_three_segments_it_may_mean_is_a_which_question() -> None:
    count = DialogAct(ActKind.CHECK_SCENE, nobjects=3)
    (said, sent), (again, none), (_, split) = _turns(
        count, ["the purple one is two objects", "yes", "the one on the left"]
    )
    assert said == ["Sorry, I do not see the purple segment.", ASK_THREE] and sent == []
    assert none == [] and again[-1] == ASK_THREE  # a yes names no segment: asked again
    assert [(a.kind, a.object.id if a.object else None) for a in split] == [
        (ActKind.ASSERT_RESEGMENT, 1)
    ]


@pytest.mark.parametrize(
    ("answer", "sid", "relation"),
    [
        ("the orange one, they are stacked", 3, Relation.TOP_OF),
        ("I meant the red one", 2, None),
        ("the one in the middle", 2, None),
    ],
)
def test_the_answer_to_which_one_of_an_unseen_colour_is_split(
    answer: str, sid: int, relation: Relation | None
) -> None:
    (said, _), (_, sent) = _turns(
        DialogAct(ActKind.CHECK_SCENE), ["the blue one should be split", answer]
    )
    assert said == ["Sorry, I do not see the blue segment.", ASK_THREE]
    assert len(sent) == 1 and sent[0].kind == ActKind.ASSERT_RESEGMENT
    assert sent[0].object is not None and sent[0].object.id == sid
    assert sent[0].relation == relation


def test_the_unseen_colour_said_again_changes_nothing() -> None:
    (_, _), (said, sent) = _turns(
        DialogAct(ActKind.CHECK_SCENE), ["the blue one should be split", "the blue one"]
    )
    assert sent == [] and said[-1] == ASK_THREE


def test_two_segments_it_may_mean_are_still_listed() -> None:
    refs = distinguishing_refs(THREE)
    split = DialogAct(ActKind.REQUEST_RESEGMENT, object=refs[0], nobjects=2)
    ((said, sent),) = _turns(split, ["no, the purple one"])
    assert sent == [] and said == [
        "Sorry, I do not see the purple segment.",
        "Which one do you mean, the red segment or the orange segment?",
    ]


# ------------------------------------------------------------------------ "the other one"

TWO = [
    (1, "green", ["leftmost"], (-0.20, 0.0), 1e-3),
    (2, "yellow", ["rightmost"], (0.20, 0.0), 1e-3),
]


def _talk(scene: list, question: DialogAct, answers: list[str]) -> list[tuple[list[str], list]]:
    s = DialogSession()
    for u in s.from_analysis(
        [DialogAct(ActKind.SCENE, objects=distinguishing_refs(scene)), question]
    ):
        s.delivered(u)
    out = []
    for a in answers:
        t = s.hear_text(a)
        for u in t.utterances:
            s.delivered(u)
        out.append(([u.text for u in t.utterances], t.to_analysis))
    return out


def _split_of(sent: list) -> tuple[int | None, Relation | None]:
    assert len(sent) == 1 and sent[0].kind == ActKind.ASSERT_RESEGMENT, sent
    return sent[0].object.id, sent[0].relation


@pytest.mark.parametrize(
    ("answer", "relation"),
    [
        ("no, the other one", None),
        ("not this one, the other one", None),
        ("the other one, one is on the other", Relation.TOP_OF),
        ("no, the other segment is two objects", None),
    ],
)
def test_the_other_one_is_the_segment_besides_the_one_asked_about(
    answer: str, relation: Relation | None
) -> None:
    split = DialogAct(ActKind.REQUEST_RESEGMENT, object=distinguishing_refs(TWO)[0], nobjects=2)
    ((_, sent),) = _talk(TWO, split, [answer])
    assert _split_of(sent) == (2, relation)


def test_the_other_one_among_several_is_a_which_question() -> None:
    split = DialogAct(ActKind.REQUEST_RESEGMENT, object=distinguishing_refs(THREE)[2], nobjects=2)
    (said, sent), (_, split_sent) = _talk(THREE, split, ["no, the other one", "the red one"])
    assert sent == [] and said == ["Which one do you mean, the yellow segment or the red segment?"]
    assert _split_of(split_sent) == (2, None)


@pytest.mark.parametrize(
    "question",
    [
        DialogAct(ActKind.CHECK_SCENE, nobjects=2),
        DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=1), ObjectRef(id=2)]),
    ],
    ids=["count", "merge"],
)
def test_the_other_one_after_another_question_changes_nothing(question: DialogAct) -> None:
    ((_, sent),) = _talk(TWO, question, ["the other one is two objects"])
    assert all(a.kind not in (ActKind.ASSERT_RESEGMENT, ActKind.ASSERT_MERGE) for a in sent)


def test_the_other_one_with_no_segments_told_is_not_understood() -> None:
    assert answer("split_green", "no, the other one") is None
    assert answer("split_green", "the other one is two objects") is None


@pytest.mark.parametrize(
    "text", ["no, the red one and the left one", "no, the one on the right and the red one"]
)
def test_a_pair_with_a_place_only_reference_is_read_not_raised(text: str) -> None:
    """A merge pair with a reference that has no colour used to raise TypeError (sorting
    None beside a colour name) when the answer began with "no"."""
    got = answer("merge", text)
    assert got is not None and got.kind.value == "AssertMerge"
    assert sorted(str(o.color) for o in got.objects) == ["None", "red"]


@pytest.mark.parametrize(
    ("ctx", "text", "meant"),
    [
        # a negated count right after a claim contrasts with it: the claim stands
        ("merge", "one, not two", merge()),
        ("merge", "they're one object, not two", merge()),
        ("merge", "it is a single object, not two", merge()),
        ("merge", "they are two objects, not one", NEG),
        ("merge", "separate, not one", NEG),
        ("count2", "two objects, not three", CONFIRM),
        ("count2", "no, one, not two", scene(1)),
        ("rel_top", "next to each other, not on top", NEXT),
        # "N of them are …" after the count counts some of them, not the scene
        ("count2", "no, four, two of them are stacked", scene(4)),
        ("count2", "three, two of those are next to each other", scene(3)),
        ("count2", "there are three of them", scene(3)),
    ],
)
def test_a_contrast_after_a_claim_and_a_partitive_count(ctx: str, text: str, meant: Meant) -> None:
    _check(ctx, text, meant)
