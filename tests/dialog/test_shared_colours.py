"""Segments that share a colour: the robot's references tell them apart, and a question the
dialog gave up on is left as it is without ending the dialog."""

from __future__ import annotations

from behaviours.commands.ask import left_as_it_is
from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.refs import distinguishing_refs


def test_a_colour_of_its_own_keeps_its_scene_place() -> None:
    refs = distinguishing_refs(
        [(1, "red", ["leftmost"], (0.0, 0.0), 1e-3), (2, "blue", [], (0.2, 0.0), 1e-3)]
    )
    assert [(r.id, r.color, r.place, r.size) for r in refs] == [
        (1, "red", "leftmost", None),
        (2, "blue", None, None),
    ]


def test_two_of_one_colour_are_told_by_their_place_among_them() -> None:
    # neither is at an extreme of the scene, but one is left of the other
    refs = distinguishing_refs(
        [
            (1, "green", [], (0.10, 0.0), 1e-3),
            (2, "red", ["leftmost"], (-0.5, 0.0), 1e-3),
            (3, "green", [], (0.00, 0.0), 1e-3),
        ]
    )
    assert (refs[0].place, refs[2].place) == ("rightmost", "leftmost")


def test_a_scene_place_only_one_of_them_has_is_kept() -> None:
    refs = distinguishing_refs(
        [(1, "green", ["on top"], (0.0, 0.0), 1e-3), (2, "green", [], (0.0, 0.0), 1e-3)]
    )
    assert refs[0].place == "on top" and refs[1].place is None


def test_three_in_a_row_and_front_back() -> None:
    row = distinguishing_refs([(k, "blue", [], (0.1 * k, 0.0), 1e-3) for k in (1, 2, 3)])
    assert [r.place for r in row] == ["leftmost", "middle", "rightmost"]
    # side by side along the view: front and back
    deep = distinguishing_refs(
        [(1, "blue", [], (0.0, 0.4), 1e-3), (2, "blue", [], (0.01, 0.1), 1e-3)]
    )
    assert [r.place for r in deep] == ["back", "front"]


def test_size_tells_them_apart_when_no_place_does() -> None:
    refs = distinguishing_refs(
        [(1, "blue", [], (0.0, 0.0), 4e-3), (2, "blue", [], (0.01, 0.01), 1e-3)]
    )
    assert [(r.place, r.size) for r in refs] == [(None, "biggest"), (None, "smallest")]
    same = distinguishing_refs(
        [(1, "blue", [], (0.0, 0.0), 1.1e-3), (2, "blue", [], (0.01, 0.01), 1e-3)]
    )
    assert [(r.place, r.size) for r in same] == [(None, None), (None, None)]


def test_a_given_up_proposal_is_left_as_it_is_and_other_questions_end() -> None:
    split = DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3), nobjects=2)
    merge = DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=1), ObjectRef(id=2)])
    for q in (split, merge):
        got = left_as_it_is(q)
        assert got is not None and got.kind == ActKind.NEG_FEEDBACK
    relation = DialogAct(
        ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3), nobjects=2, relation=Relation.TOP_OF
    )
    assert left_as_it_is(relation) is None
    assert left_as_it_is(DialogAct(ActKind.CHECK_SCENE, nobjects=3)) is None


def test_the_person_names_a_same_coloured_segment_by_its_size() -> None:
    from dialog.simulated_speaker import SimulatedSpeaker, SpeakerConfig

    refs = distinguishing_refs(
        [(1, "blue", [], (0.0, 0.0), 4e-3), (2, "blue", [], (0.01, 0.01), 1e-3)]
    )
    for seed in range(5):
        said = SimulatedSpeaker(SpeakerConfig(seed=seed)).describe(2, refs, None)
        assert "blue" in said and any(w in said for w in ("small", "little")), said
