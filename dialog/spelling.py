"""Typing and recognition slips: an unknown word read as the one grammar word it is one slip from.

A slip is one letter left out ("thre", "yelow"), one added ("tree" for "three" is the other
way round: a letter left out of the known word) or two neighbours swapped ("objcet", "rigth").
A letter typed for another is not corrected: it turns real words into other real words
("tower" → "lower", "tall" → "tell"). A word is corrected only when exactly one grammar word
is a slip away, so a correction never has to choose.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

#: Words a recogniser (or a hurried typist) puts for a grammar word that sounds the same; like
#: a slip, one is read as the grammar word only when that parses better. Function words
#: ("to", "for") are not here: they are right too often.
HOMOPHONES: dict[str, tuple[str, ...]] = {
    "blew": ("blue",),
    "won": ("one",),
    "write": ("right",),
    "rite": ("right",),
    "wright": ("right",),
    "tree": ("three",),
}

#: Shortest word that is corrected: shorter ones are a slip away from too many words.
MIN_LENGTH = 4


def _deletions(w: str) -> set[str]:
    return {w[:i] + w[i + 1 :] for i in range(len(w))}


def _swaps(w: str) -> set[str]:
    return {w[:i] + w[i + 1] + w[i] + w[i + 2 :] for i in range(len(w) - 1) if w[i] != w[i + 1]}


class Speller:
    """Corrects single slips against a vocabulary.

    Args:
        vocabulary: the words the grammar knows (the targets of a correction).
        known: further words that are never corrected (function words, fillers, …).
    """

    def __init__(self, vocabulary: Iterable[str], known: Iterable[str] = ()) -> None:
        self.vocabulary = frozenset(w for w in vocabulary if w.isalpha())
        self.known = self.vocabulary | frozenset(known)
        # a word with one letter left out → the vocabulary words it comes from
        self._missing: dict[str, set[str]] = {}
        for v in self.vocabulary:
            if len(v) >= MIN_LENGTH:
                for d in _deletions(v):
                    self._missing.setdefault(d, set()).add(v)

    def candidates(self, word: str) -> set[str]:
        """The vocabulary words one slip (or one homophone) from ``word``; empty for a known
        word."""
        if word in self.known or not word.isalpha():
            return set()
        sounds = {w for w in HOMOPHONES.get(word, ()) if w in self.vocabulary}
        if sounds:
            return sounds
        if len(word) < MIN_LENGTH:
            return set()
        got = set(self._missing.get(word, ()))  # a letter left out: "thre" → "three"
        got |= {d for d in _deletions(word) if d in self.vocabulary}  # one added: "greeen"
        got |= {s for s in _swaps(word) if s in self.vocabulary}  # swapped: "rigth"
        return got

    def correct(self, words: Sequence[str]) -> list[str]:
        """``words`` with each unknown word that has exactly one candidate replaced by it."""
        out: list[str] = []
        for w in words:
            got = self.candidates(w)
            out.append(next(iter(got)) if len(got) == 1 else w)
        return out
