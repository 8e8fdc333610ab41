"""The vocalizer: robot dialog acts → words, with the interpreter's domain grammar.

The act is turned into a robot concept (``CheckScene(scene: Count(nobjects: 2))``) whose
phrase in the grammar contains the very phrases the person uses ("there are two objects"),
so what the robot says and what it understands reflect each other (Fig. 4, rows 2–5).
"""

from __future__ import annotations

from dataclasses import dataclass

from bus.acts import ActKind, DialogAct, ObjectRef
from bus.errors import InputError
from dialog.concepts import Concept, number
from dialog.grammar import DEFAULT_GRAMMAR, PUNCTUATION, Grammar
from dialog.refs import ANAPHORA, RELATION_CONCEPT, ref_to_concept

QUESTIONS = frozenset(
    {
        "CheckScene",
        "CheckEmpty",
        "AskSplit",
        "AskRelation",
        "AskWhich",
        "AskMerge",
        "AskMean",
        "AskWhichOf",
    }
)


#: the AskWhich phrase's slots of the candidates before the last one ("b"), in order
_WHICH_SLOTS = ("a", "c", "d", "e", "f", "g", "h")
#: the segments a which question names ("which one do you mean, A, B, … or H?")
MAX_CANDIDATES = len(_WHICH_SLOTS) + 1


@dataclass(frozen=True)
class Utterance:
    """What the robot says for one act.

    Attributes:
        act: the act.
        tokens: words and punctuation, in order.
        words: the words only (what is streamed or spoken, one by one).
        content_end: number of words after which the act's content (its objects, count,
            relation) has been said; a barge-in before it leaves the act incomplete.
        text: the sentence as printed.
    """

    act: DialogAct
    tokens: tuple[str, ...]
    words: tuple[str, ...]
    content_end: int
    text: str


def act_to_concept(act: DialogAct) -> Concept:
    """The robot concept that says ``act``.

    Raises:
        InputError: the act is not one the robot says.
    """
    k = act.kind
    if k == ActKind.CHECK_SCENE:
        if act.nobjects is None:
            return Concept("CheckScene")
        if act.nobjects == 0:  # nothing segmented: "is the table empty?"
            return Concept("CheckEmpty")
        return Concept("CheckScene", {"scene": _count(act.nobjects)})
    if k == ActKind.SCENE:
        n = act.nobjects if act.nobjects is not None else len(act.objects)
        return Concept("Describe", {"scene": _count(n)})
    if k == ActKind.REQUEST_RESEGMENT:
        if len(act.objects) >= 2:
            if len(act.objects) > MAX_CANDIDATES:
                raise InputError(f"a which question lists at most {MAX_CANDIDATES} segments")
            *first, last = act.objects
            said = {k: ref_to_concept(o) for k, o in zip(_WHICH_SLOTS, first, strict=False)}
            return Concept("AskWhich", {**said, "b": ref_to_concept(last)})
        if len(act.objects) == 1 and act.object is not None:
            # a description the robot does not see, and the segment it may mean
            return Concept(
                "AskMean",
                {"a": ref_to_concept(act.objects[0]), "object": ref_to_concept(act.object)},
            )
        if len(act.objects) == 1:
            # a description the robot does not see, and too many segments it may mean to list
            return Concept("AskWhichOf", {"a": ref_to_concept(act.objects[0])})
        obj = act.object if act.object is not None else ObjectRef(ref=ANAPHORA)
        if act.relation is not None:
            args: dict[str, Concept | int] = {"relation": Concept(RELATION_CONCEPT[act.relation])}
            if obj.ref != ANAPHORA and not obj.is_empty():
                args["object"] = ref_to_concept(obj)
            return Concept("AskRelation", args)
        args = {"object": ref_to_concept(obj)}
        if act.nobjects is not None and act.nobjects != 2:
            args["nobjects"] = number(act.nobjects)
        return Concept("AskSplit", args)
    if k == ActKind.REQUEST_MERGE:
        if len(act.objects) < 2:
            raise InputError(f"RequestMerge needs two objects, got {len(act.objects)}")
        return Concept(
            "AskMerge",
            {"a": ref_to_concept(act.objects[0]), "b": ref_to_concept(act.objects[1])},
        )
    if k == ActKind.NEG_FEEDBACK and act.object is not None and not act.object.is_empty():
        # a description that fits no segment: "sorry, I do not see a green one"
        return Concept("NotSeen", {"object": ref_to_concept(act.object)})
    simple = {
        ActKind.REQUEST_HOLD: "Hold",
        ActKind.CONFIRM_SCENE: "Thanks",
        ActKind.POS_FEEDBACK: "Acknowledge",
        ActKind.NEG_FEEDBACK: "NotUnderstood",
        ActKind.NO_ANSWER: "GiveUp",
    }
    if k in simple:
        return Concept(simple[k])
    raise InputError(f"the robot does not say {k.value} acts")


def _count(n: int) -> Concept:
    if n == 1:
        return Concept("Count", {"nobjects": number(1)})
    return Concept("Count", {"nobjects": number(n)})


def render(tokens: tuple[str, ...], question: bool) -> str:
    """Tokens → a printed sentence (capitalised, punctuation attached, "I" upper case)."""
    out = ""
    for t in tokens:
        w = "I" if t == "i" else t
        if t in PUNCTUATION and t != "—":
            out += w
        else:
            out += (" " if out else "") + w
    if out:
        out = out[0].upper() + out[1:]
    if out and out[-1] not in ".?!—":
        out += "?" if question else "."
    return out


class Vocalizer:
    """Robot acts → :class:`Utterance`.

    Args:
        grammar: the domain grammar shared with the interpreter.
    """

    def __init__(self, grammar: Grammar = DEFAULT_GRAMMAR) -> None:
        self.grammar = grammar

    def say(self, act: DialogAct) -> Utterance:
        """The words for one robot act."""
        concept = act_to_concept(act)
        tokens = tuple(self.grammar.generate(concept))
        words = tuple(t for t in tokens if t not in PUNCTUATION)
        content_end = 0
        for v in concept.args.values():
            if isinstance(v, Concept):
                part = [t for t in self.grammar.generate(v) if t not in PUNCTUATION]
                content_end = max(content_end, _find_end(words, part))
        if content_end == 0:
            content_end = len(words)
        return Utterance(
            act=act,
            tokens=tokens,
            words=words,
            content_end=content_end,
            text=render(tokens, concept.kind in QUESTIONS and concept.arg("scene") is None),
        )


def _find_end(words: tuple[str, ...], part: list[str]) -> int:
    n = len(part)
    for start in range(len(words) - n, -1, -1):
        if list(words[start : start + n]) == part:
            return start + n
    return len(words)
