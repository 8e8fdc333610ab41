"""The contextualizer: the person's phrases → a full dialog act, given the dialog history.

It resolves ellipsis ("the yellow one!" after "should I split the green segment?" is
``AssertResegment(object: yellow, nobjects: 2)``; "no, next to each other" after "are the
objects on top of each other?" is ``AssertResegment(relation: NextTo)``), anaphora ("it",
"the segment", "those", "them" → the object in focus, carried as its id), and reads yes / no
as feedback on the robot's last act. To a merge question a "no" is never a merge: "they are
separate", "it is two objects" are a NegFeedback, and a pair the person names ("no, the red
and the green are") is the pair they mean. It monitors what the robot said, and how much of it was
delivered before a barge-in: an act cut off before its content is not answered by "yes".
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.concepts import Concept
from dialog.interpreter import Interpretation, as_object
from dialog.refs import ANAPHORA, CONCEPT_RELATION, concept_to_ref, same_description

# Robot acts after which the person is expected to answer.
QUESTION_KINDS = frozenset({ActKind.CHECK_SCENE, ActKind.REQUEST_RESEGMENT, ActKind.REQUEST_MERGE})


@dataclass
class RobotTurn:
    """One robot act as delivered.

    Attributes:
        act: the surface act (its ObjectRefs carry the segment ids).
        words_total: words in the utterance.
        words_delivered: words said before it ended or was interrupted.
        content_end: words needed for the act's content to be heard.
    """

    act: DialogAct
    words_total: int
    words_delivered: int
    content_end: int

    @property
    def complete(self) -> bool:
        """Whether the act's content was delivered."""
        return self.words_delivered >= self.content_end


@dataclass(frozen=True)
class _Parts:
    feedback: str | None
    objects: list[ObjectRef]
    count: int | None
    number: int | None
    relation: Relation | None
    action: Concept | None
    pair: list[ObjectRef]


def _parts(concepts: tuple[Concept, ...]) -> _Parts:
    feedback: str | None = None
    objects: list[ObjectRef] = []
    count: int | None = None
    num: int | None = None
    relation: Relation | None = None
    action: Concept | None = None
    pair: list[ObjectRef] = []
    for c in concepts:
        if c.kind == "Objects":  # "the red and the blue (are the same object)"
            pair = [concept_to_ref(as_object(x)) for x in (c.arg("a"), c.arg("b")) if x]
        elif c.isa("Feedback"):
            # the first yes/no answers the robot ("no, that one is fine"); a corrected
            # one ("yes, I mean no") was already replaced by the interpreter's repair
            feedback = feedback if feedback is not None else c.kind
        elif c.isa("Object") or c.isa("Color") or c.isa("Place") or c.isa("Size"):
            objects.append(concept_to_ref(as_object(c)))
        elif c.kind == "Count":
            n = c.arg("nobjects")
            count = n.value() if n is not None else None
        elif c.kind == "Number":
            num = c.value()
        elif c.isa("Relation"):
            relation = CONCEPT_RELATION[c.kind]
        elif c.isa("Action"):
            action = c
    bare = action is None and relation is None and count is None and num is None
    if objects and bare and all(o.ref == ANAPHORA for o in objects):
        objects = []  # a bare "that" / "it" says nothing ("just like that")
    return _Parts(feedback, objects, count, num, relation, action, pair)


def _fits(named: ObjectRef, seg: ObjectRef) -> bool:
    """Whether what ``named`` says (colour, place, size) is true of ``seg``."""
    said = [(named.color, seg.color), (named.place, seg.place), (named.size, seg.size)]
    return any(a is not None for a, _ in said) and all(a is None or a == b for a, b in said)


