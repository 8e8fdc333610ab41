"""The simulated person answers from ground truth."""

from __future__ import annotations

import numpy as np

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from perception.oracle import Oracle
from perception.segment import make_segmentation
from perception.types import SceneCloud, Segmentation


def _box(lo: tuple[float, float, float], size: tuple[float, float, float]) -> np.ndarray:
    axes = [np.arange(lo[k], lo[k] + size[k] + 1e-9, 0.01) for k in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def scene(labels_of: list[int]) -> tuple[Segmentation, np.ndarray]:
    """Object 1 green at left; objects 2, 3 yellow side by side; object 4 red on top of 3.

    ``labels_of[k]`` is the segment of object k + 1.
    """
    boxes = [
        (_box((-0.20, 0.0, 0.0), (0.06, 0.06, 0.06)), (0.1, 0.7, 0.1)),
        (_box((0.05, 0.0, 0.0), (0.05, 0.05, 0.10)), (0.95, 0.85, 0.1)),
        (_box((0.11, 0.0, 0.0), (0.05, 0.05, 0.10)), (0.95, 0.85, 0.1)),
        (_box((0.11, 0.0, 0.11), (0.05, 0.05, 0.05)), (0.85, 0.1, 0.1)),
    ]
    pts = np.concatenate([b for b, _ in boxes])
    colors = np.concatenate([np.tile(c, (len(b), 1)) for b, c in boxes]).astype(np.float32)
    gt = np.concatenate([np.full(len(b), k + 1) for k, (b, _) in enumerate(boxes)]).astype(np.int32)
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
    T[:3, 3] = [0.0, -0.8, 0.5]
    cloud = SceneCloud(pts, colors, np.arange(len(pts)), (1, len(pts)), T_world_cam=T)
    lut = np.array([0, *labels_of])
    return make_segmentation(cloud, lut[gt].astype(np.int32)), gt


def ask(kind: ActKind, **kw: object) -> DialogAct:
    return DialogAct(kind, **kw)  # type: ignore[arg-type]


def test_count_and_check() -> None:
    seg, gt = scene([1, 2, 3, 4])
    o = Oracle(gt)
    assert o.answer(ask(ActKind.CHECK_SCENE, nobjects=4), seg) == DialogAct(
        ActKind.POS_FEEDBACK, speaker="user"
    )
    seg2, _ = scene([1, 2, 2, 3])
    a = o.answer(ask(ActKind.CHECK_SCENE, nobjects=3), seg2)
    assert a is not None and a.kind == ActKind.ASSERT_SCENE and a.nobjects == 4
    seg3, _ = scene([1, 2, 2, 3])
    # right count claimed but a segment is wrong
    a = o.answer(ask(ActKind.CHECK_SCENE, nobjects=4), seg3)
    assert a is not None and a.kind == ActKind.NEG_FEEDBACK


def test_which_segment_holds_two_and_their_relation() -> None:
    seg, gt = scene([1, 2, 2, 3])  # objects 2 and 3 (next to each other) in segment 2
    o = Oracle(gt)
    a = o.answer(ask(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2), seg)
    assert a is not None and a.kind == ActKind.NEG_FEEDBACK
    assert a.object is not None and a.object.id == 2 and a.nobjects == 2
    a = o.answer(ask(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=2), nobjects=2), seg)
    assert a is not None and a.kind == ActKind.POS_FEEDBACK
    a = o.answer(ask(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=2), nobjects=3), seg)
    assert a is not None and a.kind == ActKind.ASSERT_RESEGMENT and a.nobjects == 2
    a = o.answer(
        ask(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=2), relation=Relation.TOP_OF), seg
    )
    assert a is not None and a.kind == ActKind.NEG_FEEDBACK and a.relation == Relation.NEXT_TO
    a = o.answer(
        ask(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=2), relation=Relation.NEXT_TO), seg
    )
    assert a is not None and a.kind == ActKind.POS_FEEDBACK


def test_stacked_objects_are_on_top_of_each_other() -> None:
    seg, gt = scene([1, 2, 3, 3])  # objects 3 and 4 (4 on top of 3) in segment 3
    assert Oracle(gt).relation(seg, 3) == Relation.TOP_OF
    assert Oracle(gt).relation(seg, 1) is None


def test_merge_questions() -> None:
    seg, gt = scene([1, 2, 3, 4])
    labels = seg.labels.copy()
    half = np.flatnonzero(gt == 1)[: (gt == 1).sum() // 2]
    labels[half] = 5
    split = make_segmentation(seg.cloud, labels)
    o = Oracle(gt)
    pair = o.same_object_pairs(split)
    assert len(pair) == 1 and set(pair[0]) == {
        int(labels[half[0]]),
        int(split.labels[np.flatnonzero(gt == 1)[-1]]),
    }
    a, b = pair[0]
    yes = o.answer(ask(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=b), ObjectRef(id=a)]), split)
    assert yes is not None and yes.kind == ActKind.POS_FEEDBACK
    other = o.answer(ask(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=2), ObjectRef(id=3)]), split)
    assert other is not None and other.kind == ActKind.ASSERT_MERGE
    assert {r.id for r in other.objects} == {a, b}
    none = o.answer(ask(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=2), ObjectRef(id=3)]), seg)
    assert none is not None and none.kind == ActKind.NEG_FEEDBACK


def test_acts_without_a_question_get_no_answer() -> None:
    seg, gt = scene([1, 2, 3, 4])
    for kind in (ActKind.SCENE, ActKind.REQUEST_HOLD, ActKind.CONFIRM_SCENE):
        assert Oracle(gt).answer(ask(kind), seg) is None


def test_the_merge_named_is_the_biggest_mistake_not_the_lowest_ids() -> None:
    """Object 1 loses a corner (a few points) to one extra segment, object 3 half of itself
    to another: asked about a wrong pair, the person names object 3's parts."""
    seg, gt = scene([1, 2, 3, 4])
    labels = seg.labels.copy()
    one, three = np.flatnonzero(gt == 1), np.flatnonzero(gt == 3)
    labels[one[:5]] = 5
    labels[three[: len(three) // 2]] = 6
    split = make_segmentation(seg.cloud, labels)
    o = Oracle(gt)
    groups = o.same_object_groups(split)
    assert len(groups) == 2
    parts_of_three = {int(split.labels[three[0]]), int(split.labels[three[-1]])}
    assert set(groups[0]) == parts_of_three
    a = o.answer(ask(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=2), ObjectRef(id=4)]), split)
    assert a is not None and a.kind == ActKind.ASSERT_MERGE
    assert {r.id for r in a.objects} == parts_of_three


def test_a_speaking_person_names_the_mistake_their_words_can_tell_apart() -> None:
    """The same two mistakes as above; when only object 1's parts can be named, those are
    the ones named."""
    seg, gt = scene([1, 2, 3, 4])
    labels = seg.labels.copy()
    one, three = np.flatnonzero(gt == 1), np.flatnonzero(gt == 3)
    labels[one[:5]] = 5
    labels[three[: len(three) // 2]] = 6
    split = make_segmentation(seg.cloud, labels)
    parts_of_one = {int(split.labels[one[0]]), int(split.labels[one[-1]])}
    o = Oracle(gt, nameable=lambda s: parts_of_one | {2})
    a = o.answer(ask(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=2), ObjectRef(id=4)]), split)
    assert a is not None and a.kind == ActKind.ASSERT_MERGE
    assert {r.id for r in a.objects} == parts_of_one
