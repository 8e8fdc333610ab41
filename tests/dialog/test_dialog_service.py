"""The dialog service over zenoh loopback: robot act in, the person's act out."""

from __future__ import annotations

import time

import pytest

from bus.acts import ActKind, DialogAct, ObjectRef
from bus.dialog_msgs import AskReply, AskRequest
from bus.keys import Node, key
from bus.node import wait_for
from bus.rpc import call
from dialog.runner import ScriptChannel
from dialog.service import DialogService

SCENE = [ObjectRef(id=1, color="green"), ObjectRef(id=2, color="yellow")]


def test_ask_over_the_bus(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    channel = ScriptChannel(["no there are three objects", "No, the yellow one!", None])
    service = DialogService(channel)
    with service.serve(a):
        wait_for(b, [Node.DIALOG], timeout_s=5.0)
        time.sleep(0.2)
        ask = key(Node.DIALOG, "ask")
        reply = call(
            b,
            ask,
            AskRequest(DialogAct(ActKind.CHECK_SCENE, nobjects=2), SCENE),
            AskReply,
            timeout_s=20.0,
        )
        got = reply.answer
        assert (got.kind, got.nobjects, got.speaker) == (ActKind.ASSERT_SCENE, 3, "user")
        assert [(s.speaker, s.text) for s in reply.said] == [
            ("robot", "I think there are two objects."),
            ("user", "no there are three objects"),
        ]
        got = call(
            b,
            ask,
            AskRequest(DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1), nobjects=2)),
            AskReply,
            timeout_s=20.0,
        ).answer
        assert got.kind == ActKind.ASSERT_RESEGMENT and got.object == ObjectRef(id=2)
        assert got.text == "No, the yellow one!"
        got = call(b, ask, AskRequest(DialogAct(ActKind.REQUEST_HOLD)), AskReply, 20.0).answer
        assert got.kind == ActKind.NO_ANSWER  # nothing to answer
        got = call(
            b,
            ask,
            AskRequest(DialogAct(ActKind.CHECK_SCENE, nobjects=3), answer_timeout_s=0.05),
            AskReply,
            20.0,
        ).answer
        assert got.kind == ActKind.NO_ANSWER  # silence
    assert channel.said == [
        "I think there are two objects.",
        "So, should I split the green segment?",
        "Okay, just wait a moment.",
        "Is this correct?",
    ]


def test_the_reply_holds_every_line_and_a_give_up_is_no_answer() -> None:
    """Turns not understood and the robot's words come back; after giving up, no answer."""
    gibberish = ["flibber jabber wocky", "zorp quux blat", "glorp frob nitz", "no, three"]
    service = DialogService(ScriptChannel(gibberish))
    reply = service.handle(AskRequest(DialogAct(ActKind.CHECK_SCENE, nobjects=2), SCENE))
    assert reply.gave_up and reply.answer.kind == ActKind.NO_ANSWER
    users = [s for s in reply.said if s.speaker == "user"]
    assert [s.text for s in users] == gibberish[:3]
    assert all(s.act is None for s in users)  # not understood, with the person's words
    robot = [s.text for s in reply.said if s.speaker == "robot"]
    assert robot[0] == "I think there are two objects." and len(robot) >= 4
    assert all(s.t_unix > 0 for s in reply.said)
    assert not any("thank" in t.lower() for t in robot)


def test_ask_reply_round_trips_with_a_turn_not_understood() -> None:
    from bus.codec import decode, encode
    from bus.dialog_msgs import SaidTurn

    reply = AskReply(
        DialogAct(ActKind.NO_ANSWER, speaker="user"),
        [
            SaidTurn("robot", "Is this correct?", DialogAct(ActKind.CHECK_SCENE), 1.0),
            SaidTurn("user", "zorp", None, 2.0),
        ],
        gave_up=True,
    )
    back = decode(encode(reply), AskReply)
    assert back == reply and back.said[1].act is None


@pytest.mark.slow
def test_a_merge_with_a_colour_not_seen_asks_about_the_segment_it_does_see() -> None:
    scene = [ObjectRef(id=1, color="green", place="leftmost"), ObjectRef(id=2, color="yellow")]
    for line in ("the purple and the green are one object", "merge the green and the purple"):
        service = DialogService(ScriptChannel([line, "yes"]))
        reply = service.handle(
            AskRequest(DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1)), scene)
        )
        robot = [s.text for s in reply.said if s.speaker == "robot"]
        assert robot[1:] == [
            "Sorry, I do not see the purple segment.",
            "Are the green segment and the yellow segment one object?",
        ]
        assert reply.answer.kind == ActKind.ASSERT_MERGE
        assert sorted(o.id for o in reply.answer.objects if o.id is not None) == [1, 2]


def test_a_colour_not_seen_and_two_of_a_colour_are_clarifying_questions() -> None:
    scene = [ObjectRef(id=1, color="green", place="leftmost"), ObjectRef(id=2, color="yellow")]
    service = DialogService(ScriptChannel(["no, the purple one", "yes"]))
    reply = service.handle(
        AskRequest(DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=1)), scene)
    )
    assert "I don't see the purple segment — do you mean the yellow segment?" in [
        s.text for s in reply.said
    ]
    two = [
        ObjectRef(id=1, color="blue", place="leftmost"),
        ObjectRef(id=2, color="blue", place="rightmost"),
        ObjectRef(id=3, color="green", place="middle"),
    ]
    service = DialogService(ScriptChannel(["no, the blue one", "the left one"]))
    reply = service.handle(
        AskRequest(DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=3)), two)
    )
    assert "Which one do you mean, the leftmost blue segment or the rightmost blue segment?" in [
        s.text for s in reply.said
    ]
    assert reply.answer.kind == ActKind.ASSERT_RESEGMENT and reply.answer.object == ObjectRef(id=1)
