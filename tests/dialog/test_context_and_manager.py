"""Contextualizer (ellipsis, anaphora, barge-in) and action manager (referring, disambiguation)."""

from __future__ import annotations

import pytest

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.action_manager import ActionManager
from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.session import DialogSession
from dialog.vocalizer import Vocalizer

A = "anaphora"
I = Interpreter()


def _ctx(c: Contextualizer, text: str) -> DialogAct | None:
    return c.contextualize(I.interpret(tokenize(text)), text)


def _said(c: Contextualizer, act: DialogAct, delivered: int | None = None) -> None:
    u = Vocalizer().say(act)
    c.robot_said(act, len(u.words), len(u.words) if delivered is None else delivered, u.content_end)


SPLIT_GREEN = DialogAct(
    ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3, color="green"), nobjects=2
)


def test_ellipsis_keeps_the_robot_acts_arguments() -> None:
    c = Contextualizer()
    _said(c, SPLIT_GREEN)
    act = _ctx(c, "the yellow one!")
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert act.object == ObjectRef(color="yellow") and act.nobjects == 2
    _said(
        c,
        DialogAct(
            ActKind.REQUEST_RESEGMENT,
            object=ObjectRef(id=5, ref=A),
            nobjects=2,
            relation=Relation.TOP_OF,
        ),
    )
    act = _ctx(c, "no, next to each other")
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT
    assert act.relation == Relation.NEXT_TO and act.object is not None and act.object.id == 5


def test_anaphora_refers_to_what_was_just_mentioned() -> None:
    c = Contextualizer()
    _said(c, DialogAct(ActKind.CHECK_SCENE, nobjects=2))
    _ctx(c, "the red one should be split")
    act = _ctx(c, "split it into three")  # "it" = the red one the person just named
    assert act is not None and act.object is not None
    assert (act.object.color, act.object.ref, act.nobjects) == ("red", A, 3)
    _said(c, SPLIT_GREEN)
    for text in ("they are next to each other", "those are side by side"):
        act = _ctx(c, text)
        assert act is not None and act.object is not None and act.object.id == 3, text


def test_yes_no_are_feedback_on_the_last_robot_act() -> None:
    c = Contextualizer()
    _said(c, DialogAct(ActKind.CHECK_SCENE))
    assert _ctx(c, "yes").kind == ActKind.CONFIRM_SCENE  # type: ignore[union-attr]
    _said(c, SPLIT_GREEN)
    act = _ctx(c, "yeah")
    assert act is not None and act.kind == ActKind.ASSERT_RESEGMENT and act.object.id == 3  # type: ignore[union-attr]
    assert _ctx(c, "no").kind == ActKind.NEG_FEEDBACK  # type: ignore[union-attr]


def test_barge_in_before_the_content_is_not_a_yes_to_it() -> None:
    c = Contextualizer()
    _said(c, SPLIT_GREEN, delivered=3)  # "so should I" … cut off
    act = _ctx(c, "yes")
    assert act is not None and act.kind == ActKind.POS_FEEDBACK
    c2 = Contextualizer()
    _said(c2, SPLIT_GREEN, delivered=100)
    assert _ctx(c2, "yes").kind == ActKind.ASSERT_RESEGMENT  # type: ignore[union-attr]


def _manager(segments: list[ObjectRef]) -> ActionManager:
    am = ActionManager()
    am.from_analysis([DialogAct(ActKind.SCENE, objects=segments)])
    return am


def test_referring_expressions_colour_place_anaphora() -> None:
    am = _manager(
        [
            ObjectRef(id=1, color="green", place="leftmost"),
            ObjectRef(id=2, color="green", place="rightmost"),
            ObjectRef(id=3, color="red", place="middle"),
        ]
    )
    v = Vocalizer()
    said = am.from_analysis(
        [DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3), nobjects=2)]
    )
    assert v.say(said[0]).text == "So, should I split the red segment?"
    said = am.from_analysis(
        [
            DialogAct(
                ActKind.REQUEST_RESEGMENT,
                object=ObjectRef(id=3),
                nobjects=2,
                relation=Relation.NEXT_TO,
            )
        ]
    )
    assert said[0].object is not None and said[0].object.ref == A  # just mentioned
    assert v.say(said[0]).text == "Are the objects next to each other?"
    said = am.from_analysis(
        [DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2)]
    )
    assert v.say(said[0]).text == "So, should I split the leftmost green segment?"
    said = am.from_analysis(
        [DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=1), ObjectRef(id=2)])]
    )
    assert v.say(said[0]).text == (
        "Are the leftmost green segment and the rightmost green segment one object?"
    )


