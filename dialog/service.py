"""The dialog service on the bus: ``interseg/<robot>/dialog/ask``.

The scene analysis (or a behaviour tree leaf) sends an :class:`~bus.dialog_msgs.AskRequest`
holding one of its acts; the service says it to the person through a channel (typed or
spoken) and replies (:class:`~bus.dialog_msgs.AskReply`) with the person's contextualized act,
segments named by id — or ``NoAnswer`` when nobody answers in time, when the dialog gives up,
or at once for acts that need no answer (``RequestHold``, ``ConfirmScene``, ``Scene``) — and
every line said on the way: the robot's words, the turns it did not understand, its
clarifying questions.
"""

from __future__ import annotations

import logging
import threading

import zenoh

from bus.acts import ActKind, DialogAct
from bus.dialog_msgs import AskReply, AskRequest, SaidTurn
from bus.keys import DEFAULT_ROBOT, Node
from bus.node import NodeHandle
from dialog.runner import Channel
from dialog.session import DialogSession, Turn

log = logging.getLogger(__name__)

ASK = "ask"
QUESTION_KINDS = frozenset({ActKind.CHECK_SCENE, ActKind.REQUEST_RESEGMENT, ActKind.REQUEST_MERGE})


class DialogService:
    """Handles ``ask`` requests with one dialog session and one channel.

    Args:
        channel: how to talk to the person.
        session: the dialog session (a new one by default).
        max_exchanges: person turns per request (clarifications, re-prompts) before
            replying ``NoAnswer``.
    """

    def __init__(
        self, channel: Channel, session: DialogSession | None = None, max_exchanges: int = 5
    ) -> None:
        self.channel = channel
        self.session = session if session is not None else DialogSession()
        self.max_exchanges = max_exchanges
        self._lock = threading.Lock()

    def _say(self, utterances: list) -> None:  # type: ignore[type-arg]
        for u in utterances:
            n = self.channel.say(u)
            self.session.delivered(u, n)
            if n < len(u.words):
                break

    def handle(self, req: AskRequest) -> AskReply:
        """Say ``req.act``; reply with the person's act (or ``NoAnswer``) and what was said."""
        with self._lock:
            start = len(self.session.log)
            answer, gave_up = self._exchange(req)
            said = [
                SaidTurn(e.speaker, e.text, e.dialog_act, e.t_unix)
                for e in self.session.log[start:]
            ]
            return AskReply(answer, said, gave_up)

    def _exchange(self, req: AskRequest) -> tuple[DialogAct, bool]:
        none = DialogAct(ActKind.NO_ANSWER, speaker="user")
        if req.scene:
            self.session.from_analysis([DialogAct(ActKind.SCENE, objects=req.scene)])
        self._say(self.session.from_analysis([req.act]))
        if req.act.kind not in QUESTION_KINDS:
            return none, False
        for _ in range(self.max_exchanges):
            got = self.channel.listen(self.session, req.answer_timeout_s)
            if not isinstance(got, Turn):  # silence or end of input
                self.session.no_answer()
                return none, False
            self._say(got.utterances)
            if got.gave_up:
                # "sorry, I will leave it as it is": the question is closed, unanswered
                return none, True
            if got.to_analysis:
                act = got.to_analysis[0]
                act.speaker = "user"
                return act, False
        return none, False

    def serve(self, session: zenoh.Session, robot: str = DEFAULT_ROBOT) -> NodeHandle:
        """Declare the dialog node and serve ``ask`` on it; close the handle to stop."""
        node = NodeHandle(session, Node.DIALOG, robot)
        node.serve(ASK, self.handle, AskRequest)
        return node
