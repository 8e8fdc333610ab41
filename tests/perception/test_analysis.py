"""Scene analysis: the dialog of the paper's Fig. 4 and answers → re-segmentation."""

from __future__ import annotations

import numpy as np
import pytest

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from perception.analysis import (
    SceneAnalysis,
    guess_relation,
    relation_axes,
    run_dialog,
)
from perception.oracle import Oracle
from perception.segment import make_segmentation
from perception.types import SceneCloud, Segmentation

GREEN = (0.1, 0.7, 0.1)
YELLOW = (0.95, 0.85, 0.1)
RED = (0.85, 0.1, 0.1)


def _box(
    lo: tuple[float, float, float], size: tuple[float, float, float], step: float = 0.01
) -> np.ndarray:
    axes = [np.arange(lo[k], lo[k] + size[k] + 1e-9, step) for k in range(3)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return g


def two_segment_scene() -> tuple[Segmentation, np.ndarray]:
    """Green box (segment 1) and a yellow segment 2 holding two tall boxes side by side."""
    parts = [
        (_box((-0.20, 0.0, 0.0), (0.06, 0.06, 0.06)), GREEN, 1, 1),
        (_box((0.05, 0.0, 0.0), (0.05, 0.05, 0.14)), YELLOW, 2, 2),
        (_box((0.11, 0.0, 0.0), (0.05, 0.05, 0.14)), YELLOW, 2, 3),
    ]
    pts = np.concatenate([p for p, *_ in parts])
    colors = np.concatenate([np.tile(c, (len(p), 1)) for p, c, *_ in parts]).astype(np.float32)
    labels = np.concatenate([np.full(len(p), s) for p, _, s, _ in parts]).astype(np.int32)
    gt = np.concatenate([np.full(len(p), o) for p, _, _, o in parts]).astype(np.int32)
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
    return make_segmentation(cloud, labels), gt


class AxisOps:
    """Re-segmentation by cutting at the median along the relation's axis (for tests)."""

    def __init__(self) -> None:
        self.calls: list[tuple[object, ...]] = []

    def split(self, seg: Segmentation, segment_id: int, n: int, relation: Relation) -> Segmentation:
        self.calls.append(("split", segment_id, n, relation))
        axis = relation_axes(seg)[relation]
        labels = seg.labels.copy()
        m = labels == segment_id
        t = seg.cloud.points_world[m] @ axis
        idx = np.flatnonzero(m)
        labels[idx[t > np.median(t)]] = labels.max() + 1
        return make_segmentation(seg.cloud, labels)

    def merge(self, seg: Segmentation, a: int, b: int) -> Segmentation:
        self.calls.append(("merge", a, b))
        labels = seg.labels.copy()
        labels[labels == b] = a
        _, inv = np.unique(labels, return_inverse=True)
        return make_segmentation(
            seg.cloud, (inv + (0 if (labels == 0).any() else 1)).astype(np.int32)
        )

    def add(self, seg: Segmentation, n_total: int) -> Segmentation:
        self.calls.append(("add", n_total))
        return seg


def green_first(seg: Segmentation) -> list[tuple[int, float]]:
    return sorted(((s.id, 0.9 if s.id == 1 else 0.4) for s in seg.segments), key=lambda t: -t[1])


def user(kind: ActKind, **kw: object) -> DialogAct:
    return DialogAct(kind, speaker="user", **kw)  # type: ignore[arg-type]


def test_fig4_dialog_reproduces_the_papers_act_sequence() -> None:
    seg, _ = two_segment_scene()
    assert [s.color for s in seg.segments] == ["green", "yellow"]
    ops = AxisOps()
    sa = SceneAnalysis(seg, green_first, ops)

    out = sa.start()  # rows 1-2
    assert [a.kind for a in out] == [ActKind.SCENE, ActKind.CHECK_SCENE]
    assert [(o.id, o.color) for o in out[0].objects] == [(1, "green"), (2, "yellow")]
    assert out[1].nobjects == 2

    out = sa.handle(user(ActKind.ASSERT_SCENE, nobjects=3))  # row 5 → row 6
    assert [(a.kind, a.object.id if a.object else None, a.nobjects) for a in out] == [
        (ActKind.REQUEST_RESEGMENT, 1, 2)
    ]
    assert out[0].relation is None

    out = sa.handle(user(ActKind.NEG_FEEDBACK, object=ObjectRef(color="yellow")))  # 10 → 13
    assert len(out) == 1 and out[0].kind == ActKind.REQUEST_RESEGMENT
    assert out[0].object is not None and out[0].object.id == 2
    assert out[0].relation == Relation.TOP_OF

    out = sa.handle(user(ActKind.NEG_FEEDBACK, relation=Relation.NEXT_TO))  # 17 → 20, 22, 23
    assert [a.kind for a in out] == [ActKind.REQUEST_HOLD, ActKind.SCENE, ActKind.CHECK_SCENE]
    assert ops.calls == [("split", 2, 2, Relation.NEXT_TO)]
    assert len(out[1].objects) == 3 and out[2].nobjects == 3

    out = sa.handle(user(ActKind.POS_FEEDBACK))  # 26 → 27
    assert [a.kind for a in out] == [ActKind.CONFIRM_SCENE]
    assert sa.done and sa.seg.n_segments == 3


def test_contextualised_acts_give_the_same_result() -> None:
    seg, _ = two_segment_scene()
    ops = AxisOps()
    sa = SceneAnalysis(seg, green_first, ops)
    sa.start()
    sa.handle(user(ActKind.ASSERT_SCENE, nobjects=3))
    out = sa.handle(user(ActKind.ASSERT_RESEGMENT, object=ObjectRef(id=2), nobjects=2))
    assert out[0].relation == Relation.TOP_OF
    out = sa.handle(
        user(ActKind.ASSERT_RESEGMENT, object=ObjectRef(ref="anaphora"), relation=Relation.NEXT_TO)
    )
    assert ops.calls == [("split", 2, 2, Relation.NEXT_TO)]
    out = sa.handle(user(ActKind.CONFIRM_SCENE))
    assert out[0].kind == ActKind.CONFIRM_SCENE and sa.done


def test_too_few_objects_asks_to_merge_and_merges() -> None:
    seg, _ = two_segment_scene()
    ops = AxisOps()
    sa = SceneAnalysis(seg, green_first, ops)
    sa.start()
    out = sa.handle(user(ActKind.ASSERT_SCENE, nobjects=1))
    # no touching pair: the nearest separate pair is proposed (occluded objects show so)
    assert out[0].kind == ActKind.REQUEST_MERGE
    assert [o.id for o in out[0].objects] == [1, 2]
    out = sa.handle(user(ActKind.POS_FEEDBACK))
    assert [a.kind for a in out] == [ActKind.REQUEST_HOLD, ActKind.SCENE, ActKind.CHECK_SCENE]
    assert ops.calls == [("merge", 1, 2)]


def test_resolve_by_colour_place_size_and_anaphora() -> None:
    seg, _ = two_segment_scene()
    sa = SceneAnalysis(seg, green_first, AxisOps())
    assert sa.resolve(ObjectRef(color="yellow")) == 2
    assert sa.resolve(ObjectRef(color="green")) == 1
    assert sa.resolve(ObjectRef(color="blue")) is None
    assert sa.resolve(ObjectRef(place="leftmost")) == 1
    assert sa.resolve(ObjectRef(place="rightmost")) == 2
    assert sa.resolve(ObjectRef(size="biggest")) == 2
    assert sa.resolve(ObjectRef(size="smallest")) == 1
    assert sa.resolve(ObjectRef(id=7)) is None
    assert sa.resolve(ObjectRef(ref="anaphora")) is None  # nothing mentioned yet
    sa.start()
    sa.handle(user(ActKind.ASSERT_SCENE, nobjects=3))
    assert sa.resolve(ObjectRef(ref="anaphora")) == 1


def test_guess_relation_follows_the_longest_axis() -> None:
    seg, _ = two_segment_scene()
    assert guess_relation(seg, 2) == Relation.TOP_OF  # 14 cm tall, 11 cm wide


def test_odd_acts_repeat_the_pending_question() -> None:
    seg, _ = two_segment_scene()
    sa = SceneAnalysis(seg, green_first, AxisOps())
    first = sa.start()[-1]
    assert sa.handle(user(ActKind.NO_ANSWER)) == [first]
    assert sa.handle(user(ActKind.SCENE)) == [first]
    assert sa.handle(user(ActKind.ASSERT_RESEGMENT, object=ObjectRef(color="blue")))[0].kind == (
        ActKind.REQUEST_RESEGMENT
    )


@pytest.mark.parametrize("max_questions", [3, 10])
def test_oracle_dialog_fixes_the_scene(max_questions: int) -> None:
    seg, gt = two_segment_scene()
    ops = AxisOps()
    sa = SceneAnalysis(seg, green_first, ops)
    outcome = run_dialog(sa, Oracle(gt).answer, max_questions=max_questions)
    assert ops.calls == [("split", 2, 2, Relation.NEXT_TO)]
    assert sa.seg.n_segments == 3
    # CheckScene, RequestResegment(green), RequestResegment(relation) [, CheckScene]
    assert outcome.questions == min(max_questions, 4)
    assert outcome.confirmed == (max_questions > 3)
    assert sa.operations[0].kind == "split" and sa.operations[0].points.sum() == (gt > 1).sum()


def test_over_segmentation_is_merged_in_one_question() -> None:
    seg, gt = two_segment_scene()
    labels = np.where(gt == 1, 0, gt + 2).astype(np.int32)  # yellow objects → 4, 5
    green = np.flatnonzero(gt == 1)
    x = seg.cloud.points_world[green, 0]
    labels[green] = 1 + np.digitize(x, np.quantile(x, [1 / 3, 2 / 3]))  # fragments 1, 2, 3
    frag = make_segmentation(seg.cloud, labels)
    assert frag.n_segments == 5

    def fragments_first(s: Segmentation) -> list[tuple[int, float]]:
        p = {i.id: (0.9 if i.n_points < (gt == 1).sum() else 0.1) for i in s.segments}
        return sorted(p.items(), key=lambda t: (-t[1], t[0]))

    ops = AxisOps()
    sa = SceneAnalysis(frag, fragments_first, ops)
    outcome = run_dialog(sa, Oracle(gt).answer, max_questions=3)
    kinds = [a.kind for a in outcome.acts if a.speaker == "robot"]
    assert ActKind.REQUEST_MERGE in kinds
    assert [c[0] for c in ops.calls] == ["merge", "merge"]  # three fragments → one
    assert sa.seg.n_segments == 3 and outcome.confirmed and outcome.questions == 3


def fragmented_scene() -> tuple[Segmentation, dict[int, float]]:
    """Green box in two halves (segments 1, 2), the first yellow box with a sliver of it
    apart (segments 3, 4), the second yellow box whole (segment 5); and doubts that make the
    sliver's pair the most doubtful one."""
    seg, gt = two_segment_scene()
    labels = np.zeros_like(seg.labels)
    pts = seg.cloud.points_world
    green = gt == 1
    labels[green] = np.where(pts[green, 0] < np.median(pts[green, 0]), 1, 2)
    yellow = np.flatnonzero(gt == 2)
    labels[yellow] = 3
    top = yellow[pts[yellow, 2] >= pts[yellow, 2].max() - 1e-9]
    labels[top[:10]] = 4
    labels[gt == 3] = 5
    doubt = {1: 0.6, 2: 0.6, 3: 0.95, 4: 0.95, 5: 0.1}
    return make_segmentation(seg.cloud, labels), doubt


def test_merge_proposed_by_the_points_a_yes_would_join() -> None:
    seg, doubt = fragmented_scene()
    sa = SceneAnalysis(seg, lambda s: sorted(doubt.items(), key=lambda t: -t[1]), AxisOps())
    sa.start()
    out = sa.handle(user(ActKind.ASSERT_SCENE, nobjects=3))
    # the most doubtful pair is the yellow box and its 10-point sliver; the green halves
    # would join about 170 points
    assert out[0].kind == ActKind.REQUEST_MERGE
    assert [o.id for o in out[0].objects] == [1, 2]


def test_a_pair_refused_stays_refused_when_ids_shift() -> None:
    seg, _ = fragmented_scene()
    green_x = float(seg.cloud.points_world[seg.labels == 2, 0].max())

    def greens_doubtful(s: Segmentation) -> list[tuple[int, float]]:
        x = s.cloud.points_world[:, 0]
        p = {i.id: 0.9 if x[s.labels == i.id].max() <= green_x else 0.1 for i in s.segments}
        return sorted(p.items(), key=lambda t: -t[1])

    ops = AxisOps()
    sa = SceneAnalysis(seg, greens_doubtful, ops)
    sa.start()
    out = sa.handle(user(ActKind.ASSERT_SCENE, nobjects=3))
    assert [o.id for o in out[0].objects] == [1, 2]
    # "no, merge 3 and 4": the green halves are refused, 3 and 4 merged (5 becomes 4)
    out = sa.handle(user(ActKind.ASSERT_MERGE, objects=[ObjectRef(id=3), ObjectRef(id=4)]))
    assert ops.calls == [("merge", 3, 4)]
    asked = [a for a in out if a.kind == ActKind.REQUEST_MERGE]
    assert asked and [o.id for o in asked[0].objects] != [1, 2]
