"""Classes two new people found typing their own answers (#33, blind rounds 633 / 733): a
number said with "missing", "extra", "too few / many" is told from the robot's count (never
a count of its own), and "one of them is two objects" is one segment holding two.
"""

from __future__ import annotations

import pytest

from bus.acts import ActKind, DialogAct, ObjectRef
from dialog.session import DialogSession
from perception.attributes import distinguishing_refs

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
    assert acts == [] and said == ["I don't see the purple segment — which one do you mean?"]
    for no_segment in ("yes", "yes please", "sure"):  # a yes names no segment: nothing changes
        said, acts = _turn(s, no_segment)
        assert acts == [], no_segment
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
