"""Where the threads live: input readers, streaming output with barge-in, the module runner,
and the conversation loop between a dialog session and a scene analysis.

- :class:`LineSource` reads lines (stdin, a script) on a thread, time-stamped, so output can
  notice a line typed while the robot's words are still streaming (text barge-in).
- :class:`TextChannel` streams the robot's words and stops at such a line.
- :class:`VoiceChannel` speaks with espeak-ng and listens on a microphone; speech heard
  during playback stops it (voice barge-in).
- :class:`ThreadedRunner` runs incremental modules each on its own thread.
- :func:`converse` is the dialog loop of Fig. 3.

Over 500 lines because it is the one module of the dialog with threads: the readers, the
channels and the loop that drives them share that machinery, kept in one place.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, TextIO

import numpy as np

from bus.acts import ActKind, DialogAct
from dialog.console import CONSOLE
from dialog.contextualizer import QUESTION_KINDS
from dialog.iu import Edit, Module
from dialog.recognizer import SAMPLE_RATE_HZ, SpeechRecognizer
from dialog.session import DialogSession, Turn
from dialog.speech import is_speech
from dialog.vocalizer import Utterance

log = logging.getLogger(__name__)


class _Eof:
    """End of input."""


EOF = _Eof()


class LineSource:
    """Lines from a text stream, read on a daemon thread, each with its arrival time.

    Args:
        stream: where to read lines from.
        clock: seconds.
    """

    def __init__(self, stream: TextIO, clock: Callable[[], float] = time.monotonic) -> None:
        self._q: queue.Queue[tuple[float, str | _Eof]] = queue.Queue()
        self._clock = clock
        self._head: tuple[float, str | _Eof] | None = None
        self._thread = threading.Thread(
            target=self._read, args=(stream,), daemon=True, name="dialog-input"
        )
        self._thread.start()

    def _read(self, stream: TextIO) -> None:
        try:
            for line in stream:
                self._q.put((self._clock(), line.rstrip("\n")))
        except (OSError, ValueError):
            log.debug("input stream closed", exc_info=True)
        self._q.put((self._clock(), EOF))

    def _peek(self, timeout_s: float | None) -> tuple[float, str | _Eof] | None:
        if self._head is None:
            try:
                self._head = (
                    self._q.get(timeout=timeout_s) if timeout_s != 0 else self._q.get_nowait()
                )
            except queue.Empty:
                return None
        return self._head

    def arrived_after(self, t: float) -> bool:
        """Whether a line (not end of input) is waiting that arrived after time ``t``."""
        head = self._peek(0)
        return head is not None and not isinstance(head[1], _Eof) and head[0] > t

    def get(self, timeout_s: float | None) -> str | _Eof | None:
        """The next line, :data:`EOF`, or None after ``timeout_s`` of silence."""
        head = self._peek(timeout_s)
        if head is None:
            return None
        self._head = None
        return head[1]


class Channel(Protocol):
    """How the robot talks to the person and hears back."""

    def say(self, utterance: Utterance) -> int:
        """Deliver the utterance; return the number of words said before any barge-in."""
        ...

    def listen(self, session: DialogSession, timeout_s: float) -> Turn | _Eof | None:
        """The person's next turn, :data:`EOF` at the end of input, None on silence."""
        ...


class TextChannel:
    """Robot lines printed as ``robot: …``, streamed word by word; typed replies.

    A line typed while the words stream cuts the rest off (text barge-in).

    Args:
        out: where robot lines go.
        source: typed input.
        word_delay_s: pause between streamed words (0: print whole lines).
        echo_user: print ``user: …`` for each line read (for scripted sessions).
    """

    def __init__(
        self, out: TextIO, source: LineSource, word_delay_s: float = 0.0, echo_user: bool = False
    ) -> None:
        self.out = out
        self.source = source
        self.word_delay_s = word_delay_s
        self.echo_user = echo_user

    def say(self, utterance: Utterance) -> int:
        """See :class:`Channel`."""
        t0 = time.monotonic()
        if self.word_delay_s <= 0:
            CONSOLE.line(self.out, f"robot: {utterance.text}")
            return len(utterance.words)
        with CONSOLE.streaming():  # progress lines wait until the line is out
            self.out.write("robot:")
            said = 0
            for w in utterance.words:
                if self.source.arrived_after(t0):
                    self.out.write(" …\n")
                    self.out.flush()
                    return said
                self.out.write(" " + ("I" if w == "i" else w))
                self.out.flush()
                said += 1
                time.sleep(self.word_delay_s)
            self.out.write("\n")
            self.out.flush()
        return said

    def listen(self, session: DialogSession, timeout_s: float) -> Turn | _Eof | None:
        """See :class:`Channel`."""
        line = self.source.get(timeout_s)
        if line is None or isinstance(line, _Eof):
            return line
        if self.echo_user:
            CONSOLE.line(self.out, f"user: {line}")
        return session.hear_text(line)