class Contextualizer:
    """Keeps the dialog history and contextualizes the person's interpretations."""

    def __init__(self) -> None:
        self.history: list[tuple[str, DialogAct]] = []
        self.last_robot: RobotTurn | None = None
        self.focus: ObjectRef | None = None

    # ------------------------------------------------------------------ self-monitoring

    def robot_said(
        self, act: DialogAct, words_total: int, words_delivered: int, content_end: int
    ) -> None:
        """Record a robot act as it was delivered (self-monitoring).

        Args:
            act: the surface act.
            words_total: words of the utterance.
            words_delivered: words said before the end or a barge-in.
            content_end: words after which the act's content was said.
        """
        if words_delivered <= 0:
            return
        turn = RobotTurn(act, words_total, words_delivered, content_end)
        self.history.append(("robot", act))
        if (
            act.kind in QUESTION_KINDS
            or self.last_robot is None
            or act.kind in (ActKind.REQUEST_HOLD, ActKind.CONFIRM_SCENE)
        ):
            self.last_robot = turn
        if act.kind == ActKind.SCENE:
            self.focus = None
        if turn.complete and act.object is not None and not act.objects:
            self.focus = copy.copy(act.object)

    # ------------------------------------------------------------------ interpretation

    def _resolve(self, ref: ObjectRef) -> ObjectRef:
        if ref.ref == ANAPHORA and self.focus is not None:
            out = copy.copy(self.focus)
            out.ref = ANAPHORA
            return out
        return ref

    def contextualize(self, interp: Interpretation, text: str = "") -> DialogAct | None:
        """The person's act in context, or None when nothing was understood.

        Args:
            interp: the interpreter's result for the utterance.
            text: the words as typed or recognised (kept in the act).
        """
        if not interp.understood:
            return None
        act = self._decide(_parts(interp.concepts))
        if act is None:
            return None
        act.speaker = "user"
        act.text = text
        self.history.append(("user", act))
        if act.object is not None and not act.object.is_empty():
            self.focus = copy.copy(act.object)
        return act

    def _decide(self, p: _Parts) -> DialogAct | None:
        act = self._decide_act(p)
        if act is not None and act.kind == ActKind.ASSERT_RESEGMENT and act.nobjects == 1:
            # "it is one (object)": the segment is a single object, nothing to split
            return DialogAct(ActKind.NEG_FEEDBACK)
        if act is not None and act.kind == ActKind.ASSERT_MERGE:
            ids = [o.id for o in act.objects if o.id is not None]
            if len(set(ids)) < len(ids):
                # a merge needs two different segments: never one segment with itself
                return DialogAct(ActKind.NEG_FEEDBACK) if p.feedback == "No" else None
        return act

    def _decide_act(self, p: _Parts) -> DialogAct | None:
        turn = self.last_robot
        R = turn.act if turn is not None else None
        complete = turn.complete if turn is not None else False
        if p.count == 0 and not (R is not None and R.kind == ActKind.CHECK_SCENE):
            # "there is nothing …" only answers "is the table empty?"
            p = replace(p, count=None)
        if (
            R is not None
            and R.kind == ActKind.CHECK_SCENE
            and R.nobjects is not None
            and complete
            and p.feedback != "No"
            and not p.objects
            and p.action is None
            and R.nobjects in (p.count, p.number)
        ):
            # the robot's own count said back ("yes, only two", "exactly two"): a confirmation
            return DialogAct(ActKind.CONFIRM_SCENE)
        obj = self._resolve(p.objects[-1]) if p.objects else None

        if p.action is not None and p.action.kind == "Explore":
            return DialogAct(ActKind.EXPLORE)
        if R is not None and R.kind == ActKind.REQUEST_MERGE:
            got = self._after_merge(R, complete, p)
            if got is not None:
                return got
        if p.action is not None and p.action.kind == "Separate":
            if R is not None and R.kind == ActKind.REQUEST_RESEGMENT and R.object is not None:
                # "yes, two separate objects": the segment asked about holds several
                return DialogAct(
                    ActKind.ASSERT_RESEGMENT,
                    object=copy.copy(R.object),
                    nobjects=R.nobjects if R.nobjects is not None else 2,
                    relation=p.relation if p.relation is not None else R.relation,
                )
            return DialogAct(ActKind.NEG_FEEDBACK) if p.feedback == "No" else None
        if (
            p.action is not None
            and p.action.kind == "Merge"
            and p.action.arg("objects") is None
            and p.action.arg("color") is None
        ):
            if len(p.pair) == 2:  # "the red and the green are the same object"
                return DialogAct(ActKind.ASSERT_MERGE, objects=[self._resolve(o) for o in p.pair])
            if R is not None and R.kind == ActKind.REQUEST_RESEGMENT:
                # "it is one object" to "should I split …?": do not split
                return DialogAct(ActKind.NEG_FEEDBACK)
        if p.action is not None and p.action.kind == "Merge":
            objs = p.action.arg("objects")
            if objs is not None:
                pair = [
                    self._resolve(concept_to_ref(as_object(x)))
                    for x in (objs.arg("a"), objs.arg("b"))
                    if x is not None
                ]
                return DialogAct(ActKind.ASSERT_MERGE, objects=pair)
            col = p.action.arg("color")
            if col is not None:  # "merge the two yellow ones"
                cref = concept_to_ref(col)
                other = [o for o in p.objects if o.color is not None and o.color != cref.color]
                if other:  # "the red and the blue segments are one object": two colours
                    return DialogAct(ActKind.ASSERT_MERGE, objects=[other[-1], cref])
                return DialogAct(ActKind.ASSERT_MERGE, objects=[cref, copy.copy(cref)])
            if R is not None and R.kind == ActKind.REQUEST_MERGE:
                return DialogAct(ActKind.ASSERT_MERGE, objects=[copy.copy(o) for o in R.objects])
            return DialogAct(
                ActKind.ASSERT_MERGE,
                objects=[copy.copy(self.focus)] if self.focus is not None else [],
            )
        if p.action is not None and p.action.kind == "Split":
            o = p.action.arg("object")
            named = [x for x in p.objects if x.ref != ANAPHORA]
            ref = concept_to_ref(as_object(o)) if o is not None else obj
            if ref is not None and ref.ref == ANAPHORA and named:
                ref = named[-1]  # "the yellow one, it is two boxes": the one just named
            ref = self._resolve(ref) if ref is not None else None
            if R is not None and R.kind == ActKind.REQUEST_RESEGMENT and R.objects:
                if named and (ref is None or ref.ref == ANAPHORA):
                    ref = named[-1]
                if ref is not None:  # "the left one is two objects" to "which one …?"
                    ref = self._within_which(R, ref)
            n_c = p.action.arg("nobjects")
            n = n_c.value() if n_c is not None else None
            if n is None and R is not None and R.kind == ActKind.REQUEST_RESEGMENT:
                n = R.nobjects
            return DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=ref,
                nobjects=n if n is not None else 2,
                relation=p.relation,
            )

        if R is not None and R.kind == ActKind.REQUEST_RESEGMENT:
            return self._after_resegment(R, complete, p, obj)
        if p.count is not None:
            return DialogAct(ActKind.ASSERT_SCENE, nobjects=p.count)
        if R is not None and R.kind == ActKind.CHECK_SCENE:
            if p.number is not None and obj is None:
                return DialogAct(ActKind.ASSERT_SCENE, nobjects=p.number)
            if obj is None and p.relation is None:
                if p.feedback == "Yes" and complete:
                    return DialogAct(ActKind.CONFIRM_SCENE)
                if p.feedback == "Yes":
                    return DialogAct(ActKind.POS_FEEDBACK)
                if p.feedback == "No":
                    return DialogAct(ActKind.NEG_FEEDBACK)
        if obj is not None or p.relation is not None:
            return DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=obj if obj is not None else self._focus_ref(),
                nobjects=p.number if p.number is not None else 2,
                relation=p.relation,
            )
        if p.number is not None:
            return DialogAct(ActKind.ASSERT_SCENE, nobjects=p.number)
        if p.feedback == "Yes":
            return DialogAct(ActKind.POS_FEEDBACK)
        if p.feedback == "No":
            return DialogAct(ActKind.NEG_FEEDBACK)
        return None

    @staticmethod
    def _within_which(R: DialogAct, obj: ObjectRef) -> ObjectRef:
        """``obj`` as one of the candidates of "which one do you mean, …?" (their colour)."""
        merged = copy.copy(obj)
        colors = {o.color for o in R.objects}
        if merged.color is None and len(colors) == 1:
            merged.color = next(iter(colors))
        return merged

    def _after_merge(self, R: DialogAct, complete: bool, p: _Parts) -> DialogAct | None:
        """The answer to "are the X and the Y one object?"; None: decided elsewhere.

        "One object" is a merge; "it is two objects", "the red and the blue are two objects"
        say they are separate; "there are three objects" counts the scene. A pair the person
        names is the pair they mean ("no, the red and the green are"); a "no" is never turned
        into a merge of the pair asked about.
        """
        asked = [copy.copy(o) for o in R.objects]
        if p.count is not None and p.count != 1 and not p.pair:
            return DialogAct(ActKind.ASSERT_SCENE, nobjects=p.count)  # "there are two objects"
        n = p.count
        if n is None and p.action is not None and p.action.kind == "Split":
            about = p.action.arg("object")
            if about is None or about.kind == "Anaphora":
                n_c = p.action.arg("nobjects")  # "no, it is two objects"
                n = n_c.value() if n_c is not None else 2
        if n is None and not p.objects and p.action is None and p.pair == []:
            n = p.number
        if p.action is not None and p.action.kind == "Separate":
            return DialogAct(ActKind.NEG_FEEDBACK)
        if n is not None and not p.objects:
            if n == 1:
                return DialogAct(ActKind.ASSERT_MERGE, objects=asked)
            if n == len(asked):
                return DialogAct(ActKind.NEG_FEEDBACK)
            return DialogAct(ActKind.ASSERT_SCENE, nobjects=n)
        if len(p.pair) == 2:
            named = [self._resolve(o) for o in p.pair]
            same = all(any(_fits(x, a) for a in asked) for x in named)
            if same:
                if p.feedback == "No" and (p.action is None or p.action.kind != "Merge"):
                    return DialogAct(ActKind.NEG_FEEDBACK)
                return DialogAct(ActKind.ASSERT_MERGE, objects=asked)
            if p.action is None or p.action.kind == "Merge":
                return DialogAct(ActKind.ASSERT_MERGE, objects=named)
        if p.action is not None:
            return None
        if p.feedback == "Yes" and complete and not p.objects:
            return DialogAct(ActKind.ASSERT_MERGE, objects=asked)
        if p.feedback == "No" and not p.objects:
            return DialogAct(ActKind.NEG_FEEDBACK)
        return None

    def _focus_ref(self) -> ObjectRef | None:
        if self.focus is None:
            return None
        out = copy.copy(self.focus)
        out.ref = ANAPHORA
        return out

    def _after_resegment(
        self, R: DialogAct, complete: bool, p: _Parts, obj: ObjectRef | None
    ) -> DialogAct | None:
        asked = copy.copy(R.object) if R.object is not None else None
        if R.objects and obj is not None:
            # answer to "which one do you mean, the left green one or the right one?"
            return DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=self._within_which(R, obj),
                nobjects=R.nobjects,
                relation=p.relation if p.relation is not None else R.relation,
            )
        if p.count is not None and obj is None:
            if p.feedback == "Yes" or p.relation is not None:
                # "yes, three objects" / "three objects, side by side": about the segment
                return DialogAct(
                    ActKind.ASSERT_RESEGMENT,
                    object=asked,
                    nobjects=p.count,
                    relation=p.relation if p.relation is not None else R.relation,
                )
            return DialogAct(ActKind.ASSERT_SCENE, nobjects=p.count)
        if obj is not None:
            same = obj.ref == ANAPHORA or (
                asked is not None
                and (same_description(obj, asked) or (obj.id is not None and obj.id == asked.id))
            )
            if same:
                if p.feedback == "No" and p.relation is None:
                    return DialogAct(ActKind.NEG_FEEDBACK)
                return DialogAct(
                    ActKind.ASSERT_RESEGMENT,
                    object=asked if asked is not None else obj,
                    nobjects=p.number if p.number is not None else R.nobjects,
                    relation=p.relation if p.relation is not None else R.relation,
                )
            return DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=obj,
                nobjects=p.number if p.number is not None else R.nobjects,
                relation=p.relation,
            )
        if p.relation is not None:
            return DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=asked,
                nobjects=p.number if p.number is not None else R.nobjects,
                relation=p.relation,
            )
        if p.number is not None:
            return DialogAct(
                ActKind.ASSERT_RESEGMENT, object=asked, nobjects=p.number, relation=R.relation
            )
        if p.feedback == "Yes":
            if not complete:
                return DialogAct(ActKind.POS_FEEDBACK)
            return DialogAct(
                ActKind.ASSERT_RESEGMENT, object=asked, nobjects=R.nobjects, relation=R.relation
            )
        if p.feedback == "No":
            return DialogAct(ActKind.NEG_FEEDBACK)
        return None
