"""Answer classes written for issue 33's third round, each in several forms.

Slips of typing or recognition ("thre", "objcet"), hedges and open choices ("maybe three",
"three or four"), a yes beside a count that contradicts the robot's, a count equal to the
pair asked about after a "no", one segment named twice as a pair, and "no, it's wrong".
"""

from __future__ import annotations

import pytest
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct
from dialog.contextualizer import DECISIVE, Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.spelling import Speller

INTERP = Interpreter()


def answer(ctx: str, text: str) -> DialogAct | None:
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    return c.contextualize(INTERP.interpret(tokenize(text)), text)


def test_speller_corrects_one_slip_to_a_single_word() -> None:
    s = Speller(["three", "there", "object", "right", "green", "lower"], known=["the"])
    assert s.correct(["objcet", "rigth", "greeen", "gren"]) == ["object", "right", "green", "green"]
    assert s.candidates("thre") == {"three", "there"}  # two words a slip away: left to the parse
    assert s.correct(["tower", "the", "obj"]) == ["tower", "the", "obj"]  # substitution, short


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "kind", "n"),
    [
        ("count2", "there are thre objects", ActKind.ASSERT_SCENE, 3),
        ("count2", "no, there are tree objects", ActKind.ASSERT_SCENE, 3),
        ("merge", "yes, they are one objcet", ActKind.ASSERT_MERGE, None),
        ("split_green", "no, the yelow one", ActKind.ASSERT_RESEGMENT, None),
        ("split_green", "no, the yellow segmnet", ActKind.ASSERT_RESEGMENT, None),
    ],
)
def test_slips_are_read_as_the_word_meant(
    ctx: str, text: str, kind: ActKind, n: int | None
) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act
    if n is not None:
        assert act.nobjects == n
    if kind == ActKind.ASSERT_RESEGMENT:
        assert act.object is not None and act.object.color == "yellow"


def test_which_slip_reads_the_place() -> None:
    act = answer("which", "the rigth one")
    assert act is not None and act.object is not None and act.object.place == "rightmost"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("count2", "maybe three"),
        ("count2", "perhaps there are three objects"),
        ("count2", "three or four"),
        ("count2", "there are three or four objects"),
        ("merge", "yes, maybe"),
        ("merge", "perhaps they are one object"),
        ("split_green", "maybe the yellow one"),
        ("which", "the left or the right one"),
        ("rel_top", "possibly, one is on the other"),
    ],
)
def test_a_doubt_changes_nothing(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in DECISIVE, act


@pytest.mark.parametrize("text", ["yes, three", "yes, only three", "yeah, three objects"])
def test_yes_with_another_count_is_asked_again(text: str) -> None:
    assert answer("count2", text) is None


@pytest.mark.parametrize(
    "text", ["yes, two objects", "yes, only three objects", "yeah, exactly two", "yes, three"]
)
def test_yes_with_a_count_to_is_this_correct_confirms(text: str) -> None:
    act = answer("check", text)
    assert act is not None and act.kind == ActKind.CONFIRM_SCENE, act


@pytest.mark.parametrize(
    ("ctx", "text", "n"), [("count2", "it's three", 3), ("check", "it's four", 4)]
)
def test_a_copula_with_a_count_states_it(ctx: str, text: str, n: int) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == ActKind.ASSERT_SCENE and act.nobjects == n, act


@pytest.mark.parametrize("text", ["no. two objects", "no no, two objects", "nope, two things"])
def test_no_with_the_pairs_count_to_a_merge_is_a_no(text: str) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("merge", "the red and the red are one"),
        ("merge", "yes, the blue one and the blue one are the same object"),
        ("split_green", "the green and the green are the same object"),
    ],
)
def test_one_segment_named_twice_is_never_merged(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind != ActKind.ASSERT_MERGE, act


@pytest.mark.parametrize("text", ["no, it's wrong", "no, this is wrong", "no, that's wrong"])
def test_no_its_wrong_to_is_this_correct(text: str) -> None:
    act = answer("check", text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("merge", "yes, the red and the blew are one object", ActKind.ASSERT_MERGE),
        ("split_green", "no, the write one", ActKind.ASSERT_RESEGMENT),
        ("count2", "no, there are actually three", ActKind.ASSERT_SCENE),
        ("count2", "three actually", ActKind.ASSERT_SCENE),
        ("merge", "a single object", ActKind.ASSERT_MERGE),
        ("count2", "no, only a single object", ActKind.ASSERT_SCENE),
        ("split_green", "no, it is a single object", ActKind.NEG_FEEDBACK),
    ],
)
def test_homophones_actually_and_a_single(ctx: str, text: str, kind: ActKind) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act
    if kind == ActKind.ASSERT_MERGE:
        assert sorted(str(o.color) for o in act.objects) == ["blue", "red"]
    if kind == ActKind.ASSERT_SCENE:
        assert act.nobjects in (1, 3)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("which", "the left one isn't two objects"),
        ("which", "the right one is not two things"),
        ("split_green", "the yellow one is not a single object"),
        ("split_green", "the yellow one is separate"),
        ("count2", "the yellow one isn't two objects"),
    ],
)
def test_a_denial_said_of_an_object_splits_nothing(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in DECISIVE, act


@pytest.mark.parametrize(
    "text", ["the green one isn't two objects", "the green segment is not two things"]
)
def test_a_denial_of_the_segment_asked_about_is_a_no(text: str) -> None:
    act = answer("split_green", text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


@pytest.mark.parametrize(
    ("ctx", "text", "color"),
    [
        ("split_green", "the yellow segment, not the green one", "yellow"),
        ("split_green", "no, the yellow one isn't one object, it is two", "yellow"),
        ("which", "the right one, not the left", "green"),
    ],
)
def test_a_negated_reference_or_a_claim_after_the_denial_still_splits(
    ctx: str, text: str, color: str
) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.object is not None and act.object.color == color


@pytest.mark.parametrize("text", ["one object? no, two", "two", "two objects", "two things"])
def test_the_pairs_own_count_to_a_merge_is_a_no(text: str) -> None:
    act = answer("merge", text)
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act


@pytest.mark.parametrize("text", ["two plus one", "three minus one", "three or so objects"])
def test_a_count_beside_words_not_understood_is_asked_again(text: str) -> None:
    act = answer("count2", text)
    assert act is None or act.kind not in DECISIVE, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("count2", "the yellow one is two separate objects", ActKind.ASSERT_RESEGMENT),
        ("check", "no, the yellow one is two separate things", ActKind.ASSERT_RESEGMENT),
        ("count2", "nope, there are three separate objects", ActKind.ASSERT_SCENE),
        ("count2", "three different objects", ActKind.ASSERT_SCENE),
        ("merge", "no, they are two distinct objects", ActKind.NEG_FEEDBACK),
        ("merge", "they are separate", ActKind.NEG_FEEDBACK),
    ],
)
def test_distinctness_beside_a_count_only_counts(ctx: str, text: str, kind: ActKind) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act


