"""The speech grammar's search graph made small: a word automaton determinised and minimised.

pocketsphinx turns a JSGF grammar into a finite-state grammar with a state per rule
expansion and null (epsilon) transitions between them; the grammar search enters a copy of a
word for every state it can leave from, and adds a silence and a noise loop to every state.
The same language and the same best score per sentence (the decoder keeps the best path, so
costs add and the cheapest path counts: the tropical semiring) fit in a far smaller graph:
:func:`minimal_fsg` removes the null transitions, determinises (one transition per word
leaving a state), pushes the costs towards the start and merges the states whose futures
are equal. Only acyclic grammars (the domain grammar has no repeats) are handled.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence

__all__ = ["Fsg", "Transition", "minimal_fsg", "read_fsg"]

#: (from state, to state, cost = -ln probability, word or None for a null transition)
Transition = tuple[int, int, float, str | None]
#: (start state, final state, transitions)
Fsg = tuple[int, int, list[Transition]]

_DIGITS = 9  # costs are compared rounded to this many decimals


def read_fsg(text: str, skip_word: Iterable[str] = ()) -> Fsg:
    """A pocketsphinx FSG file (``FsgModel.writefile``) as transitions.

    Args:
        text: the file's text.
        skip_word: words whose transitions are left out (the search's own additions:
            filler loops, alternative pronunciations ``word(2)``).
    """
    skip = set(skip_word)
    start = final = 0
    out: list[Transition] = []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "START_STATE":
            start = int(parts[1])
        elif parts[0] == "FINAL_STATE":
            final = int(parts[1])
        elif parts[0] == "TRANSITION":
            word = parts[4] if len(parts) > 4 else None
            if word is not None and (word in skip or word.endswith(")")):
                continue
            p = float(parts[3])
            cost = math.inf if p <= 0 else -math.log(p)
            out.append((int(parts[1]), int(parts[2]), cost, word))
    return start, final, out


def _closure(
    subset: dict[int, float], nulls: dict[int, list[tuple[int, float]]]
) -> dict[int, float]:
    """``subset`` (state → cost so far) with every state its null transitions reach."""
    best = dict(subset)
    todo = list(subset)
    while todo:
        q = todo.pop()
        for t, c in nulls.get(q, ()):
            r = best[q] + c
            if r < best.get(t, math.inf) - 1e-12:
                best[t] = r
                todo.append(t)
    return best


def _determinise(
    start: int, final: int, trans: Sequence[Transition]
) -> tuple[list[dict[str, tuple[int, float]]], list[float]]:
    """Weighted subset construction: per new state its word transitions (word → (state,
    cost)) and its final cost (inf: not final)."""
    nulls: dict[int, list[tuple[int, float]]] = defaultdict(list)
    words: dict[int, list[tuple[str, int, float]]] = defaultdict(list)
    for a, b, c, w in trans:
        if w is None:
            if a != b:
                nulls[a].append((b, c))
        else:
            words[a].append((w, b, c))

    def key(subset: dict[int, float]) -> tuple[tuple[int, float], ...]:
        kept = (q for q in subset if q in words or q == final)
        return tuple(sorted((q, round(subset[q], _DIGITS)) for q in kept))

    first = key(_closure({start: 0.0}, nulls))
    ids = {first: 0}
    arcs: list[dict[str, tuple[int, float]]] = []
    finals: list[float] = []
    todo = [first]
    while todo:
        subset = todo.pop(0)
        by_word: dict[str, dict[int, float]] = defaultdict(dict)
        for q, r in subset:
            for w, b, c in words.get(q, ()):
                got = by_word[w]
                if r + c < got.get(b, math.inf):
                    got[b] = r + c
        out: dict[str, tuple[int, float]] = {}
        for w, reached in sorted(by_word.items()):
            low = min(reached.values())
            nxt = key(_closure({q: r - low for q, r in reached.items()}, nulls))
            if nxt not in ids:
                ids[nxt] = len(ids)
                todo.append(nxt)
            out[w] = (ids[nxt], low)
        arcs.append(out)
        finals.append(min((r for q, r in subset if q == final), default=math.inf))
    return arcs, finals


def _postorder(arcs: Sequence[dict[str, tuple[int, float]]]) -> list[int]:
    """The states, each after every state it leads to (the graph is acyclic)."""
    order: list[int] = []
    seen = [False] * len(arcs)
    for root in range(len(arcs)):
        if seen[root]:
            continue
        stack = [(root, iter(arcs[root].values()))]
        seen[root] = True
        while stack:
            q, it = stack[-1]
            for t, _ in it:
                if not seen[t]:
                    seen[t] = True
                    stack.append((t, iter(arcs[t].values())))
                    break
            else:
                stack.pop()
                order.append(q)
    return order


def minimal_fsg(start: int, final: int, trans: Sequence[Transition], push: bool = True) -> Fsg:
    """The smallest deterministic graph of the same sentences and best costs.

    Returns:
        (start, final, transitions) of the new graph: word transitions only, and a null
        transition into the one final state from each state where a sentence may end.
        Costs are pushed: each state's cheapest way to the end costs 0, so a sentence costs
        what it did less the grammar's cheapest sentence (the same for every sentence).

    Raises:
        ValueError: the grammar has a cycle of words.
    """
    arcs, finals = _determinise(start, final, trans)
    order = _postorder(arcs)
    rank = {q: k for k, q in enumerate(order)}
    for q, out in enumerate(arcs):
        if any(rank[t] >= rank[q] for t, _ in out.values()):
            raise ValueError("the grammar is cyclic: it cannot be minimised here")
    # pushing: to_end[q] is the cheapest way from q to the end
    to_end = [math.inf] * len(arcs)
    for q in order:
        to_end[q] = min([finals[q], *(c + to_end[t] for t, c in arcs[q].values())])
    if not push:
        to_end = [0.0] * len(arcs)
    merged: dict[tuple[object, ...], int] = {}
    cls = [0] * len(arcs)
    new_arcs: list[list[tuple[str, int, float]]] = []
    new_final: list[float] = []
    for q in order:
        f = finals[q] - to_end[q]
        pushed = sorted(
            (w, cls[t], round(c + to_end[t] - to_end[q], _DIGITS)) for w, (t, c) in arcs[q].items()
        )
        sig = (round(f, _DIGITS) if f < math.inf else None, tuple(pushed))
        if sig not in merged:
            merged[sig] = len(new_arcs)
            new_arcs.append(pushed)
            new_final.append(f)
        cls[q] = merged[sig]
    end = len(new_arcs)
    result: list[Transition] = []
    for q, kept in enumerate(new_arcs):
        result.extend((q, t, c, w) for w, t, c in kept)
        if new_final[q] < math.inf:
            result.append((q, end, new_final[q], None))
    return cls[0], end, result
