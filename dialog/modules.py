"""The dialog modules as incremental modules (Fig. 2 of the dialog paper).

    TextLine ─► TypedRecognizerModule ─► Word ─► InterpreterModule ─► Hypothesis
    AudioChunk ─► SpeechRecognizerModule ─┘
    Hypothesis, Delivered ─► ContextualizerModule ─► UserAct
    UserAct, AnalysisActs, Delivered ─► ActionManagerModule ─► ToAnalysis, SayAct, GiveUp
    SayAct ─► VocalizerModule ─► Utterance

Every module is a plain object with one ``process`` method; none holds a thread.
"""

from __future__ import annotations

from dialog.action_manager import ActionManager
from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter
from dialog.iu import IU, Edit, EditType, Module
from dialog.payloads import (
    AnalysisActs,
    AudioChunk,
    Delivered,
    GiveUp,
    Hypothesis,
    SayAct,
    TextLine,
    ToAnalysis,
    UserAct,
    Word,
)
from dialog.recognizer import SpeechRecognizer
from dialog.vocalizer import Utterance, Vocalizer


class TypedRecognizerModule(Module):
    """A typed line → its words, added one by one, then committed."""

    name = "recognizer"
    takes = (TextLine,)
    gives = (Word,)

    def process(self, edit: Edit) -> list[Edit]:
        """See :class:`Module`."""
        if edit.type != EditType.ADD:
            return []
        line = edit.iu
        adds = [self.add(Word(w, k), [line]) for k, w in enumerate(tokenize(line.payload.text))]
        if not adds:
            # an empty line still ends an utterance: one empty hypothesis downstream
            adds = [self.add(Word("", 0), [line])]
        return [*adds, *(self.commit(a.iu) for a in adds)]


class SpeechRecognizerModule(Module):
    """Audio chunks → words; partial hypotheses add and revoke words as they change."""

    name = "recognizer"
    takes = (AudioChunk,)
    gives = (Word,)

    def __init__(self, recognizer: SpeechRecognizer) -> None:
        self.recognizer = recognizer
        self._words: list[IU] = []

    def process(self, edit: Edit) -> list[Edit]:
        """See :class:`Module`."""
        if edit.type != EditType.ADD:
            return []
        chunk: AudioChunk = edit.iu.payload
        words = self.recognizer.feed(chunk.pcm) if chunk.pcm else []
        if chunk.end:
            words = self.recognizer.finish()
        out = self._diff(words, edit.iu)
        if chunk.end:
            if not self._words:
                e = self.add(Word("", 0), [edit.iu])
                out.append(e)
                self._words.append(e.iu)
            out.extend(self.commit(u) for u in self._words)
            self._words = []
        return out

    def _diff(self, words: list[str], source: IU) -> list[Edit]:
        keep = 0
        while (
            keep < len(self._words)
            and keep < len(words)
            and self._words[keep].payload.word == words[keep]
        ):
            keep += 1
        out = [self.revoke(u) for u in reversed(self._words[keep:])]
        self._words = self._words[:keep]
        for k in range(keep, len(words)):
            e = self.add(Word(words[k], k), [source])
            self._words.append(e.iu)
            out.append(e)
        return out


class InterpreterModule(Module):
    """Words → a :class:`Hypothesis` re-computed at every word (revoking the last one)."""

    name = "interpreter"
    takes = (Word,)
    gives = (Hypothesis,)

    def __init__(self, interpreter: Interpreter | None = None) -> None:
        self.interpreter = interpreter if interpreter is not None else Interpreter()
        self._words: list[IU] = []
        self._hyp: IU | None = None
        self._committed: set[int] = set()

    def _reinterpret(self) -> list[Edit]:
        out: list[Edit] = []
        if self._hyp is not None:
            out.append(self.revoke(self._hyp))
        words = [u.payload.word for u in self._words if u.payload.word]
        interp = self.interpreter.interpret(words)
        text = " ".join(words)
        for u in self._words[:1]:
            for g in u.grounded_in:
                if isinstance(g.payload, TextLine):
                    text = g.payload.text.strip()
        e = self.add(Hypothesis(interp, text), self._words)
        self._hyp = e.iu
        out.append(e)
        return out

    def process(self, edit: Edit) -> list[Edit]:
        """See :class:`Module`."""
        if edit.type == EditType.ADD:
            self._words.append(edit.iu)
            return self._reinterpret()
        if edit.type == EditType.REVOKE:
            self._words = [u for u in self._words if u.iid != edit.iu.iid]
            return self._reinterpret()
        self._committed.add(edit.iu.iid)
        if self._hyp is not None and all(u.iid in self._committed for u in self._words):
            done = [self.commit(self._hyp)]
            self._words, self._hyp, self._committed = [], None, set()
            return done
        return []


class ContextualizerModule(Module):
    """Committed hypotheses → the person's :class:`UserAct` in context; monitors delivery."""

    name = "contextualizer"
    takes = (Hypothesis, Delivered, AnalysisActs)
    gives = (UserAct,)

    def __init__(self, contextualizer: Contextualizer | None = None) -> None:
        self.ctx = contextualizer if contextualizer is not None else Contextualizer()

    def process(self, edit: Edit) -> list[Edit]:
        """See :class:`Module`."""
        p = edit.iu.payload
        if isinstance(p, AnalysisActs):
            self.ctx.analysis_said(p.acts)
            return []
        if isinstance(p, Delivered):
            u = p.utterance
            self.ctx.robot_said(u.act, len(u.words), p.words_delivered, u.content_end)
            return []
        if edit.type != EditType.COMMIT:
            return []
        act = self.ctx.contextualize(p.interp, p.text)
        e = self.add(UserAct(act, p.text, p.interp), [edit.iu])
        return [e, self.commit(e.iu)]


class ActionManagerModule(Module):
    """User acts and analysis acts → acts for the analysis and surface acts to say."""

    name = "action_manager"
    takes = (UserAct, AnalysisActs, Delivered)
    gives = (ToAnalysis, SayAct, GiveUp)

    def __init__(self, manager: ActionManager | None = None) -> None:
        self.am = manager if manager is not None else ActionManager()

    def process(self, edit: Edit) -> list[Edit]:
        """See :class:`Module`."""
        p = edit.iu.payload
        if isinstance(p, Delivered):
            self.am.delivered(p.utterance.act, p.words_delivered >= p.utterance.content_end)
            return []
        if isinstance(p, AnalysisActs):
            return [self.add(SayAct(a), [edit.iu]) for a in self.am.from_analysis(list(p.acts))]
        if edit.type != EditType.COMMIT:
            return []
        d = self.am.from_user(p.act)
        out = [self.add(ToAnalysis(a), [edit.iu]) for a in d.to_analysis]
        out += [self.add(SayAct(a), [edit.iu]) for a in d.to_say]
        if d.gave_up:
            out.append(self.add(GiveUp("no understandable answer"), [edit.iu]))
        return out


class VocalizerModule(Module):
    """Surface acts → :class:`~dialog.vocalizer.Utterance` (words to stream or speak)."""

    name = "vocalizer"
    takes = (SayAct,)
    gives = (Utterance,)

    def __init__(self, vocalizer: Vocalizer | None = None) -> None:
        self.voc = vocalizer if vocalizer is not None else Vocalizer()

    def process(self, edit: Edit) -> list[Edit]:
        """See :class:`Module`."""
        if edit.type != EditType.ADD:
            return []
        return [self.add(self.voc.say(edit.iu.payload.act), [edit.iu])]
