"""Classes two new people found typing their own answers (#33, blind rounds 633 / 733): a
number said with "missing", "extra", "too few / many" is told from the robot's count (never
a count of its own), and "one of them is two objects" is one segment holding two.
"""

from __future__ import annotations

import numpy as np
import pytest
from dialog_helpers import FakeOps, fake_segmentation

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.session import DialogSession
from perception.analysis import SceneAnalysis
from perception.attributes import distinguishing_refs
from perception.types import Segmentation

#: a learn23-like table (x right, y away, metres): three segments, three colours
THREE = [
    (1, "yellow", ["leftmost"], (-0.20, 0.0), 1e-3),
    (2, "red", ["middle"], (0.0, 0.0), 1e-3),
    (3, "orange", ["rightmost"], (0.20, 0.0), 1e-3),
]


def _session(scene: list, question: DialogAct) -> DialogSession:
    s = DialogSession()
    for u in s.from_analysis(
        [DialogAct(ActKind.SCENE, objects=distinguishing_refs(scene)), question]
    ):
        s.delivered(u)
    return s


def _act(s: DialogSession, text: str) -> DialogAct | None:
    t = s.hear_text(text)
    for u in t.utterances:
        s.delivered(u)
    return t.user


def _count(act: DialogAct | None) -> int | None:
    assert act is not None and act.kind == ActKind.ASSERT_SCENE, act
    return act.nobjects


# ---------------------------------------------------------------- 1 told from the robot's count


@pytest.mark.parametrize(
    ("text", "total"),
    [
        ("no, there's still one missing", 4),
        ("one missing", 4),
        ("there is one object missing", 4),
        ("one is still missing", 4),
        ("two are missing", 5),
        ("one too few", 4),
        ("you missed one", 4),
        ("there's one more", 4),
        ("one extra", 2),
        ("you have one extra segment", 2),
        ("one too many", 2),
        ("you counted two too many", 1),
    ],
)
def test_a_number_told_from_the_stated_count_is_never_a_count_of_its_own(
    text: str, total: int
) -> None:
    s = _session(THREE, DialogAct(ActKind.CHECK_SCENE, nobjects=3))
    assert _count(_act(s, text)) == total


@pytest.mark.parametrize(
    ("text", "total"),
    [("no, there's still one missing", 4), ("one too many", 2), ("one missing", 4)],
)
def test_is_this_correct_is_told_from_the_count_shown(text: str, total: int) -> None:
    # "Is this correct?" says no count: the one shown (the analysis's check) is the base
    s = _session(THREE, DialogAct(ActKind.CHECK_SCENE, nobjects=3))
    s.manager.claimed_count = 3  # the person said three before: the robot asks without it
    for u in s.from_analysis([DialogAct(ActKind.CHECK_SCENE, nobjects=3)]):
        assert u.text == "Is this correct?"
        s.delivered(u)
    assert _count(_act(s, text)) == total


def test_with_no_count_known_a_relative_number_is_not_a_count() -> None:
    s = DialogSession()  # no scene shown, a split question: nothing to count from
    q = DialogAct(ActKind.REQUEST_RESEGMENT, object=None, nobjects=2)
    for u in s.from_analysis([q]):
        s.delivered(u)
    for text in ("one missing", "one too many", "one extra"):
        act = _act(s, text)
        assert act is None or act.kind != ActKind.ASSERT_SCENE, (text, act)


@pytest.mark.parametrize(
    ("text", "total"),
    [
        ("no, one of them is two boxes", 4),
        ("one of them is two objects", 4),
        ("one of those is actually three things", 5),
        ("no, one of these is two boxes", 4),
        ("one segment is two objects", 4),
    ],
)
def test_one_of_them_holding_two_adds_to_the_stated_count(text: str, total: int) -> None:
    s = _session(THREE, DialogAct(ActKind.CHECK_SCENE, nobjects=3))
    assert _count(_act(s, text)) == total


def test_one_of_them_at_a_split_question_is_asked_again() -> None:
    # which segment "one of them" is, is not known at a question about one segment
    s = _session(THREE, DialogAct(ActKind.REQUEST_RESEGMENT, object=None, nobjects=2))
    assert _act(s, "one of them is two objects") is None


def test_a_plain_count_and_a_pronoun_one_are_unchanged() -> None:
    s = _session(THREE, DialogAct(ActKind.CHECK_SCENE, nobjects=3))
    assert _count(_act(s, "four")) == 4
    s = _session(THREE, DialogAct(ActKind.CHECK_SCENE, nobjects=3))
    act = _act(s, "nothing is missing")
    assert act is not None and act.kind == ActKind.CONFIRM_SCENE, act


# ---------------------------------------------------------------- 2 a colour the robot does not see