PRE_ROLL_CHUNKS = 8
"""Microphone chunks (~30 ms each) kept from before speech was detected."""


class AudioOut(Protocol):
    """A loudspeaker: :class:`dialog.speech.SpeechOutput` or a recorded stand-in."""

    def start(self, text: str, n_words: int) -> None: ...
    def playing(self) -> bool: ...
    def fraction_said(self) -> float: ...
    def stop(self) -> None: ...


class AudioIn(Protocol):
    """A microphone: :class:`dialog.speech.Microphone` or recordings; ``read`` raises
    EOFError when a recorded input is over."""

    def read(self) -> bytes: ...


class VoiceChannel:
    """espeak-ng out, microphone + pocketsphinx in; speech during playback stops it.

    Args:
        output: the speech output.
        mic: the microphone.
        recognizer: pocketsphinx over the domain grammar.
        out: where robot lines are also printed.
        silence_end_s: silence that ends an utterance.
    """

    def __init__(
        self,
        output: AudioOut,
        mic: AudioIn,
        recognizer: SpeechRecognizer,
        out: TextIO,
        silence_end_s: float = 0.8,
    ) -> None:
        self.output = output
        self.mic = mic
        self.recognizer = recognizer
        self.out = out
        self.silence_end_s = silence_end_s
        self._barged: list[bytes] = []

    def say(self, utterance: Utterance) -> int:
        """See :class:`Channel`."""
        CONSOLE.line(self.out, f"robot: {utterance.text}")
        self.output.start(utterance.text, len(utterance.words))
        loud = 0
        recent: list[bytes] = []  # the onset of a barge-in, kept for the decoder
        while self.output.playing():
            try:
                chunk = self.mic.read()
            except EOFError:
                break
            recent = [*recent[-(PRE_ROLL_CHUNKS - 1) :], chunk]
            loud = loud + 1 if is_speech(chunk) else 0
            if loud >= 3:  # ~90 ms of speech: the person is talking over the robot
                frac = self.output.fraction_said()
                self.output.stop()
                self._barged = recent
                return int(frac * len(utterance.words))
        return len(utterance.words)

    def listen(self, session: DialogSession, timeout_s: float) -> Turn | _Eof | None:
        """See :class:`Channel`."""
        got = self.record(timeout_s)
        if not isinstance(got, list):
            return got
        turn = session.hear_audio(got)
        CONSOLE.line(self.out, f"user: {turn.text}")
        return turn

    def prompt(self, text: str) -> None:
        """Say a line that is no dialog act (an enrolment prompt) and let it finish."""
        CONSOLE.line(self.out, f"robot: {text}")
        self.output.start(text, len(text.split()))
        while self.output.playing():
            try:
                self.mic.read()
            except EOFError:
                return

    def record(self, timeout_s: float) -> list[bytes] | _Eof | None:
        """One utterance as PCM chunks (from its onset to ``silence_end_s`` of quiet).

        Returns:
            The chunks, :data:`EOF` at the end of input, or None after ``timeout_s`` without
            speech.
        """
        chunks = list(self._barged)
        self._barged = []
        t0 = time.monotonic()
        heard = bool(chunks)
        quiet_s = 0.0  # audio time since the last speech chunk
        before: list[bytes] = []  # quiet just before the speech starts (pre-roll)
        while True:
            try:
                c = self.mic.read()
            except EOFError:
                if heard:
                    break
                return EOF
            if is_speech(c):
                if not heard:
                    chunks.extend(before)
                heard = True
                quiet_s = 0.0
            else:
                quiet_s += len(c) / 2 / SAMPLE_RATE_HZ
            if heard:
                chunks.append(c)
                if quiet_s > self.silence_end_s:
                    break
            elif time.monotonic() - t0 > timeout_s:
                return None
            else:
                before = [*before[-(PRE_ROLL_CHUNKS - 1) :], c]
        return chunks


