"""Grammar patterns: the word-pattern syntax and the phrase that maps a pattern to a concept.

Pattern syntax (see :mod:`dialog.grammar`)::

    word            a word (lower case; "," "." "?" "!" are punctuation: said, never parsed)
    (a b | c)       alternatives; the first one is the one the vocalizer says
    [a b]           optional; skipped by the vocalizer
    [+a b | c]      optional; said by the vocalizer (its first alternative)
    {name:Type}     a slot: any phrase whose concept type is ``Type`` or inherits from it
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType

from bus.errors import ConfigError
from dialog.concepts import ONTOLOGY, Concept

PUNCTUATION = frozenset({",", ".", "?", "!", "—"})


@dataclass(frozen=True)
class Tok:
    """One word."""

    word: str


@dataclass(frozen=True)
class Slot:
    """A typed argument slot."""

    name: str
    type: str


@dataclass(frozen=True)
class Alt:
    """Alternatives, each a sequence of elements."""

    options: tuple[tuple[Elem, ...], ...]


@dataclass(frozen=True)
class Opt:
    """An optional part; ``say`` makes the vocalizer include it."""

    body: Alt
    say: bool = False


Elem = Tok | Slot | Alt | Opt


def _tokenize_pattern(text: str) -> list[str]:
    return re.findall(r"\{[^}]*\}|\[\+|[()\[\]|]|[^\s()\[\]|{}]+", text)


def parse_pattern(text: str) -> tuple[Elem, ...]:
    """Parse a pattern string (see the module docstring) into elements.

    Raises:
        ConfigError: the pattern is malformed.
    """
    toks = _tokenize_pattern(text)
    pos = 0

    def seq(stop: set[str]) -> tuple[Elem, ...]:
        nonlocal pos
        out: list[Elem] = []
        while pos < len(toks) and toks[pos] not in stop:
            t = toks[pos]
            pos += 1
            if t == "(":
                out.append(alts(")"))
            elif t in ("[", "[+"):
                out.append(Opt(alts("]"), say=(t == "[+")))
            elif t.startswith("{"):
                name, _, typ = t[1:-1].partition(":")
                if typ not in ONTOLOGY:
                    raise ConfigError(f"pattern {text!r}: unknown slot type {typ!r}")
                out.append(Slot(name.strip(), typ.strip()))
            elif t in (")", "]", "|"):
                raise ConfigError(f"pattern {text!r}: unexpected {t!r}")
            else:
                out.append(Tok(t.lower()))
        return tuple(out)

    def alts(close: str) -> Alt:
        nonlocal pos
        options = [seq({"|", close})]
        while pos < len(toks) and toks[pos] == "|":
            pos += 1
            options.append(seq({"|", close}))
        if pos >= len(toks) or toks[pos] != close:
            raise ConfigError(f"pattern {text!r}: missing {close!r}")
        pos += 1
        return Alt(tuple(options))

    first = seq({"|"})
    if pos < len(toks) and toks[pos] == "|":
        options = [first]
        while pos < len(toks) and toks[pos] == "|":
            pos += 1
            options.append(seq({"|"}))
        result: tuple[Elem, ...] = (Alt(tuple(options)),)
    else:
        result = first
    if pos != len(toks):
        raise ConfigError(f"pattern {text!r}: unexpected {toks[pos]!r}")
    return result


def slots_of(elems: Iterable[Elem], optional: bool = False) -> list[tuple[Slot, bool]]:
    """Every slot in ``elems``, with whether it is optional (in [...] or among alternatives)."""
    out: list[tuple[Slot, bool]] = []
    for e in elems:
        if isinstance(e, Slot):
            out.append((e, optional))
        elif isinstance(e, Alt):
            for o in e.options:
                out.extend(slots_of(o, optional or len(e.options) > 1))
        elif isinstance(e, Opt):
            for o in e.body.options:
                out.extend(slots_of(o, True))
    return out


@dataclass(frozen=True)
class Phrase:
    """A pattern of words that means one concept.

    Attributes:
        kind: the concept type it produces.
        pattern: the pattern string.
        fixed: constant arguments the phrase sets (``"there is one object"`` → nobjects 1).
        weight: added to the phrase's score (ties between phrases covering the same words).
        generate: whether the vocalizer may say it.
        user: whether the person may say it (top-level phrase of the interpreter, JSGF).
        speech: whether the speech grammar (JSGF) includes it; rare variants are left out
            to keep the recogniser's search graph small.
    """

    kind: str
    pattern: str
    fixed: Mapping[str, Concept | int] = field(default_factory=lambda: MappingProxyType({}))
    weight: float = 0.0
    generate: bool = True
    user: bool = True
    speech: bool = True

    @cached_property
    def elems(self) -> tuple[Elem, ...]:
        """The parsed pattern."""
        return parse_pattern(self.pattern)

    @cached_property
    def required_slots(self) -> frozenset[str]:
        """Slots that every match fills."""
        return frozenset(s.name for s, opt in slots_of(self.elems) if not opt)

    @cached_property
    def all_slots(self) -> frozenset[str]:
        """Every slot name of the pattern."""
        return frozenset(s.name for s, _ in slots_of(self.elems))
