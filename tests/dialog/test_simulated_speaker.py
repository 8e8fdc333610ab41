"""The simulated person's varied wordings survive the whole chain back to the intended act."""

from __future__ import annotations

import pytest

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.session import DialogSession
from dialog.simulated_speaker import SimulatedSpeaker, SpeakerConfig

SEGS = [
    ObjectRef(id=1, color="green", place="leftmost"),
    ObjectRef(id=2, color="yellow", place="middle"),
    ObjectRef(id=3, color="red", place="rightmost"),
]

QUESTIONS = [
    (
        DialogAct(ActKind.CHECK_SCENE, nobjects=3),
        DialogAct(ActKind.ASSERT_SCENE, nobjects=4),
        ("AssertScene", {"nobjects": 4}),
    ),
    (
        DialogAct(ActKind.CHECK_SCENE, nobjects=3),
        DialogAct(ActKind.POS_FEEDBACK),
        ("ConfirmScene", {}),
    ),
    (
        DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2),
        DialogAct(ActKind.NEG_FEEDBACK, object=ObjectRef(id=2), nobjects=2),
        ("AssertResegment", {"object": {"id": 2}, "nobjects": 2}),
    ),
    (
        DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2),
        DialogAct(ActKind.POS_FEEDBACK),
        ("AssertResegment", {"object": {"id": 1}, "nobjects": 2}),
    ),
    (
        DialogAct(
            ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3), nobjects=2, relation=Relation.TOP_OF
        ),
        DialogAct(ActKind.NEG_FEEDBACK, relation=Relation.IN_FRONT_OF),
        ("AssertResegment", {"object": {"id": 3}, "nobjects": 2, "relation": "InFrontOf"}),
    ),
    (
        DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=2), ObjectRef(id=3)]),
        DialogAct(ActKind.ASSERT_MERGE, objects=[ObjectRef(id=2), ObjectRef(id=3)]),
        ("AssertMerge", {"objects": [{"id": 2}, {"id": 3}]}),
    ),
]


@pytest.mark.slow
def test_varied_wordings_come_back_as_the_intended_act() -> None:
    texts: set[str] = set()
    wrong = []
    for seed in range(25):
        speaker = SimulatedSpeaker(SpeakerConfig(seed=seed))
        for question, intended, want in QUESTIONS:
            s = DialogSession()
            s.from_analysis([DialogAct(ActKind.SCENE, objects=SEGS)])
            said = s.from_analysis([question])
            for u in said:
                s.delivered(u)
            text = speaker.say(intended, said[-1].act, SEGS)
            texts.add(text)
            turn = s.hear_text(text)
            got = (
                (turn.to_analysis[0].kind.value, turn.to_analysis[0].args())
                if turn.to_analysis
                else None
            )
            if got != want:
                wrong.append((question.kind.value, text, got))
    assert len(texts) >= 60  # the wordings really vary
    assert len(wrong) <= 0.03 * 25 * len(QUESTIONS), wrong
