"""The speech grammar's minimal search graph (dialog.fsg): same sentences, same best costs."""

from __future__ import annotations

import math
from collections import defaultdict

import pytest

from bus.acts import ActKind
from dialog.fsg import Transition, minimal_fsg, read_fsg


def _cost(start: int, final: int, trans: list[Transition], words: list[str]) -> float:
    """The cheapest path of ``words`` from start to final (inf: not a sentence)."""
    nulls: dict[int, list[tuple[int, float]]] = defaultdict(list)
    arcs: dict[int, list[tuple[str, int, float]]] = defaultdict(list)
    for a, b, c, w in trans:
        if w is None:
            nulls[a].append((b, c))
        else:
            arcs[a].append((w, b, c))

    def closure(cur: dict[int, float]) -> dict[int, float]:
        todo = list(cur)
        while todo:
            q = todo.pop()
            for t, c in nulls[q]:
                if cur[q] + c < cur.get(t, math.inf):
                    cur[t] = cur[q] + c
                    todo.append(t)
        return cur

    cur = closure({start: 0.0})
    for w in words:
        nxt: dict[int, float] = {}
        for q, r in cur.items():
            for ww, b, c in arcs[q]:
                if ww == w and r + c < nxt.get(b, math.inf):
                    nxt[b] = r + c
        cur = closure(nxt)
    return cur.get(final, math.inf)


# "[the] (red | blue) one | yes [the red one]" the way a JSGF conversion writes it: a state
# per expansion, null transitions between them, the same words on parallel branches
_PARALLEL: list[Transition] = [
    (0, 1, 0.7, None),
    (0, 6, 0.7, None),
    (1, 2, 0.1, "the"),
    (1, 3, 0.9, None),
    (0, 7, 0.2, None),
    (7, 2, 0.0, "the"),
    (2, 3, 0.0, None),
    (3, 4, 0.7, "red"),
    (3, 4, 0.7, "blue"),
    (7, 4, 0.3, "blue"),
    (4, 5, 0.0, "one"),
    (6, 8, 0.0, "yes"),
    (8, 5, 0.5, None),
    (8, 9, 0.2, "the"),
    (9, 10, 0.0, "red"),
    (10, 5, 0.0, "one"),
]
_SENTENCES = [
    "the red one",
    "red one",
    "the blue one",
    "blue one",
    "yes",
    "yes the red one",
]
_NOT = ["the", "one", "yes red one", "the the red one", "yes the blue one", ""]


@pytest.mark.parametrize("push", [True, False])
def test_the_minimal_graph_has_the_same_sentences_and_costs(push: bool) -> None:
    start, final, trans = minimal_fsg(0, 5, _PARALLEL, push=push)
    offset = min(_cost(0, 5, _PARALLEL, s.split()) for s in _SENTENCES) if push else 0.0
    for s in _SENTENCES:
        want = _cost(0, 5, _PARALLEL, s.split()) - offset
        assert _cost(start, final, trans, s.split()) == pytest.approx(want, abs=1e-9), s
    for s in _NOT:
        assert _cost(start, final, trans, s.split()) == math.inf, s


def test_the_minimal_graph_is_deterministic_and_smaller() -> None:
    _, final, trans = minimal_fsg(0, 5, _PARALLEL)
    words = [(a, w) for a, _, _, w in trans if w is not None]
    assert len(words) == len(set(words))  # one transition per word leaving a state
    assert all(w is not None or b == final for _, b, _, w in trans)  # nulls only to the end
    states = {a for a, *_ in trans} | {b for _, b, *_ in trans}
    assert len(states) < len({a for a, *_ in _PARALLEL} | {b for _, b, *_ in _PARALLEL})
    # "red one" after "the", after nothing and after "yes the": one future, one state
    assert sum(1 for _, _, _, w in trans if w == "one") <= 2


def test_a_cyclic_grammar_is_refused() -> None:
    with pytest.raises(ValueError, match="cyclic"):
        minimal_fsg(0, 2, [(0, 1, 0.0, "a"), (1, 0, 0.0, "b"), (1, 2, 0.0, None)])


def test_reading_a_pocketsphinx_fsg_file_leaves_out_the_searchs_additions() -> None:
    text = "\n".join(
        [
            "FSG_BEGIN <g>",
            "NUM_STATES 3",
            "START_STATE 0",
            "FINAL_STATE 2",
            "TRANSITION 0 0 0.005 <sil>",
            "TRANSITION 0 1 0.5 the",
            "TRANSITION 0 1 0.5 the(2)",
            "TRANSITION 0 1 1.000000 ",
            "TRANSITION 1 2 1.0 one",
            "FSG_END",
        ]
    )
    start, final, trans = read_fsg(text, skip_word=("<sil>",))
    assert (start, final) == (0, 2)
    assert [(a, b, w) for a, b, _, w in trans] == [(0, 1, "the"), (0, 1, None), (1, 2, "one")]
    assert trans[0][2] == pytest.approx(math.log(2))


@pytest.mark.slow
def test_the_recognisers_minimal_grammars_accept_what_the_jsgf_ones_do() -> None:
    from dialog.recognizer import SpeechConfig, SpeechRecognizer

    jsgf = SpeechRecognizer()
    small = SpeechRecognizer(config=SpeechConfig(minimise_grammar=True))
    said = [
        (ActKind.CHECK_SCENE, "no there are three objects"),
        (ActKind.CHECK_SCENE, "yes"),
        (ActKind.CHECK_SCENE, "the red one"),
        (ActKind.REQUEST_RESEGMENT, "no the second blue one from the left"),
        (ActKind.REQUEST_RESEGMENT, "yes they are next to each other"),
        (ActKind.REQUEST_RESEGMENT, "the the red one"),
        (ActKind.REQUEST_MERGE, "they are one object"),
        (ActKind.REQUEST_MERGE, "one behind"),
        (None, "split the red one into three pieces"),
        (None, "three red"),
    ]
    accepted = []
    for act, s in said:
        for rec in (jsgf, small):
            rec.expect(act)
        got = small.is_sentence(s.split())
        assert got == jsgf.is_sentence(s.split()), s
        accepted.append(got)
    assert any(accepted) and not all(accepted)
