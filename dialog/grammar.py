"""The domain grammar: phrases that both the interpreter and the vocalizer use.

A phrase maps a word pattern to a typed concept (:mod:`dialog.concepts`). Pattern syntax::

    word            a word (lower case; "," "." "?" "!" are punctuation: said, never parsed)
    (a b | c)       alternatives; the first one is the one the vocalizer says
    [a b]           optional; skipped by the vocalizer
    [+a b | c]      optional; said by the vocalizer (its first alternative)
    {name:Type}     a slot: any phrase whose concept type is ``Type`` or inherits from it;
                    inside [...] the slot is optional, and the vocalizer says the bracket
                    exactly when the concept has that argument

Parsing a slot of type ``Color`` accepts every phrase of ``Red``, ``Green``… — the concept
inheritance does the work. :meth:`Grammar.to_jsgf` writes the same phrases as a JSGF grammar
for pocketsphinx, so speech recognition and typed input share one vocabulary.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from functools import cached_property

from bus.errors import ConfigError
from dialog.concepts import ONTOLOGY, Concept, isa, number
from dialog.patterns import PUNCTUATION, Alt, Elem, Opt, Phrase, Slot, Tok, parse_pattern, slots_of
from dialog.phrases import DOMAIN_PHRASES, SPEECH_EXCLUDED
from dialog.tokens import FILLERS, tokenize

__all__ = [
    "DEFAULT_GRAMMAR",
    "DOMAIN_PHRASES",
    "FILLERS",
    "PUNCTUATION",
    "SPEECH_EXCLUDED",
    "Alt",
    "Elem",
    "Grammar",
    "Opt",
    "Phrase",
    "Slot",
    "Tok",
    "parse_pattern",
    "say_number",
    "tokenize",
]


class Grammar:
    """An indexed set of phrases.

    Args:
        phrases: the phrases, in order of preference for generation.
    """

    def __init__(self, phrases: Sequence[Phrase] = DOMAIN_PHRASES) -> None:
        self.phrases = tuple(phrases)
        for ph in self.phrases:
            if ph.kind not in ONTOLOGY:
                raise ConfigError(f"phrase {ph.pattern!r}: unknown concept type {ph.kind!r}")
            _ = ph.elems
        self._by_type: dict[str, tuple[Phrase, ...]] = {}

    def phrases_of(self, kind: str) -> tuple[Phrase, ...]:
        """Every phrase whose concept type is ``kind`` or inherits from it."""
        got = self._by_type.get(kind)
        if got is None:
            got = tuple(p for p in self.phrases if isa(p.kind, kind))
            self._by_type[kind] = got
        return got

    @cached_property
    def user_phrases(self) -> tuple[Phrase, ...]:
        """The phrases a person may say at top level."""
        return tuple(p for p in self.phrases if p.user)

    @cached_property
    def vocabulary(self) -> frozenset[str]:
        """Every word of every pattern (punctuation excluded)."""
        return self.words_of(self.phrases)

    def words_of(self, phrases: Iterable[Phrase]) -> frozenset[str]:
        """Every word of these phrases' patterns (punctuation excluded)."""
        words: set[str] = set()

        def walk(elems: Iterable[Elem]) -> None:
            for e in elems:
                if isinstance(e, Tok) and e.word not in PUNCTUATION:
                    words.add(e.word)
                elif isinstance(e, Alt):
                    for o in e.options:
                        walk(o)
                elif isinstance(e, Opt):
                    for o in e.body.options:
                        walk(o)

        for p in phrases:
            walk(p.elems)
        return frozenset(words)

    # ------------------------------------------------------------------ generation

    def generate(self, concept: Concept) -> list[str]:
        """The words (and punctuation tokens) that say ``concept``.

        Raises:
            ConfigError: no phrase of the grammar says this concept with these arguments.
        """
        args = dict(concept.args)
        for ph in self.phrases:
            if ph.kind != concept.kind or not ph.generate:
                continue
            if any(args.get(k) != v for k, v in ph.fixed.items()):
                continue
            free = set(args) - set(ph.fixed)
            if ph.required_slots <= free <= ph.all_slots:
                out = self._gen_seq(ph.elems, args)
                if out is not None:
                    return out
        raise ConfigError(f"the grammar has no phrase that says {concept}")

    def _gen_seq(
        self, elems: Sequence[Elem], args: Mapping[str, Concept | int]
    ) -> list[str] | None:
        out: list[str] = []
        for e in elems:
            if isinstance(e, Tok):
                out.append(e.word)
            elif isinstance(e, Slot):
                val = args.get(e.name)
                if not isinstance(val, Concept):
                    return None
                out.extend(self.generate(val))
            elif isinstance(e, Alt):
                got = self._gen_alt(e, args)
                if got is None:
                    return None
                out.extend(got)
            else:
                names = {s.name for s, _ in slots_of([e])}
                if names:
                    if names <= set(args):
                        got = self._gen_alt(e.body, args)
                        if got is None:
                            return None
                        out.extend(got)
                elif e.say:
                    got = self._gen_alt(e.body, args)
                    if got is not None:
                        out.extend(got)
        return out

    def _gen_alt(self, alt: Alt, args: Mapping[str, Concept | int]) -> list[str] | None:
        for option in alt.options:
            names = {s.name for s, _ in slots_of(option)}
            if names <= set(args):
                got = self._gen_seq(option, args)
                if got is not None:
                    return got
        return None

    # ------------------------------------------------------------------ JSGF

    def to_jsgf(
        self,
        known_words: Iterable[str] | None = None,
        name: str = "interseg",
        max_alternatives: int | None = None,
        kinds: Iterable[str] | None = None,
        exclude: Iterable[str] = (),
        others_weight: float | None = None,
        prefix_weight: float | None = None,
    ) -> str:
        """The user phrases as a JSGF grammar for speech recognition.

        The public rule ``<utterance>`` is an optional yes / no followed by one phrase (or a
        yes / no alone): the shape of nearly every answer, and a small enough search graph
        for real-time decoding. Typed input is not limited this way.

        Args:
            known_words: the recogniser's dictionary; words outside it (digits, rare
                spellings) are left out of the grammar. None keeps every alphabetic word.
            name: the grammar name.
            max_alternatives: keep only the first alternatives of each choice in a phrase
                (the common wordings come first): a smaller search graph is faster and
                confuses fewer similar words. None keeps all.
            kinds: keep only the content phrases whose concept type is or inherits from one
                of these (the answers expected in a dialog state); yes / no stay. None keeps
                every content phrase.
            exclude: alternatives (their words joined by spaces, e.g. ``"split it"``;
                a single word drops the alternatives that are that word) left out of the
                speech grammar: synonyms and homophones of a kept wording ("nope" beside
                "no", "right most" beside "rightmost") that the recogniser confuses with it
                for no gain in meaning.
            others_weight: with ``kinds``, keep the other content phrases too, each
                weighted by this against 1 for an expected one: the answers expected in
                the dialog state are preferred, an unexpected one can still be heard.
                None leaves the others out.
            prefix_weight: weight (JSGF) of a yes / no said before a content phrase,
                against 1 for the yes / no alone and for the content phrase alone. None:
                an unweighted optional prefix.
        """
        w = _JsgfWriter(known_words, exclude, max_alternatives)
        wanted = tuple(kinds) if kinds is not None else None
        spoken = [p for p in self.user_phrases if p.speech]
        contents = [p for p in spoken if not isa(p.kind, "Feedback") and p.kind != "Editing"]
        content = w.alts(
            p for p in contents if wanted is None or any(isa(p.kind, k) for k in wanted)
        )
        content_rule = " | ".join(content)
        if wanted is not None and others_weight is not None:
            others = [a for a in w.alts(contents) if a not in content]
            content_rule = " | ".join(
                [f"/1/ {a}" for a in content] + [f"/{others_weight:g}/ {a}" for a in others]
            )
            content += others
        feedback = w.alts(p for p in spoken if isa(p.kind, "Feedback"))
        top = "<feedback> | [ <feedback> ] <content>" if content else "<feedback>"
        if content and prefix_weight is not None:
            top = f"/1/ <feedback> | /{prefix_weight:g}/ <feedback> <content> | /1/ <content>"
        rules = [
            f"public <utterance> = {top} ;",
            *([f"<content> = {content_rule} ;"] if content else []),
            f"<feedback> = {' | '.join(feedback)} ;",
        ]
        done: set[str] = set()
        while w.used_types - done:
            t = sorted(w.used_types - done)[0]
            done.add(t)
            body = w.alts(p for p in self.phrases_of(t) if p.speech)
            rules.append(f"<{t.lower()}> = {' | '.join(body) if body else '<VOID>'} ;")
        return f"#JSGF V1.0;\ngrammar {name};\n" + "\n".join(rules) + "\n"


