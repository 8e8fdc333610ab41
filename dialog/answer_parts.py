"""What an answer's phrases say, part by part, and how references compare.

The contextualizer (:mod:`dialog.contextualizer`) reads these parts against the robot's
question: the yes / no, the objects and pair named, the count or number, the relation, the
action, and whether the words were only partly understood or deny what they name.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.concepts import Concept
from dialog.interpreter import Interpretation, as_object
from dialog.refs import (
    ANAPHORA,
    CONCEPT_RELATION,
    OTHER,
    concept_to_ref,
    members,
    same_description,
)

__all__ = [
    "COPULA",
    "DETERMINERS",
    "ORDINALS",
    "Parts",
    "denial_before_but",
    "denied_after_naming",
    "fits",
    "names_its_split",
    "partly_understood",
    "parts_of",
    "placed_apart",
    "placed_with_a_yes",
    "ref_key",
    "restated_count",
    "said_of_it",
    "same_object",
    "unnamed",
    "within_which",
]


@dataclass(frozen=True)
class Parts:
    feedback: str | None
    objects: list[ObjectRef]
    count: int | None
    number: int | None
    relation: Relation | None
    action: Concept | None
    pair: list[ObjectRef]
    fine: list[ObjectRef] = field(default_factory=list)
    count_of_them: bool = False
    delta: int | None = None
    said_yes: bool = False
    denied: bool = False
    in_actions: list[ObjectRef] = field(default_factory=list)
    commanded: bool = False
    #: a relation said of "it"/"that"/"this" ("the blue one is in front of it")
    of_it: bool = False
    #: the segments a relation places the object by ("… is sitting on the blue one")
    related: list[ObjectRef] = field(default_factory=list)


def parts_of(concepts: tuple[Concept, ...]) -> Parts:
    feedback: str | None = None
    objects: list[ObjectRef] = []
    count: int | None = None
    num: int | None = None
    relation: Relation | None = None
    action: Concept | None = None
    pair: list[ObjectRef] = []
    fine: list[ObjectRef] = []
    of_them = False
    delta: int | None = None
    in_actions: list[ObjectRef] = []
    related: list[ObjectRef] = []
    for c in concepts:
        said_fine = c.arg("object") if c.kind == "Correct" else None
        if said_fine is not None:  # "the green one is fine": not to be changed
            fine.append(concept_to_ref(as_object(said_fine)))
        elif c.kind == "Objects":  # "the red and the blue (are the same object)"
            pair = [concept_to_ref(as_object(x)) for x in members(c)]
        elif c.isa("Feedback"):
            # the first yes/no answers the robot ("no, that one is fine"); a corrected
            # one ("yes, I mean no") was already replaced by the interpreter's repair
            feedback = feedback if feedback is not None else c.kind
        elif c.isa("Object") or c.isa("Color") or c.isa("Place") or c.isa("Size"):
            objects.append(concept_to_ref(as_object(c)))
        elif c.kind == "Count":
            n = c.arg("nobjects")
            count = n.value() if n is not None else None
            of_them = c.arg("of") is not None  # "they are two objects", not "there are"
        elif c.kind in ("More", "Fewer"):
            by = c.arg("by")
            v = by.value() if by is not None else None
            if v is not None:  # "one more", "one too many": from the robot's count
                delta = v if c.kind == "More" else -v
        elif c.kind == "Number":
            num = c.value()
        elif c.isa("Relation"):
            relation = CONCEPT_RELATION[c.kind]
            landmark = c.arg("b")
            if landmark is not None:
                related.append(concept_to_ref(as_object(landmark)))
        elif c.isa("Action"):
            action = c
            if c.arg("a") is not None:  # "the red one belongs with the green one"
                pair = [concept_to_ref(as_object(x)) for x in (c.arg("a"), c.arg("b")) if x]
            about = c.arg("object")
            if c.kind == "Split" and about is not None and about.kind != "Anaphora":
                # "the yellow one is wrong, it is two boxes": the "it" after it is this one
                in_actions.append(concept_to_ref(as_object(about)))
    bare = action is None and relation is None and count is None and num is None
    if objects and bare and all(o.ref == ANAPHORA for o in objects):
        objects = []  # a bare "that" / "it" says nothing ("just like that")
    return Parts(
        feedback,
        objects,
        count,
        num,
        relation,
        action,
        pair,
        fine,
        of_them,
        delta,
        in_actions=in_actions,
        related=related,
    )


# A "yes" phrase of only these words ("it is", "they are") is a copula: "it's six" states.
COPULA = frozenset({"it", "is", "they", "are", "that", "this", "those", "these", "there"})


def denied_after_naming(interp: Interpretation) -> bool:
    """Whether a denial follows the object named with no claim after it ("the left one isn't
    two objects", "the yellow one is not a single object"); a negated reference ("the yellow
    one, not the green one") is not one."""
    denied = False
    named = False
    for c, (a, b) in zip(interp.concepts, interp.spans, strict=True):
        words = interp.words[a:b]
        if c.isa("Object") or c.isa("Color") or c.isa("Place") or c.isa("Size"):
            named = True
        elif c.kind in ("No", "Separate") and named:
            reference = len(words) > 1 and words[0] in ("not", "never") and words[1] in DETERMINERS
            denied = denied or not reference
        elif c.kind in ("Count", "Number", "Split") or c.isa("Relation"):
            denied = False  # "… isn't one object, it's three": a claim follows
    return denied


DETERMINERS = frozenset({"the", "this", "that", "those", "these"})


PRONOUNS_OF_ONE = frozenset({"it", "that", "this"})


def relation_of_it(interp: Interpretation) -> bool:
    """Whether a relation is said with "it", "that" or "this" in the words ("the blue one is
    in front of it", "it's on top of the blue one"): one object related to another."""
    has_relation = any(c.isa("Relation") for c in interp.concepts)
    return has_relation and any(w in PRONOUNS_OF_ONE for w in interp.words)


def relates_to_it(p: Parts, act: DialogAct, R: DialogAct | None) -> bool:
    """Whether ``act``, a split with a relation and no count said, answers the split proposal
    ``R`` with a relation of the segment asked about: among its own parts ("they're stacked")
    or to another object (:attr:`Parts.of_it`: "the blue one is in front of it")."""
    if R is None or R.object is None:
        return False
    asked = R.object
    return (
        R.kind == ActKind.REQUEST_RESEGMENT
        and len(R.objects) < 2
        and R.relation is None
        and act.kind == ActKind.ASSERT_RESEGMENT
        and act.relation is not None
        and p.count is None
        and p.number in (None, 1)  # "one is on top of the other": a pronoun, no count
        and said_of_it(p) is None  # "it is two objects, stacked": a count said of it
        and act.nobjects in (None, 2)
        and (p.of_it or act.object is None or same_object(act.object, asked))
    )


def placed_with_a_yes(p: Parts, act: DialogAct, R: DialogAct | None) -> bool:
    """Whether ``act``, a split built from a relation alone, is said after a yes to the scene
    check ``R`` ("yes, the blue one is in front of it"): the relation places objects the
    person has just called right, with no count and no split word, so nothing is to split."""
    return (
        R is not None
        and R.kind == ActKind.CHECK_SCENE
        and p.feedback == "Yes"
        and act.kind == ActKind.ASSERT_RESEGMENT
        and act.relation is not None
        and p.action is None
        and p.count is None
        and p.number in (None, 1)
        and not p.denied
    )


def placed_apart(p: Parts, R: DialogAct | None) -> str | None:
    """How an answer that places objects one by another answers ``R``: ``"no"`` (two objects
    lie so: not one object, nor a split of the one asked), ``"ask"`` (what to change is not
    known, or a yes contradicts it: the robot asks again) or None (no such answer, or a count
    said decides it).

    Two segments named ("the red one is sitting on the blue one") are a no to the merge of
    those two, and with a no to a split proposal; anything else is asked again. To a merge
    question a placement naming no other segment ("one is stacked on top of the other", "the
    box is sitting on the can") is a no; with a yes or "one object", asked again.
    """
    if p.relation is None or p.count is not None or p.delta is not None or p.pair or R is None:
        return None
    action = p.action.kind if p.action is not None else None
    merge_q = R.kind == ActKind.REQUEST_MERGE
    if p.related:
        named = [o for o in (*p.objects, *p.related) if o.ref != ANAPHORA]
        pair = all(any(fits(o, a) for a in R.objects) for o in named)
        if merge_q and pair and p.feedback != "Yes" and action in (None, "Separate"):
            return "no"
        split_q = R.kind == ActKind.REQUEST_RESEGMENT and len(R.objects) < 2 and R.relation is None
        return "no" if split_q and p.feedback == "No" and action is None else "ask"
    if merge_q and action in (None, "Merge"):
        return "ask" if p.feedback == "Yes" or action == "Merge" else "no"
    return None


def names_its_split(p: Parts) -> bool:
    """Whether the answer says positively, of a segment it names, that it needs splitting
    ("the green one is wrong", "split the green one"), not only "it" or "them"."""
    if p.action is None or p.action.kind != "Split":
        return False
    about = p.action.arg("object")
    return about is not None and about.kind != "Anaphora"


#: "the first one" … "the last one": the candidate of a which question in the order named
ORDER_SAID = {"first": 0, "second": 1, "third": 2, "fourth": 3, "last": -1}
ORDINALS = frozenset(ORDER_SAID)


def ref_key(o: ObjectRef) -> tuple[object, ...]:
    return (o.id, o.color) if o.id is not None else (None, o.color)


def partly_understood(interp: Interpretation) -> bool:
    """Whether words no phrase used may change what the answer means: a "not", "other",
    "except" … left over, a yes and a no, a bare "it is" before a word not understood, or
    any open-class word beside more than a plain yes / no."""
    if interp.reversing or interp.conflicting or interp.dangling_copula:
        return True
    if any(c.kind == "Located" for c in interp.concepts):
        return True  # "the one next to the red": which segment that is, is not known
    only_feedback = all(c.isa("Feedback") for c in interp.concepts)
    return bool(interp.unparsed) and not only_feedback


def unnamed(o: ObjectRef) -> bool:
    """Whether a reference names no segment: no id and no description (a bare "it"; "the
    other one" names the segment besides the one asked about)."""
    return (
        o.id is None and o.color is None and o.place is None and o.size is None and o.ref != OTHER
    )


def same_object(a: ObjectRef, b: ObjectRef) -> bool:
    """Whether two references name the same segment (same id, or the same description)."""
    if a.id is not None and b.id is not None:
        return a.id == b.id
    return same_description(a, b) or fits(a, b) or fits(b, a)


def fits(named: ObjectRef, seg: ObjectRef) -> bool:
    """Whether what ``named`` says (colour, place, size) is true of ``seg``."""
    said = [(named.color, seg.color), (named.place, seg.place), (named.size, seg.size)]
    return any(a is not None for a, _ in said) and all(a is None or a == b for a, b in said)


def said_of_it(p: Parts) -> int | None:
    """The count of "it is N objects" (a split of a bare "it"), else None."""
    a = p.action
    if a is None or a.kind != "Split" or p.in_actions:
        return None
    about, n = a.arg("object"), a.arg("nobjects")
    if about is None or about.kind != "Anaphora" or n is None:
        return None
    return n.value()


def restated_count(p: Parts) -> int | None:
    """The count an answer states of the scene or of "it"/"that" with no segment named, no
    relation and no verb of action ("three", "that is three objects"); None otherwise."""
    if p.objects or p.relation is not None or p.pair:
        return None
    if p.commanded:
        return None
    n: int | None = None
    if p.action is not None:
        about = p.action.arg("object")
        said = p.action.arg("nobjects")
        if p.action.kind != "Split" or about is None or about.kind != "Anaphora":
            return None
        if said is None or p.action.arg("relation") is not None:
            return None
        n = said.value()
    said_n = [x for x in (n, p.count, p.number) if x is not None]
    # one count said once: "yes, two, but one of them is two" says two things
    return said_n[0] if len(said_n) == 1 else None


def denial_before_but(interp: Interpretation) -> Interpretation:
    """A denial of the pair asked ("they are not one object") ends at "but": what follows is
    a claim of its own ("… but the yellow and the red are"), read as after "no, but"."""
    if "but" not in interp.words:
        return _denial_before_a_pair(interp)
    cut = interp.words.index("but")
    before = [k for k, (_, b) in enumerate(interp.spans) if b <= cut]
    after = [k for k, (a, _) in enumerate(interp.spans) if a > cut]
    if not before or not after or len(before) + len(after) != len(interp.concepts):
        return interp
    kinds = {interp.concepts[k].kind for k in before}
    if "Separate" not in kinds or not kinds <= {"Yes", "No", "Separate"}:
        return interp
    if not any(interp.concepts[k].kind in ("Objects", "Merge") for k in after):
        return interp
    start = interp.spans[before[0]][0]
    end = interp.spans[before[-1]][1]
    concepts = (Concept("No"), *(interp.concepts[k] for k in after))
    spans = ((start, end), *(interp.spans[k] for k in after))
    return replace(interp, concepts=concepts, spans=spans)


def _denial_before_a_pair(interp: Interpretation) -> Interpretation:
    """ "They're not one object, the blue and the yellow are": with no "but", a denial of the
    pair asked followed by another pair said to be one ("… are", "… belong together") is read
    as "no, the blue and the yellow are"."""
    kinds = [c.kind for c in interp.concepts]
    if "Objects" not in kinds:
        return interp
    cut = kinds.index("Objects")
    before, after = set(kinds[:cut]), set(kinds[cut:])
    if "Separate" not in before or not before <= {"Yes", "No", "Separate"}:
        return interp
    if not after <= {"Objects", "Merge"}:
        return interp
    if "Merge" not in after and interp.words[-1] not in ("are", "is"):
        return interp  # the pair named, nothing said of it
    start, end = interp.spans[0][0], interp.spans[cut - 1][1]
    concepts = (Concept("No"), *interp.concepts[cut:])
    return replace(interp, concepts=concepts, spans=((start, end), *interp.spans[cut:]))


def within_which(R: DialogAct, obj: ObjectRef, denied: bool = False) -> ObjectRef | None:
    """``obj`` as one of the candidates of "which one do you mean, …?" (their colour).

    None when it does not tell them apart: it fits all of them ("the green one"), or none
    while it names nothing else ("the bigger one" of a left and a right one). Said after a
    no (``denied``), one that fits none names another segment, kept with the candidates'
    colour ("neither, the one in the middle": the middle green one, which the action
    manager looks for among all segments); so is a place or size said of candidates the
    robot named by colour alone ("the one on the left" of the yellow, the red and the
    orange one: the action manager knows where each is). "The first / second … / last
    one" is the candidate the robot named so. Asked with one description the robot
    does not see ("I don't see X — which one do you mean?"), any other reference is kept.
    """
    merged = copy.copy(obj)
    if len(R.objects) == 1:  # "I don't see X — which one do you mean?": any segment but X
        return None if same_description(merged, R.objects[0]) else merged
    order = ORDER_SAID.get(str(merged.place))
    if order is not None and order < len(R.objects):
        # "the first one": the candidate the robot named first
        named = R.objects[order]
        if merged.color is not None and merged.color != named.color:
            return None
        return ObjectRef(color=named.color, place=named.place, size=named.size)
    colors = {o.color for o in R.objects}
    if merged.color is None and len(colors) == 1:
        merged.color = next(iter(colors))
    fit = [c for c in R.objects if fits(merged, c)]
    if 0 < len(fit) < len(R.objects):
        return merged  # one of them, or fewer to choose from (the action manager asks again)
    other = merged.color is not None and merged.color not in colors
    said = bool(merged.place or merged.size)
    # candidates named by colour alone: a place or size said is judged on the segments
    by_colour = all(c.place is None and c.size is None for c in R.objects)
    if not fit and (other or (said and (denied or by_colour))):
        return merged
    return None