def enrol_speaker(channel: VoiceChannel, prompts: Sequence[str], timeout_s: float) -> bool:
    """Supervised speaker adaptation before a spoken session: the person reads the prompts.

    Each prompt is said, one utterance is recorded after it, and the recognizer estimates
    its MLLR transform from the recordings and the prompts' words
    (:meth:`SpeechRecognizer.enrol`). Silence or the end of input stops the enrolment and
    the session goes on with the plain model.

    Returns:
        Whether the recognizer is now adapted to this person.
    """
    from dialog.grammar import tokenize

    channel.prompt(f"Before we start, please read {len(prompts)} sentences after me.")
    heard: list[tuple[np.ndarray, Sequence[str]]] = []
    for text in prompts:
        channel.prompt(f"Please say: {text}.")
        got = channel.record(timeout_s)
        if not isinstance(got, list):
            log.warning(
                "enrolment stopped after %d of %d prompts: no answer", len(heard), len(prompts)
            )
            return False
        samples = np.frombuffer(b"".join(got), dtype=np.int16)
        channel.out.write(f"user: ({len(samples) / SAMPLE_RATE_HZ:.1f} s read)\n")
        heard.append((samples, tokenize(text)))
    adapted = channel.recognizer.enrol(heard)
    if not adapted:
        log.warning("enrolment gave no speaker adaptation; going on with the plain model")
    channel.prompt("Thank you.")
    return adapted


class ThreadedRunner:
    """Runs modules each on its own thread; edits flow between them through queues.

    Edits no module takes go to :attr:`output`.

    Args:
        modules: the modules.
    """

    def __init__(self, modules: Sequence[Module]) -> None:
        self.modules = list(modules)
        self.output: queue.Queue[Edit] = queue.Queue()
        self._inboxes: list[queue.Queue[Edit | None]] = [queue.Queue() for _ in self.modules]
        self._busy = 0
        self._lock = threading.Condition()
        self._threads = [
            threading.Thread(target=self._run, args=(k,), daemon=True, name=f"iu-{m.name}")
            for k, m in enumerate(self.modules)
        ]
        for t in self._threads:
            t.start()

    def _route(self, edit: Edit) -> None:
        targets = [k for k, m in enumerate(self.modules) if m.accepts(edit)]
        if not targets:
            self.output.put(edit)
            return
        with self._lock:
            self._busy += len(targets)
        for k in targets:
            self._inboxes[k].put(edit)

    def _run(self, k: int) -> None:
        module = self.modules[k]
        inbox = self._inboxes[k]
        while True:
            edit = inbox.get()
            if edit is None:
                return
            try:
                for e in module.process(edit):
                    self._route(e)
            except Exception:
                log.exception("module %s failed on %s", module.name, type(edit.iu.payload))
            finally:
                with self._lock:
                    self._busy -= 1
                    self._lock.notify_all()

    def push(self, edits: Sequence[Edit]) -> None:
        """Feed edits in (returns at once)."""
        for e in edits:
            self._route(e)

    def wait_idle(self, timeout_s: float = 5.0) -> bool:
        """Block until no module has work left; False on timeout."""
        with self._lock:
            return self._lock.wait_for(lambda: self._busy == 0, timeout=timeout_s)

    def close(self) -> None:
        """Stop the threads."""
        for inbox in self._inboxes:
            inbox.put(None)
        for t in self._threads:
            t.join(timeout=1.0)


class AnalysisPort(Protocol):
    """The scene analysis as the dialog sees it (e.g. ``perception.analysis.SceneAnalysis``)."""

    done: bool

    def start(self) -> list[DialogAct]:
        """The opening acts."""
        ...

    def handle(self, act: DialogAct) -> list[DialogAct]:
        """One user act → the analysis' next acts."""
        ...


