"""Scoring the blind paraphrases: the contextualized act against the act the person meant.

Run as a script to print the accuracy per context and the dangerous errors of each half
(``--set 2``: the second blind set, :mod:`blind_paraphrases_2`)::

    .venv/bin/python tests/dialog/blind_scoring.py [--show] [--held]

``--show`` lists the wrong cases of each half printed. Both halves of sets 1 and 2 are
development data now (a later blind set is the held-out one); ``--held`` still prints the
second half's figures separately, so they compare with the earlier reports.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
# the checkout this file is in, before any installed copy of the project
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from blind_paraphrases import CASES, Meant, split
from dialog_paraphrases import CONTEXTS

from bus.acts import ActKind, DialogAct, ObjectRef
from dialog.contextualizer import Contextualizer
from dialog.grammar import tokenize
from dialog.interpreter import Interpreter

#: Acts that change the segmentation (or end the dialog with it as it is).
CHANGING = frozenset({ActKind.ASSERT_RESEGMENT, ActKind.ASSERT_MERGE, ActKind.CONFIRM_SCENE})


@dataclass(frozen=True)
class Scored:
    """One case's outcome.

    Attributes:
        context: the question context.
        text: the utterance.
        meant: the act the person meant.
        got: the contextualized act (None: not understood).
        right: whether it is the meant act.
        dangerous: whether it changes the segmentation against what the person meant.
    """

    context: str
    text: str
    meant: Meant
    got: DialogAct | None
    right: bool
    dangerous: bool


def _asked(ctx: str) -> ObjectRef | None:
    return CONTEXTS[ctx].object


#: The scene each question is asked in, as (segment id, colour, place), from the sets' docstring.
SCENES: dict[str, tuple[tuple[int, str, str], ...]] = {
    **{
        c: ((32, "green", "leftmost"), (47, "yellow", "rightmost"))
        for c in ("count2", "check", "split_green", "rel_top")
    },
    "merge": ((1, "red", "leftmost"), (2, "blue", "rightmost")),
    "which": ((2, "green", "leftmost"), (3, "green", "rightmost")),
}


def _segments(ctx: str, color: str | None, place: str | None) -> set[int]:
    """The ids of the scene's segments a reference by ``color`` and ``place`` fits."""
    return {
        i
        for i, c, p in SCENES[ctx]
        if (color is None or c == color) and (place is None or p == place)
    }


def _same_object(got: ObjectRef, color: str | None, place: str | None, ctx: str) -> bool:
    """Whether ``got`` names the segment meant: both resolved to the one segment of the scene
    they fit (a reference may name it by colour, by place or by both); a meant reference that
    fits no segment of the scene is compared word for word."""
    if color is None and place is None:
        asked = _asked(ctx)
        return asked is not None and got.id == asked.id
    meant = _segments(ctx, color, place)
    if len(meant) == 1:
        if got.id is not None and got.id in {i for i, _, _ in SCENES[ctx]}:
            return {got.id} == meant
        named = _segments(ctx, got.color, got.place)
        return (got.color is not None or got.place is not None) and named == meant
    if got.place != place:
        return False
    if color is None:
        return True
    return got.color == color


def matches(ctx: str, meant: Meant, got: DialogAct | None) -> bool:
    """Whether ``got`` is the act ``meant`` in context ``ctx`` (objects by colour and place)."""
    if got is None or got.kind.value != meant.kind:
        return False
    if meant.kind == "AssertScene":
        return got.nobjects == meant.nobjects
    if meant.kind == "AssertResegment":
        (color, place) = meant.objects[0]
        return (
            got.object is not None
            and _same_object(got.object, color, place, ctx)
            and got.nobjects == meant.nobjects
            and (got.relation.value if got.relation is not None else None) == meant.relation
        )
    if meant.kind == "AssertMerge":
        return sorted(str(o.color) for o in got.objects) == sorted(str(c) for c, _ in meant.objects)
    return True


def score(ctx: str, text: str, meant: Meant, interp: Interpreter | None = None) -> Scored:
    """Interpret ``text`` after the robot's question ``ctx`` and score it."""
    interp = interp or Interpreter()
    c = Contextualizer()
    c.robot_said(CONTEXTS[ctx], 8, 8, 8)
    got = c.contextualize(interp.interpret(tokenize(text)), text)
    right = matches(ctx, meant, got)
    dangerous = not right and got is not None and got.kind in CHANGING
    return Scored(ctx, text, meant, got, right, dangerous)


def score_all(cases: list[tuple[str, str, Meant]]) -> list[Scored]:
    """Score every case with one interpreter."""
    interp = Interpreter()
    return [score(ctx, text, meant, interp) for ctx, text, meant in cases]


def summary(scored: list[Scored]) -> tuple[float, dict[str, float], int]:
    """(accuracy, accuracy per context, dangerous errors)."""
    n = Counter(s.context for s in scored)
    ok = Counter(s.context for s in scored if s.right)
    per = {ctx: ok[ctx] / n[ctx] for ctx in n}
    acc = sum(ok.values()) / len(scored) if scored else 0.0
    return acc, per, sum(s.dangerous for s in scored)


def main() -> None:
    """Print the figures of the development (and held-out) half."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--show", action="store_true", help="list the wrong cases")
    ap.add_argument("--held", action="store_true", help="also summarise the held-out half")
    ap.add_argument("--set", type=int, choices=(1, 2, 3), default=1, help="which blind set")
    args = ap.parse_args()
    if args.set == 3:
        import blind_paraphrases_3 as third

        cases, (dev, held) = third.CASES, third.split()
    elif args.set == 2:
        import blind_paraphrases_2 as second

        cases, (dev, held) = second.CASES, second.split()
    else:
        cases, (dev, held) = CASES, split()
    print(f"{len(cases)} cases: {len(dev)} development, {len(held)} held out")
    halves = [("dev", dev)] + ([("held", held)] if args.held else [])
    for name, half in halves:
        scored = score_all(half)
        acc, per, bad = summary(scored)
        parts = ", ".join(f"{k} {v:.0%}" for k, v in per.items())
        print(f"{name}: {acc:.1%} right ({parts}); dangerous errors {bad}")
        if args.show and (name == "dev" or args.set != 3):  # set 3's held half: summary only
            for s in scored:
                if not s.right:
                    got = f"{s.got.kind.value} {s.got.args()}" if s.got else None
                    flag = "DANGEROUS " if s.dangerous else ""
                    print(f"  {flag}[{s.context}] {s.text!r}: meant {s.meant}, got {got}")


if __name__ == "__main__":
    main()