@pytest.mark.slow
def test_disambiguation_when_two_segments_share_a_colour() -> None:
    s = DialogSession()
    segs = [
        ObjectRef(id=1, color="green", place="leftmost"),
        ObjectRef(id=2, color="green", place="rightmost"),
        ObjectRef(id=3, color="red", place="middle"),
    ]
    for u in s.from_analysis(
        [
            DialogAct(ActKind.SCENE, objects=segs),
            DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3), nobjects=2),
        ]
    ):
        s.delivered(u)
    t = s.hear_text("no, the green one")
    assert not t.to_analysis
    assert [u.text for u in t.utterances] == [
        "Which one do you mean, the leftmost green segment or the rightmost green segment?"
    ]
    for u in t.utterances:
        s.delivered(u)
    t = s.hear_text("the one on the right")
    assert len(t.to_analysis) == 1
    out = t.to_analysis[0]
    assert out.kind == ActKind.ASSERT_RESEGMENT and out.object == ObjectRef(id=2)
    assert out.nobjects == 2


def test_not_understood_reprompts_then_gives_up() -> None:
    s = DialogSession()
    for u in s.from_analysis(
        [
            DialogAct(ActKind.SCENE, objects=[ObjectRef(id=1, color="red")]),
            DialogAct(ActKind.CHECK_SCENE, nobjects=1),
        ]
    ):
        s.delivered(u)
    t = s.hear_text("purple monkey dishwasher flies")  # mostly unknown words
    assert t.user is None
    t = s.hear_text("blah blah")
    assert t.user is None and not t.gave_up
    assert t.utterances[0].text.startswith("Sorry, I did not understand.")
    assert t.utterances[1].text == "I think there is one object."
    t = s.hear_text("zzz")
    assert t.gave_up
    assert t.to_analysis[0].kind == ActKind.CONFIRM_SCENE
    assert [e.act for e in s.log if e.speaker == "user"][-1] == "NotUnderstood"


@pytest.mark.slow
def test_merge_two_segments_named_by_their_shared_colour() -> None:
    s = DialogSession()
    segs = [
        ObjectRef(id=1, color="brown"),
        ObjectRef(id=4, color="yellow"),
        ObjectRef(id=5, color="yellow"),
    ]
    for u in s.from_analysis(
        [
            DialogAct(ActKind.SCENE, objects=segs),
            DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=1), ObjectRef(id=4)]),
        ]
    ):
        s.delivered(u)
    t = s.hear_text("no, merge the two yellow ones")
    assert t.to_analysis[0].kind == ActKind.ASSERT_MERGE
    assert [o.id for o in t.to_analysis[0].objects] == [4, 5]
    # no blue: a question, not the words sent on (the analysis would merge the pair it
    # asked about when it cannot resolve them)
    t = s.hear_text("merge the brown one and the blue one")
    assert not t.to_analysis
    # the two yellow ones (no place to tell them apart) are too many to list
    assert t.utterances[0].text == "I don't see the blue segment — which one do you mean?"


def test_a_description_that_fits_no_segment_is_answered_and_the_question_repeated() -> None:
    s = DialogSession()
    segs = [ObjectRef(id=1, color="red", place="leftmost"), ObjectRef(id=2, color="blue")]
    for u in s.from_analysis(
        [
            DialogAct(ActKind.SCENE, objects=segs),
            DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2),
        ]
    ):
        s.delivered(u)
    t = s.hear_text("no, the green one")
    assert not t.to_analysis and not t.gave_up
    assert [u.text for u in t.utterances] == [
        "I don't see the green segment — do you mean the blue segment?"
    ]
    for u in t.utterances:
        s.delivered(u)
    t = s.hear_text("the blue one")  # a description that fits goes on, as an id
    assert t.to_analysis[0].kind == ActKind.ASSERT_RESEGMENT
    assert t.to_analysis[0].object == ObjectRef(id=2)


def test_repeated_unseen_descriptions_end_in_a_give_up() -> None:
    s = DialogSession()
    for u in s.from_analysis(
        [
            DialogAct(ActKind.SCENE, objects=[ObjectRef(id=1, color="red")]),
            DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2),
        ]
    ):
        s.delivered(u)
    gave_up = [
        s.hear_text(text).gave_up for text in ("the green one", "the purple one", "the pink one")
    ]
    assert gave_up == [False, False, True]


def _session(segs: list[ObjectRef], question: DialogAct) -> DialogSession:
    s = DialogSession()
    for u in s.from_analysis([DialogAct(ActKind.SCENE, objects=segs), question]):
        s.delivered(u)
    return s


