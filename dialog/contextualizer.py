"""The contextualizer: the person's phrases → a full dialog act, given the dialog history.

It resolves ellipsis ("the yellow one!" after "should I split the green segment?" is
``AssertResegment(object: yellow, nobjects: 2)``; "no, next to each other" after "are the
objects on top of each other?" is ``AssertResegment(relation: NextTo)``), anaphora ("it",
"the segment", "those", "them" → the object in focus, carried as its id), and reads yes / no
as feedback on the robot's last act. To a merge question a "no" is never a merge: "they are
separate", "it is two objects" are a NegFeedback, and a pair the person names ("no, the red
and the green are") is the pair they mean. It monitors what the robot said, and how much of it was
delivered before a barge-in: an act cut off before its content is not answered by "yes".

Why one module of this size: the steps of the decision (the robot's count, an action said,
the answer to each question kind) read the same dialog state and fall through to each other
in order; split over modules, that order would have to be followed across files. The parts
an answer's phrases say are in :mod:`dialog.answer_parts`.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace

from bus.acts import ActKind, DialogAct, ObjectRef
from dialog.answer_parts import (
    COPULA,
    ORDINALS,
    Parts,
    denial_before_but,
    denied_after_naming,
    fits,
    names_its_split,
    partly_understood,
    parts_of,
    placed_apart,
    placed_with_a_yes,
    ref_key,
    relates_to_it,
    relation_of_it,
    restated_count,
    said_of_it,
    same_object,
    unnamed,
    within_which,
)
from dialog.assessments import assessed, consents_by_assessment
from dialog.concepts import Concept
from dialog.interpreter import Interpretation, as_object
from dialog.refs import ANAPHORA, OTHER, concept_to_ref, members, same_description
from dialog.told_counts import one_of_them, told_by_one_of_them
from dialog.wordlists import ACTION_VERBS

# Robot acts after which the person is expected to answer.
QUESTION_KINDS = frozenset({ActKind.CHECK_SCENE, ActKind.REQUEST_RESEGMENT, ActKind.REQUEST_MERGE})
#: The person's acts that change the segmentation (or end the dialog keeping it as it is).
CHANGING = frozenset({ActKind.ASSERT_RESEGMENT, ActKind.ASSERT_MERGE, ActKind.CONFIRM_SCENE})
#: … and those that change what the robot believes of the scene (a count).
DECISIVE = CHANGING | {ActKind.ASSERT_SCENE}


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


class _Undecided:
    """A step of the decision that leaves the act to the next step."""


UNDECIDED = _Undecided()


class Contextualizer:
    """Keeps the dialog history and contextualizes the person's interpretations."""

    def __init__(self) -> None:
        self.history: list[tuple[str, DialogAct]] = []
        self.last_robot: RobotTurn | None = None
        self.focus: ObjectRef | None = None
        #: the count of the scene the analysis asks the person to check ("is this correct?"
        #: says none): what "one missing" is told from
        self.shown: int | None = None
        #: whether the segments were told (only then can "the other one" be resolved)
        self.scene_known = False

    def analysis_said(self, acts: tuple[DialogAct, ...]) -> None:
        """Note the count of the scene the analysis shows or checks."""
        for a in acts:
            if a.kind == ActKind.SCENE:
                self.shown = len(a.objects)
                self.scene_known = True
            elif a.kind == ActKind.CHECK_SCENE and a.nobjects is not None:
                self.shown = a.nobjects

    def _stated(self) -> int | None:
        """The count the robot's count check is about (said, or shown), else None."""
        R = self.last_robot.act if self.last_robot is not None else None
        if R is None or R.kind != ActKind.CHECK_SCENE:
            return None
        return R.nobjects if R.nobjects is not None else self.shown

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
        if turn.complete and act.object is not None and len(act.objects) < 2:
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
        interp = self._places_for_which(interp)
        interp = denial_before_but(interp)
        p = parts_of(interp.concepts)
        said_yes = any(
            c.kind == "Yes" and any(w not in COPULA for w in interp.words[a:b])
            for c, (a, b) in zip(interp.concepts, interp.spans, strict=True)
        )
        commanded = any(w in ACTION_VERBS for w in interp.words)
        turn = self.last_robot
        R, complete = (turn.act, turn.complete) if turn is not None else (None, False)
        held = one_of_them(interp)  # "one of them is two objects": one segment, not the scene
        if held is not None:
            act = told_by_one_of_them(R, complete, self._stated(), held)
        else:
            p = replace(
                p,
                said_yes=said_yes,
                denied=denied_after_naming(interp),
                commanded=commanded,
                of_it=relation_of_it(interp),
            )
            # "that looks right" to "should I split X?": the proposal assessed, a yes
            consent = consents_by_assessment(R, complete, interp, p)
            act = self._decide(consent if consent is not None else p)
        if act is None:
            return None
        if not self.scene_known and any(o.ref == OTHER for o in (act.object, *act.objects) if o):
            return None  # "the other one" with no segments told: which one is not known
        if act.kind in CHANGING and partly_understood(interp):
            # only partly understood: an act that changes the segmentation is not taken on
            # a partial reading (the robot asks again)
            return None
        if act.kind == ActKind.ASSERT_SCENE and (interp.reversing or interp.conflicting):
            return None  # "two plus one", "three, no other": a word that changes the count
        if act.kind in DECISIVE and interp.only_respelled:
            return None  # "stop" read as "top": a slip alone does not change the scene
        if act.kind in DECISIVE and interp.doubtful:
            return None  # "maybe three", "the left or the right one": the robot asks again
        if act.kind in CHANGING and self._judged_by_looks(interp):
            return None  # "it looks fine" to "should I split it?": of the segment, not a yes
        act.speaker = "user"
        act.text = text
        self.history.append(("user", act))
        if act.object is not None and not act.object.is_empty():
            self.focus = copy.copy(act.object)
        return act

    def _judged_by_looks(self, interp: Interpretation) -> bool:
        """Whether a yes said how the segments look ("it seems okay", "yes, it looks fine")
        answers a question that proposes a change: it judges them as they are, so it is no
        consent to change them (to "is this correct?" it is a yes; "looks good", "that looks
        right" assess the proposal: :mod:`dialog.assessments`)."""
        R = self.last_robot.act if self.last_robot is not None else None
        if R is None or R.kind == ActKind.CHECK_SCENE:
            return False
        if R.kind == ActKind.REQUEST_RESEGMENT and R.relation is not None:
            return False  # to a relation question the split is agreed: looks judge the relation
        if not any(c.kind == "Yes" for c in interp.concepts):
            return False
        return assessed(interp) == "segment"

    def _places_for_which(self, interp: Interpretation) -> Interpretation:
        """A bare "right" to "which one do you mean, the left … or the right …?" is the place,
        not a yes (a which-question is not answered by yes); elsewhere it is left as read."""
        R = self.last_robot.act if self.last_robot is not None else None
        if R is None or R.kind != ActKind.REQUEST_RESEGMENT or len(R.objects) < 2:
            return interp
        if any(c.isa("Object") or c.isa("Place") for c in interp.concepts):
            return interp  # "right, the left one": the place is said
        places = {o.place for o in R.objects}
        concepts = list(interp.concepts)
        for k, (c, (a, b)) in enumerate(zip(interp.concepts, interp.spans, strict=True)):
            said = interp.words[a:b]
            if c.kind == "Yes" and said in (("right",), ("the", "right")) and "rightmost" in places:
                concepts[k] = Concept("Object", {"place": Concept("Rightmost")})
        return replace(interp, concepts=tuple(concepts))

    def _decide(self, p: Parts) -> DialogAct | None:
        act = self._decide_act(p)
        if act is not None and any(
            o is not None and o.place in ORDINALS for o in [act.object, *act.objects]
        ):
            return None  # "the first one" with no list of candidates to count in
        if act is not None and p.feedback == "No" and self._is_yes(act):
            if names_its_split(p):
                # "no, the green one is wrong" to "should I split the green one?": the no and
                # the claim contradict each other, the robot asks again
                return None
            # "no, they are not the same object", "no, they're not stacked": a no never
            # does what the robot proposed
            return DialogAct(ActKind.NEG_FEEDBACK)
        R = self.last_robot.act if self.last_robot is not None else None
        if act is not None and p.feedback == "No" and relates_to_it(p, act, R):
            # "no, they're stacked", "no, the blue one is in front of it" to "should I split
            # X?": the no denies the split, the relation describes X among its neighbours
            return DialogAct(ActKind.NEG_FEEDBACK)
        if act is not None and placed_with_a_yes(p, act, R):
            return DialogAct(ActKind.CONFIRM_SCENE)  # the yes, the relation a description
        if p.fine:
            return self._with_fine(act, p)
        if act is not None and act.kind == ActKind.ASSERT_RESEGMENT and p.denied:
            # a denial said of the object named, with no claim after it ("the left one
            # isn't two objects"): nothing to split on it; of the segment asked about, a no
            asked = R.object if R is not None and len(R.objects) < 2 else None
            named = [o for o in p.objects if o.ref != ANAPHORA]
            if asked is not None and all(same_object(o, asked) for o in named):
                return DialogAct(ActKind.NEG_FEEDBACK)
            return None
        if (
            act is not None
            and act.kind == ActKind.ASSERT_RESEGMENT
            and (act.object is None or unnamed(act.object))
            and not (R is not None and R.kind == ActKind.REQUEST_RESEGMENT)
        ):
            # "one of them is two" with no segment in focus: which segment is not known;
            # "no, it's wrong" to "is this correct?" is a no, "it's wrong, there are four"
            # the count said
            checked = R is not None and R.kind == ActKind.CHECK_SCENE
            if checked and p.count is not None and p.count > 0 and not p.objects:
                return DialogAct(ActKind.ASSERT_SCENE, nobjects=p.count)
            said_n = said_of_it(p)
            if checked and said_n is not None and said_n > 1 and not p.objects and not p.pair:
                # "no, it's three objects" to "is this correct?": with no segment named or
                # in focus, "it" is the scene; "it's just two things" to "I think there are
                # two objects" says the robot's count back
                if R is not None and said_n == R.nobjects and p.feedback != "No":
                    return DialogAct(ActKind.CONFIRM_SCENE)
                return DialogAct(ActKind.ASSERT_SCENE, nobjects=said_n)
            if checked and (p.feedback == "No" or (not p.objects and p.relation is None)):
                return DialogAct(ActKind.NEG_FEEDBACK)  # "(no,) it's wrong"
            return None
        if act is not None and act.kind == ActKind.ASSERT_RESEGMENT and p.action is None:
            described = {(o.color, o.place, o.size) for o in p.objects if o.ref != ANAPHORA}
            if len(described) >= 2:
                # two different objects named and neither corrects the other ("the red one
                # is a cup and the blue one …"): which one is meant is not known
                return None
        if act is not None and act.kind == ActKind.ASSERT_RESEGMENT and act.nobjects == 1:
            # "it is one (object)": the segment is a single object, nothing to split
            return DialogAct(ActKind.NEG_FEEDBACK)
        if act is not None and act.kind == ActKind.ASSERT_MERGE:
            ids = [o.id for o in act.objects if o.id is not None]
            if len(set(ids)) < len(ids):
                # a merge needs two different segments: never one segment with itself
                return DialogAct(ActKind.NEG_FEEDBACK) if p.feedback == "No" else None
        return act

    def _decide_act(self, p: Parts) -> DialogAct | None:
        """The act, in steps: the robot's own count said back or told from, what the person
        asked to do (explore, merge, split, keep apart), then the answer to the question."""
        turn = self.last_robot
        R = turn.act if turn is not None else None
        complete = turn.complete if turn is not None else False
        if p.count == 0 and not (R is not None and R.kind == ActKind.CHECK_SCENE):
            # "there is nothing …" only answers "is the table empty?"
            p = replace(p, count=None)
        placed = placed_apart(p, R)  # "one is stacked on the other" to a merge question
        if placed is not None:
            return DialogAct(ActKind.NEG_FEEDBACK) if placed == "no" else None
        got = self._about_the_count(R, complete, p)
        if not isinstance(got, _Undecided):
            return got
        obj = self._resolve(p.objects[-1]) if p.objects else None
        got = self._by_action(R, complete, p, obj)
        if not isinstance(got, _Undecided):
            return got
        return self._by_question(R, complete, p, obj)

    def _about_the_count(
        self, R: DialogAct | None, complete: bool, p: Parts
    ) -> DialogAct | _Undecided | None:
        """The robot's own count said back, denied, contradicted or told from ("you missed
        one"); undecided when the answer is not about it."""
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
        # a yes, said outright, to the robot's count check
        yes_at_check = (
            R is not None
            and R.kind == ActKind.CHECK_SCENE
            and complete
            and p.feedback == "Yes"
            and p.said_yes
            and p.delta is None
        )
        restated = restated_count(p)
        if R is not None and yes_at_check and restated is not None:
            if R.nobjects is not None and restated != R.nobjects:
                # "yes, three" to "I think there are two": a yes and a contradiction, ask again
                return None
            # "yes, three objects", "yes that is three objects" to "is this correct?": the
            # yes answers, the count restates what the person sees; a yes never changes it
            return DialogAct(ActKind.CONFIRM_SCENE)
        if (
            R is not None
            and yes_at_check
            and not p.objects
            and p.action is None
            and (p.count, p.number) != (None, None)
        ):
            if R.nobjects is None:
                # "yes, three objects" to "is this correct?": the yes answers, the count
                # restates what the person sees
                return DialogAct(ActKind.CONFIRM_SCENE)
            # "yes, three" to "I think there are two": a yes and a contradiction, ask again
            return None
        if (
            R is not None
            and R.kind == ActKind.CHECK_SCENE
            and R.nobjects is not None
            and p.feedback == "No"
            and p.count is None
            and R.nobjects == p.number
            and not p.objects
            and p.action is None
        ):
            # "two is wrong", "two? no": the robot's own count denied
            return DialogAct(ActKind.NEG_FEEDBACK)
        if p.delta is not None:
            # "you missed one", "one too many": only the robot's own count tells how many
            if (R is None or R.kind != ActKind.CHECK_SCENE) and p.feedback == "No":
                return UNDECIDED  # "no, another one" to "should I split X?": the no answers
            said = self._stated()
            if said is None and p.count is not None and p.count > 0 and not p.objects:
                return DialogAct(ActKind.ASSERT_SCENE, nobjects=p.count)  # "…, so three"
            if said is None or p.objects:
                return None
            total = said + p.delta
            if any(n is not None and n != total for n in (p.count, p.number)):
                return None  # "three, you missed one" agrees; "four, one more" does not
            return DialogAct(ActKind.ASSERT_SCENE, nobjects=total) if total > 0 else None
        return UNDECIDED

    def _by_action(
        self, R: DialogAct | None, complete: bool, p: Parts, obj: ObjectRef | None
    ) -> DialogAct | _Undecided | None:
        """What the person asked for or said of the segments (explore, keep apart, merge,
        split), and any answer to a merge question; undecided when nothing was."""
        if p.action is not None and p.action.kind == "Explore":
            return DialogAct(ActKind.EXPLORE)
        if R is not None and R.kind == ActKind.REQUEST_MERGE:
            got = self._after_merge(R, complete, p)
            if got is not None:
                return got
            if p.action is None:
                # an object or relation alone to "are the X and the Y one object?" ("no, the
                # blue is part of the yellow"): not a request to split anything
                return DialogAct(ActKind.NEG_FEEDBACK) if p.feedback == "No" else None
        if p.action is None:
            return UNDECIDED
        if p.action.kind == "Separate":
            return self._said_separate(R, p)
        if p.action.kind == "Merge":
            return self._said_merge(R, p, p.action)
        if p.action.kind == "Split":
            return self._said_split(R, p, p.action, obj)
        return UNDECIDED

    def _said_separate(self, R: DialogAct | None, p: Parts) -> DialogAct | None:
        """ "(they are) separate (objects)": of the segment asked to split, that it holds
        several; otherwise a no, or nothing settled."""
        named = [o for o in p.objects if o.ref != ANAPHORA]
        if (
            R is not None
            and R.object is not None
            and any(not same_object(o, R.object) for o in named)
        ):
            # "the yellow one is separate" to "should I split the green one?": another
            # object said to be apart, nothing asked of it is settled
            return None
        if R is not None and R.kind == ActKind.REQUEST_RESEGMENT and R.object is not None:
            # "yes, two separate objects": the segment asked about holds several
            return DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=copy.copy(R.object),
                nobjects=R.nobjects if R.nobjects is not None else 2,
                relation=p.relation if p.relation is not None else R.relation,
            )
        return DialogAct(ActKind.NEG_FEEDBACK) if p.feedback == "No" else None

    def _said_merge(self, R: DialogAct | None, p: Parts, action: Concept) -> DialogAct | None:
        """ "Merge …", "… are one object": the pair named, the colour's two segments, the
        pair asked about, or the segment in focus; "it is one object" to a split question
        is a no."""
        objs, col = action.arg("objects"), action.arg("color")
        if objs is None and col is None:
            if len(p.pair) == 2 and same_description(p.pair[0], p.pair[1]):
                return None  # one segment named twice: not two to merge
            if len(p.pair) >= 2:  # "the red and the green (and the blue) are the same object"
                return DialogAct(ActKind.ASSERT_MERGE, objects=[self._resolve(o) for o in p.pair])
            if R is not None and R.kind == ActKind.REQUEST_RESEGMENT:
                # "it is one object" to "should I split …?": do not split
                return DialogAct(ActKind.NEG_FEEDBACK)
            if R is not None and R.kind == ActKind.CHECK_SCENE and not p.objects:
                # "no, it's one object" to "I think there are two objects": a count
                return DialogAct(ActKind.ASSERT_SCENE, nobjects=1)
        if objs is not None:
            pair = [self._resolve(concept_to_ref(as_object(x))) for x in members(action)]
            return DialogAct(ActKind.ASSERT_MERGE, objects=pair)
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

    def _said_split(
        self, R: DialogAct | None, p: Parts, action: Concept, obj: ObjectRef | None
    ) -> DialogAct | None:
        """ "Split …", "… is two objects", "… is wrong": the segment said (or just named), as
        one of the candidates of a which-question."""
        o = action.arg("object")
        # objects named before, as such or in an earlier action ("the yellow one is wrong,
        # it is two boxes")
        named = [*p.in_actions, *(x for x in p.objects if x.ref != ANAPHORA)]
        ref = concept_to_ref(as_object(o)) if o is not None else obj
        if ref is not None and ref.ref == ANAPHORA and named:
            ref = named[-1]  # "the yellow one, it is two boxes": the one just named
        ref = self._resolve(ref) if ref is not None else None
        if R is not None and R.kind == ActKind.REQUEST_RESEGMENT and len(R.objects) >= 2:
            if named and (ref is None or ref.ref == ANAPHORA):
                ref = named[-1]
            if ref is not None:  # "the left one is two objects" to "which one …?"
                ref = within_which(R, ref)
                if ref is None:
                    return None
        n_c = action.arg("nobjects")
        n = n_c.value() if n_c is not None else None
        if n is None and R is not None and R.kind == ActKind.REQUEST_RESEGMENT:
            n = R.nobjects
        return DialogAct(
            ActKind.ASSERT_RESEGMENT,
            object=ref,
            nobjects=n if n is not None else 2,
            relation=p.relation,
        )

    def _by_question(
        self, R: DialogAct | None, complete: bool, p: Parts, obj: ObjectRef | None
    ) -> DialogAct | None:
        """The answer read against the robot's question, with no action said."""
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

    def _with_fine(self, act: DialogAct | None, p: Parts) -> DialogAct | None:
        """The act when the person said an object is fine as it is ("the green one is fine",
        "the green one is fine, split the yellow one"): that object is never changed; said of
        the segment the robot asked to split, it is a no."""
        R = self.last_robot.act if self.last_robot is not None else None
        fine = [self._resolve(o) for o in p.fine]
        if (
            R is not None
            and R.kind == ActKind.REQUEST_RESEGMENT
            and R.relation is not None
            and p.feedback != "No"
            and all(unnamed(f) or f.ref == ANAPHORA for f in p.fine)
            and not p.objects
            and (act is None or act.kind == ActKind.ASSERT_RESEGMENT)
        ):
            # "that looks right to me", "that's fine" to "are the objects on top of each
            # other?": the split is agreed, the assessment is of the relation asked, a yes
            return self._decide_act(replace(p, fine=[], feedback="Yes", said_yes=True))
        if act is not None and act.kind == ActKind.ASSERT_RESEGMENT and act.object is not None:
            touched = act.object
            if unnamed(touched):
                return None  # "the yellow one is fine, it's two boxes": which one is not known
            if any(same_object(f, touched) for f in fine):
                return None
            return act
        if (
            R is not None
            and R.kind == ActKind.CHECK_SCENE
            and self.last_robot is not None
            and self.last_robot.complete
            and p.feedback != "No"
            and all(unnamed(f) or (f.ref == ANAPHORA and f.id is None) for f in fine)
            and not p.objects
            and p.count is None
            and p.number is None
        ):
            # "it looks fine", "(yes,) that is fine" to "is this correct?": the scene is
            return DialogAct(ActKind.CONFIRM_SCENE)
        if act is not None and act.kind in CHANGING:
            return None
        if act is not None:
            return act
        if R is not None and R.kind == ActKind.REQUEST_RESEGMENT and len(R.objects) < 2:
            asked = R.object
            if asked is not None and any(f.ref == ANAPHORA or same_object(f, asked) for f in fine):
                return DialogAct(ActKind.NEG_FEEDBACK)
        return None

    def _is_yes(self, act: DialogAct) -> bool:
        """Whether ``act`` is what a plain "yes" to the robot's last question would do."""
        R = self.last_robot.act if self.last_robot is not None else None
        if R is None:
            return False
        if R.kind == ActKind.CHECK_SCENE:
            return act.kind == ActKind.CONFIRM_SCENE
        if R.kind == ActKind.REQUEST_MERGE:
            if act.kind != ActKind.ASSERT_MERGE:
                return False
            # key=str: a reference with no colour ("the left one") sorts beside a colour
            mine, asked = (
                sorted((ref_key(o) for o in x), key=str) for x in (act.objects, R.objects)
            )
            return mine == asked
        if R.kind == ActKind.REQUEST_RESEGMENT and len(R.objects) < 2 and R.object is not None:
            if act.kind != ActKind.ASSERT_RESEGMENT or act.object is None:
                return False
            same = (act.object.id is not None and act.object.id == R.object.id) or (
                same_description(act.object, R.object)
            )
            return (
                same
                and act.nobjects in (None, R.nobjects if R.nobjects is not None else 2)
                and act.relation == R.relation
            )
        return False

    def _after_merge(self, R: DialogAct, complete: bool, p: Parts) -> DialogAct | None:
        """The answer to "are the X and the Y one object?"; None: decided elsewhere.

        "One object" is a merge; "it is two objects", "the red and the blue are two objects"
        say they are separate; "there are three objects" counts the scene. A pair the person
        names is the pair they mean ("no, the red and the green are"); a "no" is never turned
        into a merge of the pair asked about.
        """
        asked = [copy.copy(o) for o in R.objects]
        named = [o for o in p.objects if o.ref != ANAPHORA]
        if p.count == len(asked) and not named and not p.pair and p.said_yes:
            return None  # "yes, they are two objects": a yes and a no at once, ask again
        if p.count == len(asked) and not named and not p.pair and p.feedback != "Yes":
            # "(no,) those are two things", "one object? no, two": the segments asked about
            # are that many objects
            return DialogAct(ActKind.NEG_FEEDBACK)
        if len(p.pair) == 2 and same_description(p.pair[0], p.pair[1]):
            return None  # "the red and the red are one": a merge needs two segments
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
        if len(p.pair) >= 2:  # "no, the red, the blue and the green one"
            named = [self._resolve(o) for o in p.pair]
            same = all(any(fits(x, a) for a in asked) for x in named)
            merged = p.action is not None and p.action.kind == "Merge"
            if same:
                if p.feedback == "No" and not merged:
                    return DialogAct(ActKind.NEG_FEEDBACK)
                if p.number is not None and p.number > 1:
                    return DialogAct(ActKind.NEG_FEEDBACK)  # "the red and the blue are two"
                if not (merged or p.number == 1 or (p.feedback == "Yes" and complete)):
                    return None  # the pair named, nothing said of it: ask again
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
        self, R: DialogAct, complete: bool, p: Parts, obj: ObjectRef | None
    ) -> DialogAct | None:
        """The answer to "should I split X?", "are the objects on top of each other?" or
        "which one do you mean, A or B?" with no action said."""
        asked = copy.copy(R.object) if R.object is not None else None
        if len(R.objects) >= 2 and obj is None:
            # "yes", "two", "stacked" to "which one do you mean, …?" names no candidate
            return DialogAct(ActKind.NEG_FEEDBACK) if p.feedback == "No" else None
        # "which one do you mean, A or B?", "I don't see X — which one do you mean?"
        if obj is not None and (len(R.objects) >= 2 or (len(R.objects) == 1 and R.object is None)):
            # answer to "which one do you mean, the left green one or the right one?"
            which = within_which(R, obj, denied=p.feedback == "No")
            if which is None:
                return None
            return DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=which,
                nobjects=p.number if p.number is not None else R.nobjects,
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
            return self._named_after_resegment(R, p, obj, asked)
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

    def _named_after_resegment(
        self, R: DialogAct, p: Parts, obj: ObjectRef, asked: ObjectRef | None
    ) -> DialogAct | None:
        """A segment named in the answer to "should I split X?": X itself (a yes or a no to
        it), or another one (the one meant)."""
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
        if (
            p.feedback == "Yes"
            and p.action is None
            and p.relation is not None
            and asked is not None
            and asked.color is None
            and asked.place is None
            and asked.size is None
            and obj.color is not None
        ):
            # "yes, the yellow boxes are stacked" to "are the objects on top of each
            # other?": the segment asked about, named by its colour
            return DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=obj,
                nobjects=p.number if p.number is not None else R.nobjects,
                relation=p.relation,
            )
        if p.feedback == "Yes" and p.action is None:
            # "yes, the top one is smaller": a yes to one segment, another one named
            return None
        return DialogAct(
            ActKind.ASSERT_RESEGMENT,
            object=obj,
            nobjects=p.number if p.number is not None else R.nobjects,
            relation=p.relation,
        )
