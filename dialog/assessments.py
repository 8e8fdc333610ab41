"""Assessments ("looks good to me", "that seems right", "it looks fine"): of what?

An assessment with no subject, or with "that" / "this", judges what the robot proposed: to
"should I split X?" or "are X and Y one object?" it is consent. Said of "it", "they" or a
segment named, it judges the segments as they are: no consent to change them. The
contextualizer (:mod:`dialog.contextualizer`) reads answers with these.
"""

from __future__ import annotations

from dataclasses import replace

from bus.acts import ActKind, DialogAct
from dialog.answer_parts import Parts
from dialog.interpreter import Interpretation

__all__ = ["APPEARANCE", "OF_SEGMENTS", "assessed", "consents_by_assessment"]

#: Verbs of appearance: an assessment said with them judges how something looks.
APPEARANCE = frozenset({"looks", "look", "seems", "seem", "appears", "appear"})
#: Subjects before the verb that make the assessment one of the segments as they are.
OF_SEGMENTS = frozenset(
    {"it", "they", "them", "one", "ones", "segment", "segments", "object", "objects"}
    | {"box", "boxes", "both", "each", "thing", "things"}
)
_NEGATING = frozenset({"not", "never", "no", "don't", "doesn't", "nothing"})


def assessed(interp: Interpretation) -> str | None:
    """What an assessment in the answer judges: ``"proposal"`` ("looks good (to me)", "that
    seems right", "sounds good"), ``"segment"`` ("it looks fine", "the green one looks
    okay"), or None (no positive assessment: none said, or denied, "does not look right")."""
    w = interp.words
    for k, word in enumerate(w):
        sounds = word in ("sounds", "sound")
        if word not in APPEARANCE and not sounds:
            continue
        if any(x in _NEGATING for x in w[max(0, k - 3) : k]):
            return None
        if sounds:
            return "proposal"  # "(that / it) sounds good": said of what the robot said
        named = any(
            c.kind == "Correct"
            and (o := c.arg("object")) is not None
            and o.kind != "Anaphora"
            and a < k < b
            for c, (a, b) in zip(interp.concepts, interp.spans, strict=True)
        )
        before = w[k - 1] if k > 0 else None
        if named or before in OF_SEGMENTS:
            return "segment"
        return "proposal"
    return None


def _proposes(R: DialogAct | None) -> bool:
    """Whether ``R`` proposes a change: "should I split X?" or "are X and Y one object?"."""
    if R is None:
        return False
    if R.kind == ActKind.REQUEST_MERGE:
        return True
    return R.kind == ActKind.REQUEST_RESEGMENT and R.relation is None and R.object is not None


def consents_by_assessment(
    R: DialogAct | None, complete: bool, interp: Interpretation, p: Parts
) -> Parts | None:
    """``p`` read as a plain yes when it assesses what the robot proposed ("that looks right"
    to "should I split X?") and says nothing else; None otherwise."""
    if not complete or not _proposes(R) or p.feedback == "No" or assessed(interp) != "proposal":
        return None
    said = (p.count, p.number, p.relation, p.action, p.delta)
    if any(x is not None for x in said) or p.pair:
        return None
    if any(o.color or o.place or o.size for o in [*p.objects, *p.fine]):
        return None  # "the green one looks fine": a segment named
    return replace(p, objects=[], fine=[], feedback="Yes", said_yes=True)