@pytest.mark.slow
@pytest.mark.parametrize(
    ("ctx", "text", "kind"),
    [
        ("count2", "yes, thank you very much", ActKind.CONFIRM_SCENE),
        ("count2", "yes, a pair of objects", ActKind.CONFIRM_SCENE),
        ("rel_top", "yes, one box is balanced on the other", ActKind.ASSERT_RESEGMENT),
        ("rel_top", "no, they're adjacent to each other", ActKind.ASSERT_RESEGMENT),
        ("merge", "correct, they should be merged", ActKind.ASSERT_MERGE),
        ("merge", "yes, the two must be joined together", ActKind.ASSERT_MERGE),
    ],
)
def test_politeness_pairs_postures_and_passive_merges(ctx: str, text: str, kind: ActKind) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind, act


@pytest.mark.parametrize("text", ["no, there are a couple more", "a few more"])
def test_a_vague_amount_changes_no_count(text: str) -> None:
    act = answer("count2", text)
    assert act is None or act.kind not in DECISIVE, act


@pytest.mark.parametrize(
    ("text", "place"),
    [
        ("the first one", "leftmost"),
        ("the second one", "rightmost"),
        ("the latter", "rightmost"),
        ("um, the first green segment", "leftmost"),
    ],
)
def test_an_ordinal_answers_which_one_by_the_order_named(text: str, place: str) -> None:
    act = answer("which", text)
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT, act
    assert act.object is not None and act.object.place == place


@pytest.mark.parametrize(
    ("ctx", "text"),
    [("split_green", "no, the first one"), ("merge", "the first and the second are one object")],
)
def test_an_ordinal_with_nothing_listed_changes_nothing(ctx: str, text: str) -> None:
    act = answer(ctx, text)
    assert act is None or act.kind not in DECISIVE, act


@pytest.mark.parametrize(
    ("ctx", "text", "kind", "n"),
    [
        ("check", "it's wrong, there are four", ActKind.ASSERT_SCENE, 4),
        ("count2", "that is wrong, there are three objects", ActKind.ASSERT_SCENE, 3),
        ("check", "it's wrong", ActKind.NEG_FEEDBACK, None),
        ("check", "this is not right", ActKind.NEG_FEEDBACK, None),
    ],
)
def test_wrong_to_a_scene_check_is_a_no_or_the_count_said(
    ctx: str, text: str, kind: ActKind, n: int | None
) -> None:
    act = answer(ctx, text)
    assert act is not None and act.kind == kind and act.nobjects == n, act


@pytest.mark.parametrize(
    ("ctx", "text"),
    [
        ("merge", "yes, they are two objects"),
        ("merge", "yeah, those are two things"),
    ],
)
def test_a_yes_or_no_that_its_own_words_contradict_is_asked_again(ctx: str, text: str) -> None:
    assert answer(ctx, text) is None