#: a learn30-like table: two yellow segments at the sides, a grey one between them
YGY = [
    (1, "yellow", ["leftmost"], (-0.20, 0.0), 1e-3),
    (2, "grey", ["middle"], (0.0, 0.0), 1e-3),
    (3, "yellow", ["rightmost"], (0.20, 0.0), 1e-3),
]
#: a learn36-like table: two white segments told apart by front / back
FIVE = [
    (1, "red", ["leftmost"], (-0.25, 0.0), 1e-3),
    (2, "white", ["back"], (-0.17, 0.30), 1e-3),
    (3, "grey", ["middle"], (-0.15, 0.20), 1e-3),
    (4, "white", ["front"], (0.03, -0.05), 1e-3),
    (5, "yellow", [], (0.05, 0.05), 1e-3),
]


def _split(sid: int) -> DialogAct:
    return DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=sid), nobjects=2)


def _merge(a: int, b: int) -> DialogAct:
    return DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=a), ObjectRef(id=b)])


def _turn(s: DialogSession, text: str) -> tuple[list[str], list[DialogAct]]:
    t = s.hear_text(text)
    for u in t.utterances:
        s.delivered(u)
    return [u.text for u in t.utterances], t.to_analysis


def _ids(acts: list[DialogAct]) -> list[tuple[ActKind, set[int | None]]]:
    return [(a.kind, {o.id for o in [*([a.object] if a.object else []), *a.objects]}) for a in acts]


@pytest.mark.parametrize(
    "unseen", ["no, split the green one", "the blue one", "no, the purple one"]
)
def test_the_candidates_for_an_unseen_colour_are_named_apart(unseen: str) -> None:
    s = _session(YGY, _split(1))  # "So, should I split the leftmost yellow segment?"
    said, _ = _turn(s, unseen)
    assert said[-1] == "Which one do you mean, the grey segment or the rightmost yellow segment?"
    said, acts = _turn(s, "the yellow one")  # the one offered, as the robot named it
    assert _ids(acts) == [(ActKind.ASSERT_RESEGMENT, {3})]


def test_an_answer_fitting_both_candidates_is_asked_again_never_picked() -> None:
    s = _session(YGY, _split(2))  # about the grey one; the two yellow ones are the others
    said, _ = _turn(s, "no, split the green one")
    assert said[-1] == (
        "Which one do you mean, the leftmost yellow segment or the rightmost yellow segment?"
    )
    for answer in ("the yellow one", "yes", "the yellow segment please"):
        s = _session(YGY, _split(2))
        _turn(s, "no, split the green one")
        said, acts = _turn(s, answer)
        assert acts == [], answer
        assert said[-1].startswith("Which one do you mean"), (answer, said)
        _, acts = _turn(s, "the one on the right")
        assert _ids(acts) == [(ActKind.ASSERT_RESEGMENT, {3})]


@pytest.mark.parametrize(
    "answer",
    [
        "no, the purple one and the red one are one object",
        "the red and the purple are the same object",
        "no, but the purple one and the red one are",
    ],
)
def test_an_unseen_colour_in_a_merge_answer_is_asked_about(answer: str) -> None:
    s = _session(FIVE, _merge(2, 3))
    said, acts = _turn(s, answer)
    assert acts == [] and said == [  # every segment it may be, named (#33, round 12 e)
        "Sorry, I do not see the purple segment.",
        "Which one do you mean, the back white segment, the grey segment, the front white "
        "segment or the yellow segment?",
    ]
    for no_segment in ("yes", "yes please", "sure"):  # a yes names no segment: nothing changes
        t = _session(FIVE, _merge(2, 3))
        _turn(t, answer)
        said, acts = _turn(t, no_segment)
        assert acts == [] and said[-1].startswith("Which one do you mean"), no_segment
    said, acts = _turn(s, "the white one")  # two white ones: which of those two
    assert acts == []
    assert said == ["Which one do you mean, the back white segment or the front white segment?"]
    _, acts = _turn(s, "the front one")
    assert _ids(acts) == [(ActKind.ASSERT_MERGE, {1, 4})]


def test_an_unseen_colour_in_a_merge_answer_with_two_others_lists_them() -> None:
    three = [
        YGY[0],
        (2, "grey", ["middle"], (0.0, 0.0), 1e-3),
        (3, "red", ["rightmost"], (0.2, 0.0), 1e-3),
    ]
    s = _session(three, _merge(1, 2))
    said, acts = _turn(s, "no, the purple one and the red one are one object")
    assert acts == []
    assert said == [
        "Sorry, I do not see the purple segment.",
        "Which one do you mean, the yellow segment or the grey segment?",
    ]
    said, acts = _turn(s, "yes")
    assert acts == []
    _, acts = _turn(s, "the grey one")
    assert _ids(acts) == [(ActKind.ASSERT_MERGE, {2, 3})]


# ---------------------------------------------------------------- 3 an assessment of a proposal

ASSESSMENTS = [
    "looks good to me",
    "seems right",
    "that looks right",
    "looks fine",
    "seems fine to me",
    "yes, looks fine",
    "this looks good",
]


@pytest.mark.parametrize("text", ASSESSMENTS)
def test_an_assessment_of_a_split_question_is_consent(text: str) -> None:
    s = _session(THREE, _split(2))  # "So, should I split the red segment?"
    _, acts = _turn(s, text)
    assert _ids(acts) == [(ActKind.ASSERT_RESEGMENT, {2})]


