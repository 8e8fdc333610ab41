"""Segments that share a colour: the robot's references tell them apart, and a question the
dialog gave up on is left as it is without ending the dialog."""

from __future__ import annotations

from behaviours.commands.ask import left_as_it_is
from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from perception.attributes import distinguishing_refs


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


def _boxes_in_a_row(colours: list[tuple[float, float, float]], xs: list[float]):  # type: ignore[no-untyped-def]
    """A segmentation of one 5 cm box per colour at table x ``xs`` (metres), one row."""
    import numpy as np

    from perception.segment import make_segmentation
    from perception.types import SceneCloud

    grid = np.arange(0.0, 0.05 + 1e-9, 0.01)
    box = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    pts = np.concatenate([box + np.array([x, 0.0, 0.0]) for x in xs])
    colors = np.concatenate([np.tile(c, (len(box), 1)) for c in colours]).astype(np.float32)
    labels = np.repeat(np.arange(1, len(xs) + 1), len(box)).astype(np.int32)
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # camera looks along +y
    T[:3, 3] = [0.0, -0.8, 0.5]
    cloud = SceneCloud(
        points_world=pts,
        colors=colors,
        pixel_index=np.arange(len(pts), dtype=np.int64),
        image_shape=(1, len(pts)),
        plane=np.array([0.0, 0.0, 1.0, 0.0]),
        T_world_cam=T,
    )
    return make_segmentation(cloud, labels)


def test_the_robot_names_two_segments_of_one_colour_apart_and_understands_its_names() -> None:
    """Two yellow boxes between a green and a red one: the analysis' Scene names each yellow
    segment with a place of its own, the robot's question about each says it, and an answer
    naming the segment that way is about that segment (before: "the yellow segment" for
    both, with no way to tell which)."""
    from dialog.session import DialogSession
    from perception.analysis import SceneAnalysis

    green, yellow, red = (0.1, 0.7, 0.1), (0.95, 0.85, 0.1), (0.85, 0.1, 0.1)
    seg = _boxes_in_a_row([green, yellow, yellow, red], [-0.30, -0.06, 0.06, 0.30])
    assert [s.color for s in seg.segments] == ["green", "yellow", "yellow", "red"]
    sa = SceneAnalysis(seg, lambda s: [(sid, 0.5) for sid in s.ids])
    scene = sa.start()[0]
    assert scene.kind is ActKind.SCENE
    names = {r.id: (r.place, r.size) for r in scene.objects if r.color == "yellow"}
    assert len(names) == 2 and len(set(names.values())) == 2, names
    said = []
    for sid in names:
        session = DialogSession()
        ask = DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=sid))
        question = session.from_analysis([scene, ask])[-1]
        session.delivered(question)
        said.append(question.text)
        name = question.text.split("split ", 1)[1].rstrip("?")  # "the <place> yellow segment"
        assert "yellow" in name and name != "the yellow segment", question.text
        turn = session.hear_text(f"{name} is two objects")
        assert [a.object.id for a in turn.to_analysis if a.object is not None] == [sid], turn
    assert said[0] != said[1], said


def test_picture_labels_say_the_place_only_where_a_colour_is_shared() -> None:
    from perception.attributes import short_names

    refs = [
        ObjectRef(id=1, color="brown", place="leftmost"),
        ObjectRef(id=4, color="yellow", place="front"),
        ObjectRef(id=5, color="yellow", place="back"),
        ObjectRef(id=6, color="grey", size="biggest"),
    ]
    assert short_names(refs) == {1: "brown", 4: "front yellow", 5: "back yellow", 6: "grey"}


def test_the_biggest_of_a_colour_is_understood_when_a_place_names_it() -> None:
    from dialog.refs import describes

    # three blues told apart by place; the leftmost is also 3× the volume of the next one
    refs = distinguishing_refs(
        [
            (1, "blue", [], (0.0, 0.0), 6e-3),
            (2, "blue", [], (0.1, 0.0), 2e-3),
            (3, "blue", [], (0.2, 0.0), 0.5e-3),
            (4, "red", [], (0.3, 0.0), 9e-3),
        ]
    )
    assert [r.place for r in refs[:3]] == ["leftmost", "middle", "rightmost"]
    big, small = ObjectRef(color="blue", size="biggest"), ObjectRef(color="blue", size="small")
    assert [describes(big, r) for r in refs] == [True, False, False, False]
    assert [describes(small, r) for r in refs] == [False, False, True, False]
    # without the colour the size is of the whole scene: the red one is the biggest
    assert not describes(ObjectRef(size="biggest"), refs[0])
    # volumes within 1.5×: no size word among them
    even = distinguishing_refs([(k, "blue", [], (0.1 * k, 0.0), 1e-3) for k in (1, 2)])
    assert not any(describes(big, r) for r in even)


def test_no_size_word_among_them_when_the_robot_names_another_so() -> None:
    from dialog.refs import describes

    # 1 is named by place (leftmost) and is the group's biggest; 2 and 3 have no place word
    # between them, so the robot calls 2 "the biggest blue" (of those two): 1 must not match
    refs = distinguishing_refs(
        [
            (1, "blue", [], (-0.3, 0.0), 9e-3),
            (2, "blue", [], (0.0, 0.0), 3e-3),
            (3, "blue", [], (0.01, 0.01), 1e-3),
        ]
    )
    big = ObjectRef(color="blue", size="biggest")
    assert refs[1].size == "biggest"
    assert [describes(big, r) for r in refs] == [False, True, False]
