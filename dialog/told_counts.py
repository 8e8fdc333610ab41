"""Counts told from the robot's: "one missing", "one too many", "one of them is two objects".

The contextualizer (:mod:`dialog.contextualizer`) reads these against the count the robot
stated or showed; a number said this way is never a count of its own.
"""

from __future__ import annotations

from bus.acts import ActKind, DialogAct
from dialog.interpreter import Interpretation

__all__ = ["ONE_NOUNS", "one_of_them", "told_by_one_of_them"]

#: Nouns after "one" that make it the subject of a claim about a segment ("one segment is
#: two objects"), as "one of them" does.
ONE_NOUNS = frozenset({"segment", "object", "thing", "box", "item", "piece", "part"})
_COPULA = frozenset({"is", "was", "are", "'s"})


def one_of_them(interp: Interpretation) -> int | None:
    """The count of "one of them is two objects", "one of the segments is really three
    boxes", "one segment is two objects": one segment holds that many; None otherwise.

    "one" is a pronoun here (the subject of the claim), never a count of one; the number
    after the verb is what that one segment holds, not the scene's count.
    """
    w = interp.words
    for k in range(len(w) - 1):
        if w[k] != "one":
            continue
        nxt = w[k + 1]
        subject = nxt == "of" or (nxt in ONE_NOUNS and k + 2 < len(w) and w[k + 2] in _COPULA)
        if not subject:
            continue
        for c, (a, _) in zip(interp.concepts, interp.spans, strict=True):
            if a <= k or c.kind not in ("Split", "Count"):
                continue
            n = c.arg("nobjects")
            v = n.value() if n is not None else None
            if v is not None and v >= 2:
                return v
    return None


def told_by_one_of_them(
    R: DialogAct | None, complete: bool, stated: int | None, n: int
) -> DialogAct | None:
    """The act of "(no,) one of them is ``n`` objects": to a count check with a count the
    robot stated (or showed), the scene holds ``n - 1`` more objects than that; the robot's
    next question then names the segment it would split, so the person still chooses
    which. Elsewhere, or with no count known, which segment is not known: None (asked
    again)."""
    if R is None or R.kind != ActKind.CHECK_SCENE or not complete or stated is None:
        return None
    return DialogAct(ActKind.ASSERT_SCENE, nobjects=stated + n - 1)