@pytest.mark.parametrize("text", ASSESSMENTS)
def test_an_assessment_of_a_merge_question_is_consent(text: str) -> None:
    s = _session(THREE, _merge(1, 2))  # "Are the yellow segment and the red segment one object?"
    _, acts = _turn(s, text)
    assert _ids(acts) == [(ActKind.ASSERT_MERGE, {1, 2})]


@pytest.mark.parametrize("text", ["that looks right", "looks good to me", "seems fine"])
def test_an_assessment_at_a_check_confirms_and_at_a_relation_question_agrees(text: str) -> None:
    s = _session(THREE, DialogAct(ActKind.CHECK_SCENE, nobjects=3))
    _, acts = _turn(s, text)
    assert [a.kind for a in acts] == [ActKind.CONFIRM_SCENE]
    rel = DialogAct(
        ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=2), nobjects=2, relation=Relation.TOP_OF
    )
    s = _session(THREE, rel)
    _, acts = _turn(s, text)
    assert _ids(acts) == [(ActKind.ASSERT_RESEGMENT, {2})] and acts[0].relation == Relation.TOP_OF


@pytest.mark.parametrize(
    ("question", "text"),
    [
        ("split", "it looks fine"),
        ("split", "the red one looks fine"),
        ("split", "yes, it looks alright"),
        ("split", "no, that does not look right"),
        ("merge", "they look fine"),
        ("merge", "it seems okay"),
        ("merge", "no, that doesn't look right"),
    ],
)
def test_how_the_segments_look_or_a_denied_assessment_changes_nothing(
    question: str, text: str
) -> None:
    s = _session(THREE, _split(2) if question == "split" else _merge(1, 2))
    _, acts = _turn(s, text)
    assert all(a.kind not in (ActKind.ASSERT_RESEGMENT, ActKind.ASSERT_MERGE) for a in acts), acts


def test_an_assessment_of_a_which_question_names_no_segment() -> None:
    s = _session(YGY, _split(2))
    _turn(s, "no, split the green one")  # "Which one do you mean, the leftmost … or …?"
    _, acts = _turn(s, "looks good to me")
    assert acts == []


# ---------------------------------------------------------------- 4 a segment just merged is kept


def _by_id(seg: Segmentation) -> list[tuple[int, float]]:
    """A ranking that doubts the lowest id most (the merged segment keeps the lowest)."""
    return [(s.id, 0.9) for s in sorted(seg.segments, key=lambda s: s.id)]


def _asked_to_split(out: list[DialogAct]) -> list[int | None]:
    return [
        a.object.id
        for a in out
        if a.kind == ActKind.REQUEST_RESEGMENT and a.object is not None and a.relation is None
    ]


@pytest.mark.parametrize("how", ["merge", "yes"])
def test_a_segment_the_person_just_merged_is_not_proposed_for_a_split(how: str) -> None:
    sa = SceneAnalysis(fake_segmentation(["green", "yellow", "red"]), _by_id, FakeOps())
    sa.start()
    sa.handle(DialogAct(ActKind.ASSERT_SCENE, nobjects=2, speaker="user"))  # a merge question
    assert sa.pending is not None and sa.pending.kind == ActKind.REQUEST_MERGE
    sa._s.claimed_count = 4  # a count said before (the person changed their mind)
    pair = [ObjectRef(id=1), ObjectRef(id=2)]
    if how == "merge":
        out = sa.handle(DialogAct(ActKind.ASSERT_MERGE, objects=pair, speaker="user"))
    else:
        sa._s.pending = DialogAct(ActKind.REQUEST_MERGE, objects=pair)
        out = sa.handle(DialogAct(ActKind.POS_FEEDBACK, speaker="user"))
    assert sa.seg.n_segments == 2
    merged = int(np.bincount(sa.seg.labels[sa.operations[-1].points]).argmax())
    other = next(s.id for s in sa.seg.segments if s.id != merged)
    # chasing the count said before: another segment, never the one just merged
    assert _asked_to_split(out) == [other], out
    # the person may still ask for it
    out = sa.handle(
        DialogAct(
            ActKind.ASSERT_RESEGMENT,
            object=ObjectRef(id=merged),
            nobjects=2,
            relation=Relation.NEXT_TO,
            speaker="user",
        )
    )
    assert sa.seg.n_segments == 3 and sa.operations[-1].kind == "split"


# ---------------------------------------------------------------- 5 "another one"


@pytest.mark.parametrize("text", ["another one", "there's another one", "another object"])
def test_another_one_after_a_count_is_one_more(text: str) -> None:
    s = _session(THREE, DialogAct(ActKind.CHECK_SCENE, nobjects=3))
    assert _count(_act(s, text)) == 4


@pytest.mark.parametrize("question", ["split", "merge"])
def test_no_another_one_at_a_proposal_is_a_no_and_never_a_count(question: str) -> None:
    s = _session(THREE, _split(2) if question == "split" else _merge(1, 2))
    act = _act(s, "no, another one")
    assert act is not None and act.kind == ActKind.NEG_FEEDBACK, act
    s = _session(THREE, _split(2) if question == "split" else _merge(1, 2))
    assert _act(s, "another one") is None
