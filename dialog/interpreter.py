"""The interpreter: the best sequence of domain-grammar phrases in a string of words.

Robust parsing in the spirit of Jindigo's interpreter: every phrase of the grammar may start at
any word; a dynamic programme over word positions picks the sequence of phrases that covers the
most words, skipping what it cannot use (fillers and discourse markers for free, other words at
a cost). Restrictive adverbs before a phrase ("only two", "just the yellow one") are left out,
and "one" is not read as the number where it is a pronoun ("one is on the other", "the one on
the left"). Then "not" / "don't" negate the phrase after them (:func:`scope_negation`), and
self-corrections are repaired: "the green — I mean the yellow one", "two, uh, three objects" or
"on top, no, next to each other" keep what the person said last.

Why one module of this size: the chart parser, the words left out before it, negation scope
and self-repair are one pass over the same word positions (spans index the input words
throughout); the word classes they use are in :mod:`dialog.wordlists`.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from dialog.concepts import Concept
from dialog.grammar import (
    DEFAULT_GRAMMAR,
    FILLERS,
    PUNCTUATION,
    Alt,
    Elem,
    Grammar,
    Opt,
    Phrase,
    Slot,
    Tok,
)
from dialog.refs import coordinate
from dialog.spelling import Speller
from dialog.wordlists import (
    ACTION_VERBS,
    ATTRIBUTE_LEAD,
    ATTRIBUTE_NOUNS,
    CLAUSE_SUBJECTS,
    COMPARATIVES,
    COUNT_NOUNS,
    COUNTED,
    DISTINCT,
    DOUBT,
    DROPPED_BEFORE_A_WORD,
    FRAME_PASS,
    FREE_WORDS,
    FUNCTION_WORDS,
    HEDGE_PAIRS,
    KEPT_AFTER_NOT,
    MODAL_FRAME,
    NOT_KNOWING,
    NUMBERS,
    PRONOUN_AFTER,
    PRONOUN_BEFORE,
    RESTRICTIVE,
    REVERSING,
    SINGULAR_NOUNS,
    TIME_PAIRS,
)

SKIP_COST = 0.8
#: Most spelling variants an utterance is parsed in (more slips than that: left as typed).
MAX_SPELLINGS = 8
PHRASE_COST = 0.05

_REPAIR_CATEGORY = {
    "Color": "Object",
    "Place": "Object",
    "Size": "Object",
    "Object": "Object",
    "Number": "Count",
    "Count": "Count",
    "Relation": "Relation",
    "Feedback": "Feedback",
}


def repair_category(c: Concept) -> str:
    """The category inside which a later phrase corrects an earlier one."""
    for anc, cat in _REPAIR_CATEGORY.items():
        if c.isa(anc):
            return cat
    return c.kind


def as_object(c: Concept) -> Concept:
    """A Color/Place/Size fragment as the Object it describes; objects unchanged."""
    if c.isa("Color"):
        return Concept("Object", {"color": c})
    if c.isa("Place"):
        return Concept("Object", {"place": c})
    if c.isa("Size"):
        return Concept("Object", {"size": c})
    return c


@dataclass(frozen=True)
class Interpretation:
    """What the words meant.

    Attributes:
        concepts: the phrases' concepts, in order, after repairs.
        spans: for each concept, the (start, end) word indices it covers (input indices).
        words: the input words.
        skipped: words no phrase used (fillers excluded).
        score: the parse score (words covered minus costs).
        conflicting: a yes and a no that neither corrects nor states ("yes and no",
            "yes… no"): the answer is not known.
        parsed: indices of the words some phrase used, before repairs dropped any.
        respelled: indices of the words read as the grammar word a slip away ("thre").
    """

    concepts: tuple[Concept, ...]
    spans: tuple[tuple[int, int], ...]
    words: tuple[str, ...]
    skipped: tuple[str, ...] = field(default_factory=tuple)
    score: float = 0.0
    conflicting: bool = False
    parsed: frozenset[int] = frozenset()
    respelled: frozenset[int] = frozenset()

    @property
    def only_respelled(self) -> bool:
        """Whether every word the phrases used was a slip read as another word ("stop" read
        as "top"): nothing the person said as typed supports the reading."""
        used = {k for a, b in self.spans for k in range(a, b)}
        return bool(self.respelled) and used <= self.respelled

    @property
    def reversing(self) -> tuple[str, ...]:
        """Skipped words that may reverse or redirect what the phrases say ("not", "other")."""
        return tuple(w for w in self.skipped if w in REVERSING)

    @property
    def unparsed(self) -> tuple[str, ...]:
        """Skipped open-class words: what the answer says that no phrase understood."""
        return tuple(w for w in self.skipped if w not in FUNCTION_WORDS)

    @property
    def dangling_copula(self) -> bool:
        """Whether a yes that is only "it is" / "they are" is followed by a word no phrase used
        ("it's whole", "they're stuck together"): the predicate, not a yes, was said."""
        covered = self.parsed | {k for a, b in self.spans for k in range(a, b)}
        for c, (a, b) in zip(self.concepts, self.spans, strict=True):
            if c.kind != "Yes" or self.words[b - 1] not in ("is", "are") or b - a > 2:
                continue
            rest = [
                w
                for k, w in enumerate(self.words[b:], start=b)
                if k not in covered and w not in FREE_WORDS and w not in FILLERS
            ]
            if any(w not in FUNCTION_WORDS and w not in PUNCTUATION for w in rest[:1]):
                return True
        return False

    @property
    def doubtful(self) -> bool:
        """Whether the person hedges ("maybe three", "perhaps"), says they do not know beside a
        claim ("I'm not sure it is two objects") or leaves a choice open ("three or four", "the
        left or the right one"): what they mean is not settled."""
        if any(w in DOUBT for w in self.words):
            return True
        for c, (a, b) in zip(self.concepts, self.spans, strict=True):
            if c.kind == "Explore" and any(w in NOT_KNOWING for w in self.words[a:b]):
                return True
            if c.kind == "Yes" and a >= 2 and tuple(self.words[a - 2 : a]) in HEDGE_PAIRS:
                return True  # "sort of right", "kind of correct": partly right
        for k, w in enumerate(self.words):
            if w != "or":
                continue
            before = [c for c, (_, b) in zip(self.concepts, self.spans, strict=True) if b <= k]
            after = [c for c, (a, _) in zip(self.concepts, self.spans, strict=True) if a > k]
            if before and after and repair_category(before[-1]) == repair_category(after[0]):
                return True
        return False

    @property
    def understood(self) -> bool:
        """Whether phrases were found and cover at least as many words as were skipped."""
        covered = sum(b - a for a, b in self.spans)
        return bool(self.concepts) and len(self.skipped) <= covered

    def __str__(self) -> str:
        return " ".join(str(c) for c in self.concepts) or "<nothing>"


_Match = tuple[int, dict[str, Concept | int], float]


class _Chart:
    """Memoised matching of phrases over one word string."""

    def __init__(
        self, grammar: Grammar, words: Sequence[str], adjectives: frozenset[str] = frozenset()
    ) -> None:
        self.g = grammar
        self.adjectives = adjectives
        self.w = words
        self.n = len(words)
        self.types: dict[tuple[str, int], list[tuple[int, Concept, float]]] = {}
        self.correlative = correlative_ones(words)
        self.seqs: dict[tuple[int, int], list[_Match]] = {}

    def parse_type(self, kind: str, i: int) -> list[tuple[int, Concept, float]]:
        key = (kind, i)
        got = self.types.get(key)
        if got is not None:
            return got
        self.types[key] = []
        got = self.phrases_at(self.g.phrases_of(kind), i)
        self.types[key] = got
        return got

    def phrases_at(self, phrases: Sequence[Phrase], i: int) -> list[tuple[int, Concept, float]]:
        best: dict[tuple[int, Concept], float] = {}
        if i >= self.n:
            return []
        for ph in phrases:
            if ph.kind == "Number" and self.pronoun_one(i):
                continue
            for end, binds, weight in self.seq(ph.elems, i):
                if end == i:
                    continue
                if ph.kind in _COUNTING and any(k in self.correlative for k in range(i, end)):
                    continue  # "one box on another": two parts, not one object
                if ph.kind == "Object" and self.counted_one(end):
                    continue  # "red and blue one object": the number, not "the blue one"
                if ph.kind == "Objects" and "with" in self.w[i:end] and self.pronoun_pair(binds):
                    continue  # "merge them with the green one": all three, not a pair
                landmark = binds.get("landmark")
                if isinstance(landmark, Concept) and landmark.kind == "Other":
                    continue  # "the one behind the other one": two parts, not a landmark
                c = Concept(ph.kind, {**ph.fixed, **binds})
                w = weight + ph.weight
                k = (end, c)
                if k not in best or best[k] < w:
                    best[k] = w
        return [(e, c, w) for (e, c), w in best.items()]

    @staticmethod
    def pronoun_pair(binds: dict[str, Concept | int]) -> bool:
        """Whether a pair's part is a pronoun ("them", "the other one")."""
        return any(
            isinstance(c, Concept) and c.kind in ("Anaphora", "Other") for c in binds.values()
        )

    def counted_one(self, end: int) -> bool:
        """Whether a phrase ending at ``end`` ends in a "one" that the noun after it counts."""
        return 0 < end < self.n and self.w[end - 1] == "one" and self.w[end] in SINGULAR_NOUNS

    def pronoun_one(self, i: int) -> bool:
        """Whether the word at ``i`` is "one" used as a pronoun ("one is on the other")."""
        if self.w[i] != "one":
            return False
        before = self.w[i - 1] if i > 0 else ""
        after = self.w[i + 1] if i + 1 < self.n else ""
        if before in self.adjectives and after in SINGULAR_NOUNS and after not in PRONOUN_AFTER:
            return False  # "red and blue one object": the count of the two
        return before in PRONOUN_BEFORE or before in self.adjectives or after in PRONOUN_AFTER

    def seq(self, elems: Sequence[Elem], i: int) -> list[_Match]:
        key = (id(elems), i)
        got = self.seqs.get(key)
        if got is not None:
            return got
        results: list[_Match] = [(i, {}, 0.0)]
        for e in elems:
            nxt: list[_Match] = []
            for pos, binds, w in results:
                for p2, b2, w2 in self.elem(e, pos):
                    nxt.append((p2, {**binds, **b2} if b2 else binds, w + w2))
            results = nxt
            if not results:
                break
        self.seqs[key] = results
        return results

    def elem(self, e: Elem, i: int) -> list[_Match]:
        if isinstance(e, Tok):
            if e.word in PUNCTUATION:
                return [(i, {}, 0.0)]
            if i < self.n and self.w[i] == e.word:
                return [(i + 1, {}, 0.0)]
            return []
        if isinstance(e, Slot):
            return [(end, {e.name: c}, w) for end, c, w in self.parse_type(e.type, i)]
        if isinstance(e, Alt):
            out: list[_Match] = []
            for o in e.options:
                out.extend(self.seq(o, i))
            return out
        assert isinstance(e, Opt)
        return [(i, {}, 0.0), *self.elem(e.body, i)]


# Phrases that count: a correlative "one" ("one … another") is not their "one".
_COUNTING = frozenset({"Number", "Merge", "Count"})
# What answers a correlative "one": "one box sitting on another", "one is on top of the other".
_CORRELATES = frozenset({"another", "other"})
#: Most words between a correlative "one" and its "another" / "the other".
CORRELATIVE_SPAN = 6


def correlative_ones(words: Sequence[str]) -> frozenset[int]:
    """Indices of each "one" that a later "another" / "the other" answers within a few words
    ("one box sitting on another", "one on top of the other"): a pronoun for one of two parts,
    never the number one."""
    out: set[int] = set()
    for i, w in enumerate(words):
        if w != "one":
            continue
        for j in range(i + 1, min(len(words), i + 1 + CORRELATIVE_SPAN)):
            if words[j] == "one":
                break  # "one, or rather one more": the next "one" starts its own phrase
            if words[j] in _CORRELATES:
                out.add(i)
                break
    return frozenset(out)


def _dropped(words: Sequence[str], k: int) -> bool:
    """Whether word ``k`` is left out before parsing: a filler, or a restrictive adverb,
    intensifier or two-word hedge with a word after it."""
    w = words[k]
    if w in FILLERS:
        return True
    nxt = words[k + 1] if k + 1 < len(words) else None
    if w == "instead" and nxt != "of":
        return True  # "split the yellow one instead": "instead of" negates what follows
    prev = words[k - 1] if k > 0 else None
    if _suggestion(words, k):
        return True  # "why don't you split it" asks for the split, it does not negate it
    if (prev, w) in TIME_PAIRS or (w, nxt) in TIME_PAIRS:
        return True  # "you got it right this time"
    if w in DISTINCT and k > 0 and words[k - 1] in NUMBERS and nxt in COUNT_NOUNS:
        return True  # "two separate boxes" counts two boxes
    if w in NUMBERS and prev in ("other", "others"):
        return True  # "one is behind the other two": the rest named, not a count
    if w in NUMBERS and _partitive(words, k):
        return True  # "four, two of them are stacked": some of the objects, not a count
    if nxt is None:
        # "one object only", "two only": a restrictive adverb after the count it restricts
        return w in RESTRICTIVE and w != "exactly" and prev is not None and prev in COUNTED
    if w == "the" and prev in RESTRICTIVE and _bare_one(words, k + 1):
        return True  # "just the one (object)": the number one, not the pronoun
    if w in DROPPED_BEFORE_A_WORD:
        # "not really", "not exactly": the denial itself, never a negated "there are four"
        return w not in KEPT_AFTER_NOT or prev != "not"
    if w in MODAL_FRAME and _frames_an_action(words, k):
        return True
    if (w, nxt) in HEDGE_PAIRS and k + 2 < len(words):
        return True
    return prev is not None and (prev, w) in HEDGE_PAIRS


def _partitive(words: Sequence[str], k: int) -> bool:
    """Whether the number at ``k`` opens "N of them are …" after another number was said
    ("no, four, two of them are stacked"): it counts some of the objects, not the scene."""
    tail = tuple(words[k + 1 : k + 4])
    if len(tail) < 3 or tail[:2] not in (("of", "them"), ("of", "those"), ("of", "these")):
        return False
    return tail[2] in ("are", "is", "were", "sit", "stand") and any(w in NUMBERS for w in words[:k])


def _bare_one(words: Sequence[str], k: int) -> bool:
    """Whether ``words[k]`` is a "one" that ends the answer or comes right before the noun
    it counts ("just the one", "only the one object")."""
    if words[k] != "one":
        return False
    return k + 1 == len(words) or words[k + 1] in SINGULAR_NOUNS


def attribute_words(words: Sequence[str]) -> frozenset[int]:
    """Indices of each phrase that says how an object looks ("with two colours", "it just
    has different labels"): its number counts no objects, so the phrase is left out."""
    out: set[int] = set()
    for j, w in enumerate(words):
        if w not in ATTRIBUTE_NOUNS:
            continue
        out.add(j)
        k = j - 1
        while k >= 0 and words[k] in ATTRIBUTE_LEAD and j - k <= 4:
            out.add(k)
            k -= 1
    return frozenset(out)


def _suggestion(words: Sequence[str], k: int) -> bool:
    """Whether ``words[k]`` is part of "why don't you" / "why not" with a word after it: a
    suggestion of what follows, not its negation."""
    for j in range(max(0, k - 3), k + 1):
        if words[j] != "why":
            continue
        for tail in _SUGGESTION_TAILS:
            n = 1 + len(tail)
            if tuple(words[j + 1 : j + n]) == tail and j <= k < j + n and j + n < len(words):
                return True
    return False


# what follows "why" in a suggestion ("why don't you check", "why not push it")
_SUGGESTION_TAILS = (("don't", "you"), ("do", "not", "you"), ("don't", "we"), ("not",))


def _frames_an_action(words: Sequence[str], k: int) -> bool:
    """Whether ``words[k]`` opens (or continues) a modal or request frame that ends in an
    action verb: "you (should | need to | have to) split", "can you check", "go and push".
    A frame after "no" is the negation "no need to split", and kept."""
    j = k
    while j > 0 and (words[j - 1] in MODAL_FRAME or words[j - 1] in FRAME_PASS):
        j -= 1
    if j > 0 and words[j - 1] == "no" and words[j] == "need":
        return False
    for w in words[k:]:
        if w in ACTION_VERBS:
            return True
        if w not in MODAL_FRAME and w not in FRAME_PASS:
            return False
    return False


def _negates_in_place(words: Sequence[str], before: tuple[int, int], span: tuple[int, int]) -> bool:
    """Whether the phrase at ``span`` starts with a negator right after the one at ``before``
    ("it is" + "not correct"): one predicate, negated."""
    return bool(words) and before[1] == span[0] < len(words) and words[span[0]] in _NEGATORS


def _unparsed_between(words: Sequence[str], a: int, b: int) -> bool:
    """Whether a word no phrase used (not a filler, discourse marker or dropped adverb) lies
    in ``words[a:b]``: "the blue is part of the yellow" predicates, it does not correct."""
    return any(
        w not in FREE_WORDS and w not in PUNCTUATION and not _dropped(words, a + k)
        for k, w in enumerate(words[a:b])
    )


class Interpreter:
    """Words → :class:`Interpretation`, against a domain grammar.

    Args:
        grammar: the domain grammar.
    """

    def __init__(self, grammar: Grammar = DEFAULT_GRAMMAR) -> None:
        self.grammar = grammar
        # "one" after a colour, place or size word is a pronoun ("the right one", "red one")
        self.adjectives = grammar.words_of(
            p for k in ("Color", "Place", "Size") for p in grammar.phrases_of(k)
        )
        self.speller = Speller(
            grammar.words_of(grammar.user_phrases),
            FREE_WORDS | FUNCTION_WORDS | REVERSING | FILLERS | DROPPED_BEFORE_A_WORD,
        )

    def interpret(self, words: Sequence[str]) -> Interpretation:
        """Interpret a (possibly partial) utterance, reading a slip ("thre", "objcet") as the
        grammar word it is one slip from when that parses better.

        Args:
            words: lower-case words, as from :func:`dialog.grammar.tokenize`.
        """
        plain = self._interpret(words)
        options = [sorted(self.speller.candidates(w)) or [w] for w in words]
        variants = 1
        for o in options:
            variants *= len(o)
        if variants == 1 and all(o == [w] for o, w in zip(options, words, strict=True)):
            return plain
        if variants > MAX_SPELLINGS:
            return plain
        best: list[Interpretation] = []
        for combo in itertools.product(*options):
            got = self._interpret(list(combo))
            if got.score > plain.score + 1e-9:
                best.append(got)
        if not best:
            return plain
        top = max(b.score for b in best)
        winners = {b.concepts for b in best if b.score > top - 1e-9}
        if len(winners) != 1:
            return plain  # two readings parse equally well: which one was meant is not known
        won = next(b for b in best if b.score > top - 1e-9)
        changed = frozenset(
            k for k, (a, b) in enumerate(zip(won.words, words, strict=True)) if a != b
        )
        return replace(won, respelled=changed)

    def _interpret(self, words: Sequence[str]) -> Interpretation:
        looks = attribute_words(words)
        keep = [k for k in range(len(words)) if k not in looks and not _dropped(words, k)]
        ws = [words[k] for k in keep]
        n = len(ws)
        chart = _Chart(self.grammar, ws, self.adjectives)
        user = self.grammar.user_phrases
        NEG = float("-inf")
        best: list[float] = [NEG] * (n + 1)
        back: list[tuple[int, Concept | None]] = [(-1, None)] * (n + 1)
        best[0] = 0.0
        for i in range(n):
            if best[i] == NEG:
                continue
            cost = 0.0 if ws[i] in FREE_WORDS else SKIP_COST
            if best[i] - cost > best[i + 1]:
                best[i + 1] = best[i] - cost
                back[i + 1] = (i, None)
            for end, c, w in chart.phrases_at(user, i):
                if c.kind in _COUNTING and end < n and ws[end] in COMPARATIVES:
                    continue  # "one more (than that)": relative to a count, never the number
                s = best[i] + (end - i) + w - PHRASE_COST
                if s > best[end] + 1e-9:
                    best[end] = s
                    back[end] = (i, c)
        seq: list[tuple[Concept, tuple[int, int]]] = []
        skipped: list[str] = []
        j = n
        while j > 0:
            i, got = back[j]
            if got is None:
                if ws[i] not in FREE_WORDS:
                    skipped.append(ws[i])
            else:
                seq.append((got, (keep[i], keep[j - 1] + 1)))
            j = i
        seq.reverse()
        skipped.reverse()
        conflicts: list[bool] = []
        repaired = repair(coordinate(seq, words), words, conflicts)
        return Interpretation(
            concepts=tuple(c for c, _ in repaired),
            spans=tuple(s for _, s in repaired),
            words=tuple(words),
            skipped=tuple(skipped),
            score=best[n] if n else 0.0,
            conflicting=any(conflicts),
            parsed=frozenset(k for _, (a, b) in seq for k in range(a, b)),
        )


def repair(
    seq: Sequence[tuple[Concept, tuple[int, int]]],
    words: Sequence[str] = (),
    conflicts: list[bool] | None = None,
) -> list[tuple[Concept, tuple[int, int]]]:
    """Apply self-corrections: a later phrase of the same category replaces an earlier one.

    "No" between two phrases of one category (objects, counts, relations) is an editing term,
    not feedback: "the green no the yellow one" is one object, the yellow one. A phrase with
    an unparsed open-class word before it (in ``words``, the input the spans index) corrects
    nothing: "the red one is a cup and the blue one …" names two objects. A later yes / no of
    the other polarity that is not a statement ("yes and no", not "no, they are …") is
    recorded in ``conflicts``.
    """
    items = _places_after_editing(scope_negation(seq, words), words)
    # "No" sandwiched between two phrases of one repairable category is an editing term.
    for k in range(1, len(items) - 1):
        c = items[k][0]
        if c.kind == "No":
            # "the left one, no, sorry, the right one": editing terms after the no are one run
            j = k + 1
            while j < len(items) - 1 and items[j][0].kind == "Editing":
                j += 1
            before, after = items[k - 1][0], items[j][0]
            cat = repair_category(after)
            split_fix = before.kind == "Split" and cat == "Object"  # "split the red, no, …"
            if split_fix or (
                cat in ("Object", "Count", "Relation") and repair_category(before) == cat
            ):
                items[k] = (Concept("Editing"), items[k][1])
    out: list[tuple[Concept, tuple[int, int]]] = []
    edit = False
    for c, span in items:
        if c.kind == "Editing":
            edit = True
            if conflicts is not None:
                conflicts.clear()  # "yes, no, I mean yes": the correction settles it
            continue
        if out:
            prev, pspan = out[-1]
            cat = repair_category(c)
            if cat == "Feedback" and repair_category(prev) == cat and not edit:
                if prev.kind == "Yes" and c.kind == "No" and _negates_in_place(words, pspan, span):
                    # "it is not correct", "that's not right": the "not" negates the words
                    # right before it, and the answer is a no
                    out[-1] = (c, (pspan[0], span[1]))
                elif (
                    conflicts is not None
                    and c.kind != prev.kind
                    and words
                    and words[span[0]] not in _STATEMENT_SUBJECTS
                ):
                    conflicts.append(True)
                # "no, they are …": the answer is the first yes / no; only an editing term
                # ("yes, I mean no") takes it back
                continue
            if not edit and _unparsed_between(words, pspan[1], span[0]):
                out.append((c, span))
                continue
            if cat == repair_category(prev) and cat in ("Object", "Count", "Relation", "Feedback"):
                out[-1] = (_replace(prev, c), (pspan[0], span[1]))
                edit = False
                continue
            if edit and cat == "Object" and prev.kind in ("Split",) and prev.arg("object"):
                out[-1] = (
                    Concept(prev.kind, {**prev.args, "object": as_object(c)}),
                    (pspan[0], span[1]),
                )
                edit = False
                continue
            if edit and cat == "Count" and prev.kind == "Split":
                n = c.arg("nobjects") if c.kind == "Count" else c
                if n is not None:
                    out[-1] = (Concept("Split", {**prev.args, "nobjects": n}), (pspan[0], span[1]))
                    edit = False
                    continue
        out.append((c, span))
        edit = False
    return out


def _places_after_editing(
    items: list[tuple[Concept, tuple[int, int]]], words: Sequence[str]
) -> list[tuple[Concept, tuple[int, int]]]:
    """A "right" read as a yes after an editing term or "no" that follows a place ("left,
    sorry, right", "the left one, no, the right"): the place corrected, not a yes."""
    for k in range(2, len(items)):
        c, (a, b) = items[k]
        if c.kind != "Yes" or tuple(words[a:b]) not in (("right",), ("the", "right")):
            continue
        if items[k - 1][0].kind not in ("Editing", "No"):
            continue
        before = items[k - 2][0]
        if before.isa("Place") or (before.kind == "Object" and before.arg("place") is not None):
            items[k] = (Concept("Rightmost"), (a, b))
    return items


_NEGATABLE = ("Object", "Count", "Relation", "Feedback")
# A yes / no phrase that starts with one of these is a statement ("no, they are …", "yes,
# it is not …"), not a second answer.
_STATEMENT_SUBJECTS = frozenset({"it", "they", "that", "this", "those", "these", "there"})
# Words that negate what follows them within the phrase that holds them ("no, they are not
# stacked": the No phrase "no they are not" ends in the negation of "stacked").
_NEGATORS = frozenset({"not", "never", "don't"})


def _negates_next(
    items: Sequence[tuple[Concept, tuple[int, int]]], k: int, words: Sequence[str]
) -> bool:
    """Whether item ``k`` negates the phrase right after it: a "not" phrase, or a "No" phrase
    whose last word is a negator with nothing but free words or fillers before the next."""
    c, span = items[k]
    if c.kind == "Not":
        return True
    if c.kind != "No" or k + 1 >= len(items) or not words or span[1] > len(words):
        return False
    if words[span[1] - 1] not in _NEGATORS:
        return False
    nxt = items[k + 1][1][0]
    if words[nxt] in CLAUSE_SUBJECTS or items[k + 1][0].arg("a") is not None:
        # "no, they're not, they're side by side", "no, it's not, the red and the green
        # are": a clause or a pair of its own
        return False
    between = words[span[1] : nxt]
    return all(w in FREE_WORDS or w in FILLERS or w in PUNCTUATION for w in between)


def scope_negation(
    seq: Sequence[tuple[Concept, tuple[int, int]]],
    words: Sequence[str] = (),
) -> list[tuple[Concept, tuple[int, int]]]:
    """Let "not" / "don't" negate the phrase that follows it.

    A negated object, count or relation followed later by another of its category is what
    the person does not mean, and is dropped ("not the green, the yellow one", "not on top,
    next to each other"); otherwise the negated phrase becomes a "No" ("don't merge them",
    "not on top of each other", "three, not two" keeps the three). A "not" with nothing
    after it is a "No". A "No" phrase ending in "not" ("no, they are not stacked", "it is
    not one object") negates the phrase after it the same way, and stays a "No".
    """
    items = list(seq)
    out: list[tuple[Concept, tuple[int, int]]] = []
    k = 0
    while k < len(items):
        c, span = items[k]
        if not _negates_next(items, k, words):
            out.append((c, span))
            k += 1
            continue
        if k + 1 >= len(items):
            if c.kind == "Not" and out and out[-1][0].kind == "Yes":
                # "of course not", "absolutely not": the yes is negated
                out[-1] = (Concept("No"), (out[-1][1][0], span[1]))
            elif c.kind == "Not":
                out.append((Concept("No"), span))
            else:
                out.append((c, span))
            break
        neg, nspan = items[k + 1]
        named = _last_named(out)
        if c.kind == "Not" and neg.kind == "Anaphora" and named is not None:
            # "the left one, no wait, not that one": the object just named is taken back
            start = out[named][1][0]
            del out[named:]
            out.append((Concept("No"), (start, nspan[1])))
            k += 2
            continue
        cat = repair_category(neg)
        corrected = cat in _NEGATABLE and any(
            repair_category(later) == cat for later, _ in items[k + 2 :]
        )
        # "the green one, not the yellow one": the contrast with the object just named
        corrected = corrected or (cat == "Object" and named is not None)
        # "one object, not two", "next to each other, not on top": the claim just made
        corrected = corrected or (c.kind == "Not" and _contrasted(out, cat))
        if c.kind == "No":
            out.append((c, span))
        elif not corrected:
            out.append((Concept("No"), (span[0], nspan[1])))
        k += 2
    return out


# What a negated count or relation contrasts with when it follows it ("they're one object,
# not two", "it is two objects, not one", "separate, not one"): a claim of the same kind.
_CONTRASTED = {
    "Count": frozenset({"Number", "Count", "Merge", "Split", "Separate"}),
    "Relation": frozenset({"TopOf", "NextTo", "InFrontOf"}),
}


def _contrasted(out: Sequence[tuple[Concept, tuple[int, int]]], cat: str) -> bool:
    """Whether the last phrase in ``out`` is a claim that a negated ``cat`` right after it
    contrasts with: the claim stands and the negated phrase is dropped."""
    k = len(out) - 1
    while k >= 0 and out[k][0].kind == "Editing":
        k -= 1
    return k >= 0 and out[k][0].kind in _CONTRASTED.get(cat, frozenset())


def _last_named(out: Sequence[tuple[Concept, tuple[int, int]]]) -> int | None:
    """The index of the last phrase in ``out`` if it names an object (editing terms after it
    passed over), else None."""
    k = len(out) - 1
    while k >= 0 and out[k][0].kind == "Editing":
        k -= 1
    if k >= 0 and repair_category(out[k][0]) == "Object" and out[k][0].kind != "Anaphora":
        return k
    return None


def _replace(prev: Concept, new: Concept) -> Concept:
    cat = repair_category(new)
    if cat == "Count":
        if new.kind == "Count":
            return new
        return Concept("Count", {"nobjects": new})
    if cat == "Object" and prev.kind == "Object" and new.kind != "Anaphora":
        return as_object(new)
    return new
