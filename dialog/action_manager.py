"""The action manager: dialog state between the scene analysis and the person.

It talks to the scene analysis only through dialog acts. Acts from the analysis name segments
by id; the action manager chooses how to say them — by colour ("the green segment"), by place
when two segments share a colour ("the leftmost green segment"), by place or size alone, or by
anaphora ("it", "the objects") when the segment was just mentioned. Acts from the person name
objects by description; it resolves them to ids, asks "which one do you mean?" when a
description fits two segments, re-prompts after input it did not understand and gives up
gracefully after a few failures.

Over 500 lines because it is one dialog state: referring, resolving and the clarifying
questions (which one, not seen) read and change the same pending question, candidates and
failures.
"""

from __future__ import annotations

import copy
import logging
from dataclasses import dataclass, field

from bus.acts import ActKind, DialogAct, ObjectRef
from dialog.refs import ANAPHORA, OTHER, describes, norm_color, norm_place
from dialog.vocalizer import MAX_CANDIDATES

log = logging.getLogger(__name__)

QUESTION_KINDS = frozenset({ActKind.CHECK_SCENE, ActKind.REQUEST_RESEGMENT, ActKind.REQUEST_MERGE})


@dataclass(frozen=True)
class ManagerConfig:
    """Action-manager settings.

    Attributes:
        max_failures: not-understood answers to one question before giving up on it.
    """

    max_failures: int = 2


@dataclass
class Decision:
    """What to do after a person's act.

    Attributes:
        to_analysis: acts for the scene analysis (segments named by id).
        to_say: surface acts for the vocalizer.
        gave_up: the manager gave up on the question (the session should end).
    """

    to_analysis: list[DialogAct] = field(default_factory=list)
    to_say: list[DialogAct] = field(default_factory=list)
    gave_up: bool = False


