"""One dialog: the modules wired into a pipeline, with the log of every act.

:class:`DialogSession` is what the CLI, the service and the simulated person drive. It is
synchronous and holds no thread; :mod:`dialog.runner` adds input/output with barge-in.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from bus.acts import ActKind, DialogAct
from dialog.action_manager import ActionManager, ManagerConfig
from dialog.contextualizer import Contextualizer
from dialog.grammar import DEFAULT_GRAMMAR, Grammar
from dialog.interpreter import Interpretation, Interpreter
from dialog.iu import Edit, EditType, Module, Pipeline
from dialog.modules import (
    ActionManagerModule,
    ContextualizerModule,
    InterpreterModule,
    SpeechRecognizerModule,
    TypedRecognizerModule,
    VocalizerModule,
)
from dialog.payloads import (
    AnalysisActs,
    AudioChunk,
    Delivered,
    GiveUp,
    SayAct,
    TextLine,
    ToAnalysis,
    UserAct,
)
from dialog.recognizer import SpeechRecognizer
from dialog.vocalizer import Utterance, Vocalizer


@dataclass(frozen=True)
class LogEntry:
    """One act of either side, as written to the JSON-lines log.

    Attributes:
        t: seconds since the session started.
        speaker: ``robot`` or ``user``.
        text: what was said or typed (for the robot: the words delivered; cut-offs end "…").
        act: the act kind (for the user: the contextualized act; ``NotUnderstood`` if none).
        args: the act's arguments.
    """

    t: float
    speaker: str
    text: str
    act: str
    args: dict[str, Any]
    dialog_act: DialogAct | None = field(default=None, repr=False, compare=False)
    t_unix: float = field(default=0.0, repr=False, compare=False)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of the log line."""
        return {
            "t": round(self.t, 4),
            "speaker": self.speaker,
            "text": self.text,
            "act": self.act,
            "args": self.args,
        }


@dataclass
class Turn:
    """The outcome of one user utterance.

    Attributes:
        user: the contextualized act (None: not understood).
        text: the words heard.
        interp: the interpretation.
        to_analysis: acts for the scene analysis (ids).
        utterances: what the robot says right away (clarification, re-prompt).
        gave_up: the dialog gave up on the question.
    """

    user: DialogAct | None
    text: str
    interp: Interpretation | None
    to_analysis: list[DialogAct] = field(default_factory=list)
    utterances: list[Utterance] = field(default_factory=list)
    gave_up: bool = False


class DialogSession:
    """The incremental dialog pipeline of one conversation.

    Args:
        grammar: the domain grammar.
        manager: action-manager settings.
        speech: a speech recogniser for :meth:`hear_audio` (None: typed input only).
        clock: seconds, for the log.
    """

    def __init__(
        self,
        grammar: Grammar = DEFAULT_GRAMMAR,
        manager: ManagerConfig | None = None,
        speech: SpeechRecognizer | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.clock = clock
        self.t0 = clock()
        self.contextualizer = Contextualizer()
        self.manager = ActionManager(manager)
        self.interpreter = Interpreter(grammar)
        modules: list[Module] = [
            TypedRecognizerModule(),
            InterpreterModule(self.interpreter),
            ContextualizerModule(self.contextualizer),
            ActionManagerModule(self.manager),
            VocalizerModule(Vocalizer(grammar)),
        ]
        self.speech = speech
        if speech is not None:
            modules.append(SpeechRecognizerModule(speech))
        self.edits: list[Edit] = []
        self.pipeline = Pipeline(modules, taps=[self.edits.append])
        self.log: list[LogEntry] = []
        self.listeners: list[Callable[[LogEntry], None]] = []

    def _log(self, speaker: str, text: str, act: DialogAct | None) -> None:
        entry = LogEntry(
            t=self.clock() - self.t0,
            speaker=speaker,
            text=text,
            act=act.kind.value if act is not None else "NotUnderstood",
            args=act.args() if act is not None else {},
            dialog_act=act,
            t_unix=time.time(),
        )
        self.log.append(entry)
        for f in self.listeners:
            f(entry)

    @staticmethod
    def _utterances(out: Iterable[Edit]) -> list[Utterance]:
        return [e.iu.payload for e in out if isinstance(e.iu.payload, Utterance)]

    def from_analysis(self, acts: Iterable[DialogAct]) -> list[Utterance]:
        """Acts of the scene analysis → what the robot says (not yet delivered)."""
        out = self.pipeline.push([Edit(EditType.ADD, _iu(AnalysisActs(tuple(acts))))])
        return self._utterances(out)

    def say(self, acts: Iterable[DialogAct]) -> list[Utterance]:
        """Surface acts → utterances (bypassing the analysis; e.g. a final thank-you)."""
        out = self.pipeline.push([Edit(EditType.ADD, _iu(SayAct(a))) for a in acts])
        return self._utterances(out)

    def delivered(self, utterance: Utterance, words_delivered: int | None = None) -> None:
        """Report how much of ``utterance`` was said (None: all of it); logs the robot act."""
        n = len(utterance.words) if words_delivered is None else words_delivered
        self.pipeline.push([Edit(EditType.ADD, _iu(Delivered(utterance, n)))])
        if self.speech is not None:
            # listen with the grammar of the answers to the question just asked
            kind = utterance.act.kind if utterance.act is not None else None
            self.speech.expect(kind if kind in _QUESTIONS else None)
        text = utterance.text
        if n < len(utterance.words):
            text = " ".join(utterance.words[:n]) + " …"
        self._log("robot", text, utterance.act)

    def _turn(self, out: list[Edit]) -> Turn:
        user = next(
            (e.iu.payload for e in self.edits[::-1] if isinstance(e.iu.payload, UserAct)), None
        )
        assert user is not None, "the pipeline produced no user act"
        self._log("user", user.text, user.act)
        return Turn(
            user=user.act,
            text=user.text,
            interp=user.interp,
            to_analysis=[e.iu.payload.act for e in out if isinstance(e.iu.payload, ToAnalysis)],
            utterances=self._utterances(out),
            gave_up=any(isinstance(e.iu.payload, GiveUp) for e in out),
        )

    def hear_text(self, text: str) -> Turn:
        """One typed line → the turn (interpreted word by word)."""
        self.edits.clear()
        out = self.pipeline.push([Edit(EditType.ADD, _iu(TextLine(text)))])
        return self._turn(out)

    def hear_audio(self, chunks: Iterable[bytes]) -> Turn:
        """One spoken utterance as 16 kHz int16 PCM chunks → the turn."""
        self.edits.clear()
        out: list[Edit] = []
        for c in chunks:
            out += self.pipeline.push([Edit(EditType.ADD, _iu(AudioChunk(c)))])
        out += self.pipeline.push([Edit(EditType.ADD, _iu(AudioChunk(b"", end=True)))])
        return self._turn(out)

    def no_answer(self) -> None:
        """Log that the person said nothing before the timeout."""
        self._log("user", "", DialogAct(ActKind.NO_ANSWER, speaker="user"))


_QUESTIONS = frozenset({ActKind.CHECK_SCENE, ActKind.REQUEST_RESEGMENT, ActKind.REQUEST_MERGE})


def _iu(payload: Any) -> Any:
    from dialog.iu import IU

    return IU(payload, "input")
