"""The example dialog of Fig. 4 of the dialog paper, turn for turn."""

from __future__ import annotations

import numpy as np
import pytest

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.session import DialogSession

A = "anaphora"


def _desc(ref: ObjectRef | None) -> dict[str, object] | None:
    if ref is None:
        return None
    return {k: v for k, v in vars(ref).items() if v is not None and k != "id"}


class ScriptedAnalysis:
    """The scene analysis side of Fig. 4: rows 1, 6, 13, 20 and 22, checked as it goes."""

    def __init__(self) -> None:
        self.done = False
        self.received: list[DialogAct] = []

    def start(self) -> list[DialogAct]:
        scene = DialogAct(
            ActKind.SCENE,
            objects=[ObjectRef(id=32, color="green"), ObjectRef(id=47, color="yellow")],
        )
        return [scene, DialogAct(ActKind.CHECK_SCENE, nobjects=2)]  # rows 1, 2

    def handle(self, act: DialogAct) -> list[DialogAct]:
        self.received.append(act)
        step = len(self.received)
        if step == 1:  # row 5 → row 6
            return [DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=32), nobjects=2)]
        if step == 2:  # row 12 → row 13
            return [
                DialogAct(
                    ActKind.REQUEST_RESEGMENT,
                    object=ObjectRef(id=47),
                    nobjects=2,
                    relation=Relation.TOP_OF,
                )
            ]
        if step == 3:  # row 19 → rows 20, 22
            objs = [
                ObjectRef(id=1, color="green", place="leftmost"),
                ObjectRef(id=2, color="yellow", place="middle"),
                ObjectRef(id=3, color="yellow", place="rightmost"),
            ]
            return [
                DialogAct(ActKind.REQUEST_HOLD),
                DialogAct(ActKind.SCENE, objects=objs),
                DialogAct(ActKind.CHECK_SCENE, nobjects=3),
            ]
        self.done = True  # row 27
        return [DialogAct(ActKind.CONFIRM_SCENE, nobjects=3)]


def _said(s: DialogSession, acts: list[DialogAct]) -> list[str]:
    """Say the analysis' acts, delivered in full; their texts."""
    out = []
    for u in s.from_analysis(acts):
        s.delivered(u)
        out.append(u.text)
    return out


def test_fig4_turn_for_turn() -> None:
    sa = ScriptedAnalysis()
    s = DialogSession()
    said = _said(s, sa.start())
    assert said == ["I think there are two objects."]  # row 3

    def turn(text: str) -> tuple[DialogAct, list[str]]:
        t = s.hear_text(text)
        assert t.user is not None
        assert len(t.to_analysis) == 1
        robot = _said(s, sa.handle(t.to_analysis[0]))
        return t.user, robot

    # rows 4-8
    user, robot = turn("No there are three objects")
    assert (user.kind, user.nobjects) == (ActKind.ASSERT_SCENE, 3)
    assert sa.received[-1].kind == ActKind.ASSERT_SCENE and sa.received[-1].nobjects == 3
    assert robot == ["So, should I split the green segment?"]
    # rows 9-15: "No, the yellow one!" → AssertResegment(object: yellow, nobjects: 2)
    user, robot = turn("No, the yellow one!")
    assert user.kind == ActKind.ASSERT_RESEGMENT
    assert _desc(user.object) == {"color": "yellow"} and user.nobjects == 2
    got = sa.received[-1]
    assert got.kind == ActKind.ASSERT_RESEGMENT and got.object is not None
    assert (got.object.id, got.nobjects) == (47, 2)  # row 12
    assert robot == ["Are the objects on top of each other?"]  # row 15 (anaphora, row 14)
    # rows 16-21: "No, next to each other" → AssertResegment(object: anaphora, NextTo)
    user, robot = turn("No, next to each other")
    assert user.kind == ActKind.ASSERT_RESEGMENT
    assert _desc(user.object) == {"ref": A} and user.relation == Relation.NEXT_TO
    got = sa.received[-1]
    assert got.object is not None and got.object.id == 47  # row 19
    assert got.relation == Relation.NEXT_TO
    assert robot == ["Okay, just wait a moment.", "Is this correct?"]  # rows 21, 24
    # rows 25-27: "Yes" → PosFeedback → ConfirmScene
    user, robot = turn("Yes")
    assert user.kind == ActKind.CONFIRM_SCENE
    assert sa.received[-1].kind == ActKind.CONFIRM_SCENE and sa.done
    assert robot == ["Great, thank you."]
    # the log has every act of both sides, the user's contextualized
    kinds = [(e.speaker, e.act) for e in s.log]
    assert ("user", "AssertResegment") in kinds and kinds[-1] == ("robot", "ConfirmScene")


@pytest.mark.slow
def test_fig4_against_the_real_scene_analysis() -> None:
    """The same answers drive perception.analysis (fake re-segmentation) to a confirmation."""
    from dialog_helpers import FakeOps, fake_segmentation

    from perception.analysis import SceneAnalysis
    from perception.types import Segmentation

    seg: Segmentation = fake_segmentation(["green", "yellow"])
    sa = SceneAnalysis(seg, lambda s: [(1, 0.9), (2, 0.8)][: s.n_segments], FakeOps())
    s = DialogSession()
    said = _said(s, sa.start())
    assert said == ["I think there are two objects."]
    for line in [
        "No there are three objects",
        "No, the yellow one!",
        "No, next to each other",
        "Yes",
    ]:
        t = s.hear_text(line)
        for act in t.to_analysis:
            said += _said(s, sa.handle(act))
    assert sa.done
    assert said[1] == "So, should I split the green segment?"
    assert "Are the objects on top of each other?" in said or any("each other" in x for x in said)
    assert said[-1] == "Great, thank you."
    assert [op.kind for op in sa.operations] == ["split"]
    assert sa.operations[0].segment_ids == [2] and sa.operations[0].relation == Relation.NEXT_TO
    assert np.unique(sa.seg.labels[sa.seg.labels > 0]).size == 3