@dataclass
class ConversationResult:
    """How a conversation ended.

    Attributes:
        confirmed: the analysis reached ConfirmScene.
        reason: ``confirmed``, ``gave_up``, ``end_of_input``, ``silence`` or ``stalled``.
        turns: user turns taken.
    """

    confirmed: bool
    reason: str
    turns: int


def _speak(session: DialogSession, channel: Channel, utterances: list[Utterance]) -> None:
    for u in utterances:
        n = channel.say(u)
        session.delivered(u, n)
        if n < len(u.words):
            break


def converse(
    session: DialogSession,
    analysis: AnalysisPort,
    channel: Channel,
    answer_timeout_s: float = 60.0,
    max_silences: int = 2,
    max_turns: int = 50,
) -> ConversationResult:
    """Talk until the person confirms the scene, the input ends, or the dialog gives up.

    Args:
        session: the dialog session.
        analysis: the scene analysis.
        channel: text or voice.
        answer_timeout_s: silence after which the question counts as unanswered.
        max_silences: unanswered questions in a row before ending.
        max_turns: hard limit on user turns.
    """
    opening = analysis.start()
    _speak(session, channel, session.from_analysis(opening))
    question = _last_question(opening)
    silences = 0
    turns = 0
    while not analysis.done and turns < max_turns:
        got = channel.listen(session, answer_timeout_s)
        if isinstance(got, _Eof):
            return ConversationResult(False, "end_of_input", turns)
        if got is None:
            silences += 1
            session.no_answer()
            if silences >= max_silences:
                _speak(session, channel, session.say([DialogAct(ActKind.NO_ANSWER)]))
                return ConversationResult(False, "silence", turns)
            _speak(
                session,
                channel,
                session.from_analysis(
                    analysis.handle(DialogAct(ActKind.NO_ANSWER, speaker="user"))
                ),
            )
            continue
        silences = 0
        turns += 1
        _speak(session, channel, got.utterances)
        if got.gave_up:
            # "sorry, I will leave it as it is": the scene stays as it is, unconfirmed, and
            # the analysis is not told a confirmation (it would thank the person)
            return ConversationResult(False, "gave_up", turns)
        for act in got.to_analysis:
            reply = analysis.handle(act)
            if question is not None and _asks_again(reply, question):
                # the question just answered, asked again with nothing changed: the analysis
                # has nothing left to try (every split proposal refused, no object found to
                # add); said again it would be answered the same way for ever
                _speak(session, channel, session.say([DialogAct(ActKind.NO_ANSWER)]))
                return ConversationResult(False, "gave_up", turns)
            _speak(session, channel, session.from_analysis(reply))
            question = _last_question(reply) or question
    if analysis.done:
        return ConversationResult(True, "confirmed", turns)
    return ConversationResult(False, "stalled", turns)


def _last_question(acts: Sequence[DialogAct]) -> DialogAct | None:
    """The last question among the analysis' acts, or None."""
    return next((a for a in reversed(acts) if a.kind in QUESTION_KINDS), None)


def _asks_again(reply: Sequence[DialogAct], question: DialogAct) -> bool:
    """Whether ``reply`` is ``question`` alone, unchanged (no new scene, no other act)."""
    return len(reply) == 1 and reply[0].kind == question.kind and reply[0].args() == question.args()


class ScriptChannel:
    """A channel that answers from a list (tests, demos): a string is typed, None is silence.

    Args:
        lines: the person's lines in order; after the last one, end of input.
    """

    def __init__(self, lines: Sequence[str | None]) -> None:
        self.lines = list(lines)
        self.said: list[str] = []

    def say(self, utterance: Utterance) -> int:
        """See :class:`Channel`."""
        self.said.append(utterance.text)
        return len(utterance.words)

    def listen(self, session: DialogSession, timeout_s: float) -> Turn | _Eof | None:
        """See :class:`Channel`."""
        if not self.lines:
            return EOF
        line = self.lines.pop(0)
        return None if line is None else session.hear_text(line)
