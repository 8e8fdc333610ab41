"""Blind round 633 (#33), segments that share a colour in merge questions and answers: the
robot's merge questions name each segment as the Scene act and the split questions do, the
interpreter understands those names, and a place word said with a colour narrows the
segments of that colour ("the white one on the left" is the left one of the white ones)."""

from __future__ import annotations

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.session import DialogSession
from perception.attributes import distinguishing_refs

#: a learn36-like table (x right, y away, metres): two white segments, neither at the
#: scene's left or right, told apart by front / back
SCENE = [
    (1, "red", ["leftmost"], (-0.25, 0.0), 1e-3),
    (2, "white", ["back"], (-0.17, 0.30), 1e-3),
    (3, "grey", ["middle"], (-0.15, 0.20), 1e-3),
    (4, "white", ["front"], (0.03, -0.05), 1e-3),
    (5, "yellow", [], (0.05, 0.05), 1e-3),
]


def _session(question: DialogAct) -> tuple[DialogSession, list[str]]:
    s = DialogSession()
    out = s.from_analysis([DialogAct(ActKind.SCENE, objects=distinguishing_refs(SCENE)), question])
    for u in out:
        s.delivered(u)
    return s, [u.text for u in out]


def _hear(s: DialogSession, text: str) -> tuple[list[str], list[set[int | None]]]:
    t = s.hear_text(text)
    for u in t.utterances:
        s.delivered(u)
    return [u.text for u in t.utterances], [{o.id for o in a.objects} for a in t.to_analysis]


def _merge(a: int, b: int) -> DialogAct:
    return DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=a), ObjectRef(id=b)])


def test_every_question_names_a_shared_colour_with_its_place() -> None:
    assert _session(_merge(2, 3))[1] == [
        "Are the back white segment and the grey segment one object?"
    ]
    assert _session(_merge(4, 5))[1] == [
        "Are the front white segment and the yellow segment one object?"
    ]
    # a colour of its own stays the colour alone
    assert _session(_merge(1, 3))[1] == ["Are the red segment and the grey segment one object?"]
    split = DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=4), nobjects=2)
    assert "front white segment" in _session(split)[1][0]
    rel = DialogAct(
        ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=2), nobjects=2, relation=Relation.TOP_OF
    )
    assert "back white segment" in _session(rel)[1][0]


def test_the_robots_names_are_understood_back() -> None:
    for text, ids in (
        ("the back white one and the grey one are one object", {2, 3}),
        ("yes", {2, 3}),
        ("no, the front white segment and the yellow segment are one object", {4, 5}),
    ):
        said, sent = _hear(_session(_merge(2, 3))[0], text)
        assert sent == [ids], (text, said)


def test_a_place_with_a_colour_narrows_that_colours_segments() -> None:
    for text, ids in (
        ("the grey one and the white one on the left are one object", {2, 3}),
        ("the leftmost white and the grey are one object", {2, 3}),
        ("no, the white one on the right and the yellow one are one object", {4, 5}),
    ):
        said, sent = _hear(_session(_merge(2, 3))[0], text)
        assert sent == [ids], (text, said)


def test_a_place_alone_is_still_among_all_segments() -> None:
    # "the leftmost one" is the red segment, the leftmost of all, not a white one
    s, _ = _session(DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=4), nobjects=2))
    t = s.hear_text("no, the leftmost one")
    assert [a.object.id for a in t.to_analysis if a.object is not None] == [1]


def test_group_places_are_carried_but_not_part_of_the_name() -> None:
    refs = distinguishing_refs(SCENE)
    assert refs[1].among == ["leftmost", "back"] and refs[3].among == ["rightmost", "front"]
    assert refs[0].among is None  # a colour of its own
    assert refs[1] == ObjectRef(id=2, color="white", place="back")
    # two of one colour at the same place: no group word
    close = distinguishing_refs(
        [(1, "blue", [], (0.0, 0.0), 1e-3), (2, "blue", [], (0.01, 0.01), 1e-3)]
    )
    assert [r.among for r in close] == [None, None]


def test_an_ambiguous_reference_in_a_merge_answer_is_a_which_question() -> None:
    for text in (
        "no, the white one and the yellow one are",
        "the yellow and the white are one object",
        "no, the white segment and the yellow segment are the same object",
    ):
        s, _ = _session(_merge(2, 3))
        said, sent = _hear(s, text)
        assert said == ["Which one do you mean, the back white segment or the front white segment?"]
        assert not sent, text  # nothing merged on a guess
    for answer, ids in (("the back one", {2, 5}), ("the front white one", {4, 5})):
        s, _ = _session(_merge(2, 3))
        _hear(s, "no, the white one and the yellow one are")
        assert _hear(s, answer)[1] == [ids], answer


def test_a_which_answer_naming_neither_candidate_changes_nothing() -> None:
    # "the red one" to "which white segment?" is not a split of the red segment
    s, _ = _session(_merge(2, 3))
    _hear(s, "no, the white one and the yellow one are")
    said, sent = _hear(s, "the red one")
    assert not sent
    assert said[-1] == "Which one do you mean, the back white segment or the front white segment?"