class ActionManager:
    """Dialog state and referring-expression choice.

    Args:
        config: settings.
    """

    def __init__(self, config: ManagerConfig | None = None) -> None:
        self.config = config if config is not None else ManagerConfig()
        self.segments: list[ObjectRef] = []
        self.focus_id: int | None = None
        self.claimed_count: int | None = None
        self.pending: DialogAct | None = None
        self.last_question: DialogAct | None = None
        self.which: tuple[DialogAct, list[int]] | None = None
        self.failures = 0
        self.last_complete = True
        self.done = False

    # ------------------------------------------------------------------ referring

    def _segment(self, sid: int) -> ObjectRef | None:
        for s in self.segments:
            if s.id == sid:
                return s
        return None

    def describe(self, sid: int, among: list[ObjectRef] | None = None) -> ObjectRef:
        """A description that singles out segment ``sid`` among ``among`` (default: all).

        Colour when unique; colour and place when the colour is shared; place, then size,
        when the colour is unknown; the colour alone when nothing else tells them apart.
        """
        seg = self._segment(sid)
        if seg is None:
            return ObjectRef(id=sid)
        pool = among if among is not None else self.segments
        others = [s for s in pool if s.id != sid]
        color = norm_color(seg.color)
        place = norm_place(seg.place)
        if color is not None and all(norm_color(o.color) != color for o in others):
            return ObjectRef(id=sid, color=color)
        same = [o for o in others if norm_color(o.color) == color]
        if place is not None and all(norm_place(o.place) != place for o in same):
            return ObjectRef(id=sid, color=color, place=place)
        if seg.size is not None and all(o.size != seg.size for o in same):
            return ObjectRef(id=sid, color=color, size=seg.size)
        return ObjectRef(id=sid, color=color, place=place)

    def refer(self, sid: int) -> ObjectRef:
        """How to refer to ``sid`` now: anaphora when it was just mentioned."""
        if sid == self.focus_id and self._segment(sid) is not None:
            return ObjectRef(id=sid, ref=ANAPHORA)
        return self.describe(sid)

    def resolve(self, ref: ObjectRef | None, within: list[int] | None = None) -> list[int]:
        """The segment ids a person's description fits (the focus for anaphora)."""
        if ref is None or ref.is_empty():
            return []
        ids = [s.id for s in self.segments if s.id is not None]
        if ref.id is not None:
            return [ref.id] if ref.id in ids or not ids else []
        if ref.ref == ANAPHORA and ref.color is None and ref.place is None and ref.size is None:
            return [self.focus_id] if self.focus_id is not None else []
        if ref.ref == OTHER:
            return self._others(within)
        pool = [s for s in self.segments if within is None or s.id in within]
        return [s.id for s in pool if s.id is not None and describes(ref, s)]

    def _others(self, within: list[int] | None) -> list[int]:
        """The segments "the other one" may mean: all but the one a split question asked
        about (none after any other question, or inside a which question)."""
        p = self.pending
        if within is not None or p is None or p.kind != ActKind.REQUEST_RESEGMENT:
            return []
        if p.object is None or p.object.id is None or p.objects:
            return []
        return [s.id for s in self.segments if s.id is not None and s.id != p.object.id]

    # ------------------------------------------------------------------ from the analysis

    def from_analysis(self, acts: list[DialogAct]) -> list[DialogAct]:
        """Acts of the scene analysis → surface acts to say (descriptions, not ids)."""
        out: list[DialogAct] = []
        for act in acts:
            said = self._surface(act)
            if said is not None:
                out.append(said)
        return out

    def _surface(self, act: DialogAct) -> DialogAct | None:
        k = act.kind
        if k == ActKind.SCENE:
            self.segments = [copy.copy(o) for o in act.objects]
            self.focus_id = None
            return None
        if k == ActKind.CHECK_SCENE:
            self.pending = act
            n = act.nobjects
            if n is not None and self.claimed_count is not None and n == self.claimed_count:
                said = DialogAct(ActKind.CHECK_SCENE)
            else:
                said = DialogAct(ActKind.CHECK_SCENE, nobjects=n)
            self._asked(said)
            return said
        if k == ActKind.REQUEST_RESEGMENT:
            self.pending = act
            obj = act.object
            ref = self.refer(obj.id) if obj is not None and obj.id is not None else obj
            said = DialogAct(k, object=ref, nobjects=act.nobjects, relation=act.relation)
            if obj is not None and obj.id is not None:
                self.focus_id = obj.id
            self._asked(said)
            return said
        if k == ActKind.REQUEST_MERGE:
            self.pending = act
            # named among all segments, as the Scene act and the split and relation
            # questions name them: "the white segment" of a pair is ambiguous when another
            # white segment is on the table
            ids = [o.id for o in act.objects if o.id is not None]
            refs = [self.describe(i) for i in ids]
            said = DialogAct(k, objects=refs or [copy.copy(o) for o in act.objects])
            self._asked(said)
            return said
        if k == ActKind.CONFIRM_SCENE:
            self.done = True
            self.pending = None
            return DialogAct(ActKind.CONFIRM_SCENE)
        if k in (ActKind.REQUEST_HOLD, ActKind.POS_FEEDBACK, ActKind.NEG_FEEDBACK):
            return DialogAct(k)
        log.debug("not saying %s", k.value)
        return None

    def _asked(self, said: DialogAct) -> None:
        self.last_question = said
        self.failures = 0
        self.which = None

    def delivered(self, act: DialogAct, complete: bool) -> None:
        """The output reports how an act was delivered (False: cut off by a barge-in)."""
        if act.kind in QUESTION_KINDS:
            self.last_complete = complete

    # ------------------------------------------------------------------ from the person

    def from_user(self, act: DialogAct | None) -> Decision:
        """A contextualized act of the person (None: not understood) → what to do."""
        if act is None:
            return self._not_understood()
        k = act.kind
        if not (k == ActKind.ASSERT_RESEGMENT and self._unseen(act.object)):
            self.failures = 0
        if k == ActKind.POS_FEEDBACK and not self.last_complete and self.last_question:
            return Decision(to_say=[self.last_question])
        if self.which is not None and self.which[0].kind == ActKind.ASSERT_MERGE:
            completed = self._which_of_merge(act)
            if completed is not None:
                return completed
        if k == ActKind.ASSERT_RESEGMENT:
            return self._resegment(act)
        if k == ActKind.ASSERT_MERGE:
            ids: list[int] = []
            refs = act.objects
            pair_by_desc = len(refs) == 2 and _same(refs[0], refs[1])
            for ref in refs:
                got = self.resolve(ref)
                if len(got) == 1 and got[0] not in ids:
                    ids.append(got[0])
                elif pair_by_desc and len(got) == 2:  # "the two yellow ones"
                    ids = got
                    break
            vague = all(r.is_empty() or r.ref == ANAPHORA for r in refs)
            if len(ids) < 2 and vague and self.pending is not None:
                # "they are one object" / "merge them": the pair the robot asked about
                ids = [o.id for o in self.pending.objects if o.id is not None]
            unseen = [r for r in refs if self._unseen(r)]
            if len(ids) == 1 and unseen:  # "the red and the purple are one object"
                return self._not_seen_pair(ids[0], unseen[0], act)
            if len(ids) < 2 and unseen:
                return self._not_seen(unseen[0], act, suggest=False)
            vague_pair = [c for r in refs if len(c := self.resolve(r)) >= 2 and not pair_by_desc]
            if len(ids) == 1 and vague_pair:  # "the white one and the yellow one", two white
                asked = self._which_merge(act, ids[0], [c for c in vague_pair[0] if c != ids[0]])
                if asked is not None:
                    return asked
            if len(ids) < 2:
                # which two segments is not known ("that blue one and that blue one" among
                # several blue ones): a merge is never guessed, the robot asks again
                return self._not_understood()
            out = DialogAct(
                ActKind.ASSERT_MERGE,
                objects=[ObjectRef(id=i) for i in ids],
                speaker="user",
                text=act.text,
            )
            return Decision(to_analysis=[out])
        if k == ActKind.ASSERT_SCENE and self._restates_checked_count(act.nobjects):
            # "three" to "is this correct?" with three segments shown: a confirmation
            return self.from_user(DialogAct(ActKind.CONFIRM_SCENE, speaker="user", text=act.text))
        if k == ActKind.ASSERT_SCENE:
            self.claimed_count = act.nobjects
        fwd = copy.copy(act)
        fwd.object = None if act.object is None else self._id_ref(act.object)
        return Decision(to_analysis=[fwd])

    def _which_merge(self, act: DialogAct, known: int, cands: list[int]) -> Decision | None:
        """A merge pair with one description that fits two or more segments: "Which one do
        you mean, the back white segment or the front white segment?" (each named); the
        answer completes the pair (:meth:`_which_of_merge`). None when words cannot tell
        them apart."""
        pool = [s for s in self.segments if s.id in cands]
        refs = [self.describe(c) for c in cands]
        if len(cands) < 2 or len(pool) != len(cands) or not _apart(refs):
            return None
        ask = DialogAct(ActKind.REQUEST_RESEGMENT, objects=refs)
        merge = DialogAct(ActKind.ASSERT_MERGE, objects=[ObjectRef(id=known)], text=act.text)
        self.which = (merge, cands)
        self.last_question = ask
        return Decision(to_say=[ask])

    def _which_of_merge(self, act: DialogAct) -> Decision | None:
        """The answer to a merge's "which one do you mean?": the candidate it names (its
        colour taken as the candidates' when the answer says none, "the left one") merged
        with the pair's other segment. None: not an answer naming one of them."""
        assert self.which is not None
        merge, cands = self.which
        refs = [r for r in (act.object, *act.objects) if r is not None and not r.is_empty()]
        colours = {s.color for s in self.segments if s.id in cands}
        picked: set[int] = set()
        for r in refs:
            if r.color is None and len(colours) == 1:
                r = ObjectRef(color=next(iter(colours)), place=r.place, size=r.size)
            picked.update(i for i in self.resolve(r, cands))
        known = [o.id for o in merge.objects if o.id is not None]
        if len(picked) == 2 and len(cands) > 2 and len(known) == 1:
            # "the white one" with two white segments among the candidates: which of those two
            asked = self._which_merge(merge, known[0], sorted(picked))
            if asked is not None:
                return asked
        if len(picked) != 1:
            # a one-segment answer naming neither candidate is not a split of another one
            return self._not_understood() if act.kind == ActKind.ASSERT_RESEGMENT else None
        self.which = None
        out = DialogAct(
            ActKind.ASSERT_MERGE,
            objects=[ObjectRef(id=i) for i in (*known, *picked)],
            speaker="user",
            text=act.text,
        )
        return Decision(to_analysis=[out])

    def _restates_checked_count(self, n: int | None) -> bool:
        """Whether ``n`` is the count of the scene the robot is checking: said back, it
        confirms the scene, it never changes it."""
        p = self.pending
        return (
            p is not None
            and p.kind == ActKind.CHECK_SCENE
            and n is not None
            and n == (p.nobjects if p.nobjects is not None else len(self.segments) or None)
        )

    def _id_ref(self, ref: ObjectRef) -> ObjectRef:
        got = self.resolve(ref)
        if len(got) == 1:
            return ObjectRef(id=got[0])
        return copy.copy(ref)

    def _unseen(self, ref: ObjectRef | None) -> bool:
        """A description of the person's (not anaphora, not an id) that fits no segment."""
        if ref is None or ref.id is not None or not self.segments:
            return False
        if ref.color is None and ref.place is None and ref.size is None:
            return False
        return not self.resolve(ref)

    def _not_seen(self, ref: ObjectRef, act: DialogAct, suggest: bool = True) -> Decision:
        """A description that fits no segment: a clarifying question.

        The segments it could mean are those its place and size fit (its colour is the part
        the robot does not see), the one the robot asked about left out when others remain.
        One: "I don't see the purple segment — do you mean the yellow segment?"; two or more
        (up to eight): "which one do you mean, A, B or C?"; more that words cannot tell
        apart: "I don't see the purple segment — which one do you mean?"; none (or two that
        cannot be told apart): "Sorry, I do not see the purple segment", then the question
        again (always, without ``suggest``: a merge's pair is not
        a split's segment). Counted as a failure, so repeated misses end in a give-up.
        """
        self.failures += 1
        if self.failures > self.config.max_failures:
            return self._not_understood()
        said = ObjectRef(color=ref.color, place=ref.place, size=ref.size)
        rest = ObjectRef(place=ref.place, size=ref.size)
        pool = [
            s.id
            for s in self.segments
            if s.id is not None and (rest.is_empty() or describes(rest, s))
        ]
        asked = self.pending.object if self.pending is not None else None
        if asked is not None and asked.id in pool and len(pool) > 1:
            pool.remove(asked.id)
        if not suggest:
            pool = []
        if len(pool) == 1:
            cand = self.describe(pool[0])
            ask = DialogAct(
                ActKind.REQUEST_RESEGMENT,
                object=cand,
                objects=[said],
                nobjects=act.nobjects,
                relation=act.relation,
            )
            self.which = None
            self.last_question = ask
            return Decision(to_say=[ask])
        refs = [self.describe(i) for i in pool]
        # two or more: each named among all segments, as the robot's other questions name
        # them ("the yellow segment" of the two is ambiguous when another yellow one is on
        # the table); when words cannot tell them apart: "I don't see the purple segment —
        # which one do you mean?"
        listed = len(pool) >= 2 and _apart(refs)
        if listed or len(pool) > 2:
            offered = refs if listed else [said]
            ask = DialogAct(
                ActKind.REQUEST_RESEGMENT,
                objects=offered,
                nobjects=act.nobjects,
                relation=act.relation,
            )
            self.which = (act, pool)  # the answer is resolved among them
            self.last_question = ask
            sorry = [DialogAct(ActKind.NEG_FEEDBACK, object=said)] if listed else []
            return Decision(to_say=[*sorry, ask])
        again = [self.last_question] if self.last_question is not None else []
        return Decision(to_say=[DialogAct(ActKind.NEG_FEEDBACK, object=said), *again])

    def _not_seen_pair(self, known: int, ref: ObjectRef, act: DialogAct) -> Decision:
        """A merge pair with one description that fits no segment: "Sorry, I do not see the
        purple segment." and, when one other segment fits the rest of it (its place, size),
        the merge question about that one ("Are the red segment and the yellow segment one
        object?"), whose yes merges what the robot named; otherwise the question again."""
        rest = ObjectRef(place=ref.place, size=ref.size)
        pool = [
            s.id
            for s in self.segments
            if s.id is not None and s.id != known and (rest.is_empty() or describes(rest, s))
        ]
        if not pool or self.failures + 1 > self.config.max_failures:
            return self._not_seen(ref, act, suggest=False)
        self.failures += 1
        said = ObjectRef(color=ref.color, place=ref.place, size=ref.size)
        if len(pool) >= 2:
            return self._which_unseen(act, known, pool, said)
        pair = DialogAct(
            ActKind.REQUEST_MERGE, objects=[ObjectRef(id=known), ObjectRef(id=pool[0])]
        )
        self.which = None
        ask = self._surface(pair)
        assert ask is not None
        return Decision(to_say=[DialogAct(ActKind.NEG_FEEDBACK, object=said), ask])

    def _which_unseen(
        self, act: DialogAct, known: int, pool: list[int], said: ObjectRef
    ) -> Decision:
        """The other segment of a merge pair said in a colour the robot does not see, with
        several segments it may be: "Sorry, I do not see the purple segment. Which one do you
        mean, A, B or C?" (each named), else "I don't see the purple segment — which one do
        you mean?". Asked as a which question (never a merge question): a yes names no segment, so
        it neither merges nor splits; the answer naming one completes the pair."""
        if len(pool) >= 2:
            asked = self._which_merge(act, known, pool)
            if asked is not None:
                return Decision(
                    to_say=[DialogAct(ActKind.NEG_FEEDBACK, object=said), *asked.to_say]
                )
        ask = DialogAct(ActKind.REQUEST_RESEGMENT, objects=[said])
        merge = DialogAct(ActKind.ASSERT_MERGE, objects=[ObjectRef(id=known)], text=act.text)
        self.which = (merge, pool)
        self.last_question = ask
        return Decision(to_say=[ask])

    def _not_understood(self) -> Decision:
        self.failures += 1
        if self.failures > self.config.max_failures:
            self.failures = 0
            log.info("giving up on the question after repeated failures")
            return Decision(
                to_analysis=[DialogAct(ActKind.CONFIRM_SCENE, speaker="robot")],
                to_say=[DialogAct(ActKind.NO_ANSWER)],
                gave_up=True,
            )
        again = [self.last_question] if self.last_question is not None else []
        return Decision(to_say=[DialogAct(ActKind.NEG_FEEDBACK), *again])

    def _resegment(self, act: DialogAct) -> Decision:
        within = self.which[1] if self.which is not None else None
        ref = act.object
        if (ref is None or ref.is_empty()) and within is not None:
            return self._not_understood()  # "yes" to "which one do you mean?" names none
        if ref is None or ref.is_empty():
            pend = self.pending.object if self.pending is not None else None
            cands = [pend.id] if pend is not None and pend.id is not None else []
        else:
            cands = self.resolve(ref, within)
            if not cands and within is not None:
                cands = self.resolve(ref)
        if len(cands) == 1:
            sid = cands[0]
            self.focus_id = sid
            self.which = None
            out = DialogAct(
                ActKind.ASSERT_RESEGMENT,
                object=ObjectRef(id=sid),
                nobjects=act.nobjects,
                relation=act.relation,
                speaker="user",
                text=act.text,
            )
            return Decision(to_analysis=[out])
        if len(cands) >= 2:
            refs = [self.describe(c) for c in cands]
            if _apart(refs):  # every candidate named ("which one do you mean, A, B or C?")
                ask = DialogAct(
                    ActKind.REQUEST_RESEGMENT,
                    objects=refs,
                    nobjects=act.nobjects,
                    relation=act.relation,
                )
                self.which = (act, cands)
                self.last_question = ask
                return Decision(to_say=[ask])
        if not cands and self._unseen(ref):
            assert ref is not None
            return self._not_seen(ref, act)
        if not cands and ref is not None and ref.ref == OTHER:
            return self._not_understood()  # "the other one" with no other segment known
        # cannot be told apart: let the analysis decide
        fwd = copy.copy(act)
        fwd.object = copy.copy(ref)
        return Decision(to_analysis=[fwd])


def _same(a: ObjectRef, b: ObjectRef) -> bool:
    return (a.color, a.place, a.size, a.ref) == (b.color, b.place, b.size, b.ref)


def _apart(refs: list[ObjectRef]) -> bool:
    """Whether a which question can name each of ``refs`` apart (and says no more of them
    than it can list)."""
    words = {(r.color, r.place, r.size, r.ref) for r in refs}
    return len(words) == len(refs) <= MAX_CANDIDATES