class _JsgfWriter:
    """Phrase patterns → JSGF rule bodies, with the words the recogniser knows.

    Args:
        known_words: the recogniser's dictionary (None: every alphabetic word).
        exclude: alternatives (words joined by spaces) left out.
        max_alternatives: keep only the first alternatives of each choice (None: all).
    """

    def __init__(
        self,
        known_words: Iterable[str] | None,
        exclude: Iterable[str],
        max_alternatives: int | None,
    ) -> None:
        self.known = set(known_words) if known_words is not None else None
        self.dropped = frozenset(exclude)
        self.max_alternatives = max_alternatives
        #: the slot types the rules written so far refer to (each needs a rule of its own)
        self.used_types: set[str] = set()

    def ok(self, word: str) -> bool:
        """Whether ``word`` can be in the speech grammar."""
        if word in PUNCTUATION or not re.fullmatch(r"[a-z']+", word):
            return False
        return self.known is None or word in self.known

    def seq(self, elems: Sequence[Elem]) -> str | None:
        """A sequence of pattern elements; None when a required word cannot be said."""
        parts: list[str] = []
        for e in elems:
            if isinstance(e, Tok):
                if e.word in PUNCTUATION:
                    continue
                if not self.ok(e.word):
                    return None
                parts.append(e.word)
            elif isinstance(e, Slot):
                self.used_types.add(e.type)
                parts.append(f"<{e.type.lower()}>")
            elif isinstance(e, Alt):
                got = self.alt(e)
                if got is None:
                    return None
                parts.append(got)
            else:
                got = self.alt(e.body)
                if got is not None:
                    parts.append(f"[ {got} ]")
        return " ".join(parts) if parts else None

    def alt(self, alt: Alt) -> str | None:
        """A choice: its alternatives that can be said and are not excluded."""
        opts = [s for s in (self.seq(o) for o in alt.options) if s and s not in self.dropped]
        if self.max_alternatives is not None:
            opts = opts[: self.max_alternatives]
        if not opts:
            return None
        return opts[0] if len(opts) == 1 else "( " + " | ".join(opts) + " )"

    def alts(self, phrases: Iterable[Phrase]) -> list[str]:
        """Each phrase's rule body, without repeats, in order."""
        out: list[str] = []
        for p in phrases:
            got = self.seq(p.elems)
            if got and got not in out:
                out.append(got)
        return out


def say_number(n: int) -> Concept:
    """The ``Number`` concept for ``n`` (vocalizer helper)."""
    return number(n)


DEFAULT_GRAMMAR = Grammar()