def _hear(s: DialogSession, text: str) -> tuple[list[str], list[DialogAct]]:
    t = s.hear_text(text)
    for u in t.utterances:
        s.delivered(u)
    return [u.text for u in t.utterances], t.to_analysis


GREEN_L = ObjectRef(id=32, color="green", place="leftmost")
YELLOW_R = ObjectRef(id=47, color="yellow", place="rightmost")
ASK_32 = DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=32), nobjects=2)


def test_an_unseen_colour_is_a_question_about_the_segment_it_may_mean() -> None:
    s = _session([GREEN_L, YELLOW_R], ASK_32)
    said, sent = _hear(s, "no, the purple one")
    assert said == ["I don't see the purple segment — do you mean the yellow segment?"]
    assert not sent
    said, sent = _hear(s, "yes")
    assert [(a.kind, a.object) for a in sent] == [(ActKind.ASSERT_RESEGMENT, ObjectRef(id=47))]


def test_a_no_to_the_clarifying_question_can_name_the_segment_meant() -> None:
    s = _session([GREEN_L, YELLOW_R], ASK_32)
    _hear(s, "the purple one")
    _, sent = _hear(s, "no, the left one")
    assert [(a.kind, a.object) for a in sent] == [(ActKind.ASSERT_RESEGMENT, ObjectRef(id=32))]
    s = _session([GREEN_L, YELLOW_R], ASK_32)
    _hear(s, "the purple one")
    _, sent = _hear(s, "no")
    assert [a.kind for a in sent] == [ActKind.NEG_FEEDBACK]


@pytest.mark.slow
def test_an_unseen_colour_with_a_place_asks_about_the_segment_there() -> None:
    b1 = ObjectRef(id=1, color="blue", place="leftmost")
    b2 = ObjectRef(id=2, color="blue", place="rightmost")
    red = ObjectRef(id=3, color="red", place="middle")
    ask = DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3), nobjects=2)
    s = _session([b1, b2, red], ask)
    said, _ = _hear(s, "no, the purple one on the right")
    assert said == [
        "I don't see the rightmost purple segment — do you mean the rightmost blue segment?"
    ]
    s = _session([b1, b2, red], ask)
    said, _ = _hear(s, "no, the purple one")  # two it may mean: which one
    assert said == [
        "Sorry, I do not see the purple segment.",
        "Which one do you mean, the leftmost blue segment or the rightmost blue segment?",
    ]
    said, sent = _hear(s, "the left one")
    assert [(a.kind, a.object) for a in sent] == [(ActKind.ASSERT_RESEGMENT, ObjectRef(id=1))]


def test_an_ambiguous_reference_is_a_which_question() -> None:
    b1 = ObjectRef(id=1, color="blue", place="leftmost")
    b2 = ObjectRef(id=2, color="blue", place="rightmost")
    red = ObjectRef(id=3, color="red", place="middle")
    s = _session([b1, b2, red], DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3)))
    said, sent = _hear(s, "no, the blue one")
    assert said == [
        "Which one do you mean, the leftmost blue segment or the rightmost blue segment?"
    ]
    assert not sent


@pytest.mark.slow
def test_an_unseen_colour_in_a_merge_answer_repeats_the_merge_question() -> None:
    red = ObjectRef(id=1, color="red", place="leftmost")
    blue = ObjectRef(id=2, color="blue", place="rightmost")
    ask = DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=1), ObjectRef(id=2)])
    s = _session([red, blue], ask)
    said, sent = _hear(s, "no, the red and the purple are one object")
    assert said == [
        "Sorry, I do not see the purple segment.",
        "Are the red segment and the blue segment one object?",
    ]
    assert not sent


def test_a_merge_of_segments_the_words_do_not_single_out_is_never_guessed() -> None:
    # "that blue one and that blue one" among three blue segments: which two is not known
    am = ActionManager()
    blue = [ObjectRef(id=i, color="blue") for i in (1, 2, 3)]
    am.from_analysis([DialogAct(ActKind.SCENE, objects=blue)])
    asked = am.from_analysis(
        [DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=1), ObjectRef(id=2)])]
    )
    for a in asked:
        am.delivered(a, True)
    said = DialogAct(
        ActKind.ASSERT_MERGE, objects=[ObjectRef(color="blue"), ObjectRef(color="blue")]
    )
    got = am.from_user(said)
    assert not got.to_analysis  # nothing merged on a guess
    assert [a.kind for a in got.to_say][:1] == [ActKind.NEG_FEEDBACK]
