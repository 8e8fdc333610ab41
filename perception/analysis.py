"""Scene analysis: the scene model, what to ask next, and answers → re-segmentation.

This is the "SA" module of the dialog paper (§V, Figs. 3 and 4). It keeps the current
:class:`~perception.types.Segmentation`, asks about the segment the ranker doubts most, and
turns the person's answers (dialog acts of :mod:`bus.acts`) into calls of the
re-segmentation functions. Driven by the user acts of Fig. 4 it emits the robot acts of Fig. 4::

    start()                                  → Scene(objects), CheckScene(nobjects=2)
    AssertScene(nobjects=3)                  → RequestResegment(object=32, nobjects=2)
    NegFeedback(object=yellow)               → RequestResegment(object=47, relation=TopOf)
    NegFeedback(relation=NextTo)             → RequestHold, Scene(objects), CheckScene(3)
    PosFeedback                              → ConfirmScene(nobjects=3)

Elliptical answers (``NegFeedback`` with an object or a relation, bare ``PosFeedback``) are
resolved against the pending question, so the module works with or without a dialog
contextualiser in front of it. The module is pure: no bus, no threads.

Over 500 lines because it is one state machine, the dialog paper's scene analysis: the scene
model, the choice of question and each answer's re-segmentation change the same state.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from perception.attributes import scene_refs
from perception.types import Segmentation

log = logging.getLogger(__name__)

#: Robot acts that expect an answer.
QUESTION_KINDS = frozenset({ActKind.CHECK_SCENE, ActKind.REQUEST_RESEGMENT, ActKind.REQUEST_MERGE})
RELATION_ORDER: tuple[Relation, ...] = (Relation.TOP_OF, Relation.NEXT_TO, Relation.IN_FRONT_OF)

RankFn = Callable[[Segmentation], list[tuple[int, float]]]


class ResegmentOps(Protocol):
    """The re-segmentation operations the analysis calls (``perception.resegment``)."""

    def split(self, seg: Segmentation, segment_id: int, n: int, relation: Relation) -> Segmentation:
        """Split one segment into ``n`` along the relation's axis."""
        ...

    def merge(self, seg: Segmentation, a: int, b: int) -> Segmentation:
        """Merge two segments into one."""
        ...

    def add(self, seg: Segmentation, n_total: int) -> Segmentation:
        """Add missed objects until the scene has ``n_total`` segments."""
        ...


class DefaultResegment:
    """:class:`ResegmentOps` backed by :mod:`perception.resegment`."""

    def split(self, seg: Segmentation, segment_id: int, n: int, relation: Relation) -> Segmentation:
        """See :func:`perception.resegment.split_segment`."""
        from perception.resegment import split_segment

        return split_segment(seg, segment_id, n, relation)

    def merge(self, seg: Segmentation, a: int, b: int) -> Segmentation:
        """See :func:`perception.resegment.merge_segments`."""
        from perception.resegment import merge_segments

        return merge_segments(seg, a, b)

    def add(self, seg: Segmentation, n_total: int) -> Segmentation:
        """See :func:`perception.resegment.add_object`."""
        from perception.resegment import add_object

        return add_object(seg, n_total)


def relation_axes(seg: Segmentation) -> dict[Relation, np.ndarray]:
    """The world direction each relation splits along (unit (3,) vectors).

    TopOf: the table normal; NextTo: the horizontal axis most across the view; InFrontOf:
    the horizontal axis most along the view.
    """
    axes = seg.cloud.table_axes()
    return {Relation.NEXT_TO: axes[0], Relation.IN_FRONT_OF: axes[1], Relation.TOP_OF: axes[2]}


def guess_relation(seg: Segmentation, segment_id: int) -> Relation:
    """The relation whose axis the segment is longest along (the first thing to ask)."""
    pts = seg.cloud.points_world[seg.mask(segment_id)]
    if len(pts) < 2:
        return Relation.TOP_OF
    from perception.resegment import split_axis

    ext = {r: float(np.ptp(pts @ split_axis(seg, segment_id, r))) for r in RELATION_ORDER}
    return max(RELATION_ORDER, key=lambda r: ext[r])


@dataclass
class Operation:
    """One re-segmentation the analysis made.

    Attributes:
        kind: ``split``, ``merge``, ``add`` or ``explore``.
        segment_ids: the segments it acted on (ids before the operation).
        points: (N,) bool, the cloud points of those segments before the operation.
        nobjects: split count or new total.
        relation: split relation, if any.
    """

    kind: str
    segment_ids: list[int]
    points: np.ndarray
    nobjects: int | None = None
    relation: Relation | None = None


#: A segment by its points, not its id (ids shift when others merge or split): its first
#: cloud point index and its number of points.
Signature = tuple[int, int]


@dataclass
class _State:
    pending: DialogAct | None = None
    claimed_count: int | None = None
    refused: set[Signature] = field(default_factory=set)
    refused_pairs: set[frozenset[Signature]] = field(default_factory=set)
    tried_relations: set[Relation] = field(default_factory=set)
    last_ref: int | None = None


class SceneAnalysis:
    """The scene model and the dialog policy of the scene analysis.

    Args:
        seg: the initial segmentation.
        rank: segmentation → ``[(segment id, p_wrong)]``, most doubtful first
            (e.g. ``perception.ranker.load_default().rank``).
        ops: the re-segmentation operations (default: :mod:`perception.resegment`).
    """

    def __init__(self, seg: Segmentation, rank: RankFn, ops: ResegmentOps | None = None) -> None:
        self.seg = seg
        self._rank_fn = rank
        self.ops: ResegmentOps = ops if ops is not None else DefaultResegment()
        self.done = False
        self.operations: list[Operation] = []
        self.history: list[DialogAct] = []
        self._s = _State()
        self._ranking: list[tuple[int, float]] | None = None
        self._names: dict[int, ObjectRef] = {}
        self._names_of: Segmentation | None = None  # the segmentation _names are of

    # ------------------------------------------------------------------ queries

    def ranking(self) -> list[tuple[int, float]]:
        """The current ranking (cached until the segmentation changes)."""
        if self._ranking is None:
            self._ranking = list(self._rank_fn(self.seg))
        return self._ranking

    def uncertainty(self) -> dict[int, float]:
        """``{segment id: p_wrong}`` of the current segmentation."""
        return dict(self.ranking())

    @property
    def pending(self) -> DialogAct | None:
        """The last question asked and not yet answered."""
        return self._s.pending

    def resolve(self, ref: ObjectRef | None) -> int | None:
        """The segment id an object reference denotes, or None when none fits.

        An id must exist; an anaphoric reference (``ref`` set, nothing else) is the segment
        last talked about; otherwise colour, place and size filter the segments, and when
        several remain the one last talked about, else the most doubtful, wins.
        """
        if ref is None or ref.is_empty():
            return None
        ids = [s.id for s in self.seg.segments]
        if ref.id is not None:
            return ref.id if ref.id in ids else None
        if ref.color is None and ref.place is None and ref.size is None:
            return self._s.last_ref if self._s.last_ref in ids else None
        cands = list(self.seg.segments)
        if ref.color is not None:
            cands = [s for s in cands if s.color == ref.color.lower()]
        if ref.place is not None:
            cands = [s for s in cands if ref.place.lower() in s.place]
        if ref.size is not None and cands:
            size = ref.size.lower()
            if size in ("biggest", "largest", "big", "large"):
                cands = [max(cands, key=lambda s: s.volume_m3)]
            elif size in ("smallest", "small", "little"):
                cands = [min(cands, key=lambda s: s.volume_m3)]
            else:
                return None
        if not cands:
            return None
        cand_ids = [s.id for s in cands]
        if len(cand_ids) == 1:
            return cand_ids[0]
        if self._s.last_ref in cand_ids:
            return self._s.last_ref
        for sid, _ in self.ranking():
            if sid in cand_ids:
                return sid
        return cand_ids[0]

    # ------------------------------------------------------------------ acts out

    def _ref(self, segment_id: int) -> ObjectRef:
        """The segment as the robot names it: segments that share a colour told apart."""
        if self._names_of is not self.seg:
            self._names = {r.id: r for r in scene_refs(self.seg) if r.id is not None}
            self._names_of = self.seg
        named = self._names.get(segment_id)
        if named is not None:
            return dataclasses.replace(named)
        s = self.seg.segment(segment_id)
        return ObjectRef(id=s.id, color=s.color, place=s.place[0] if s.place else None)

    def scene_act(self) -> DialogAct:
        """``Scene(objects=[Object(id, color, place)...])`` of the current model."""
        return DialogAct(
            ActKind.SCENE,
            objects=[self._ref(s.id) for s in self.seg.segments],
            nobjects=self.seg.n_segments,
        )

    def _ask(self, act: DialogAct) -> list[DialogAct]:
        self._s.pending = act
        if act.object is not None and act.object.id is not None:
            self._s.last_ref = act.object.id
        return [act]

    def _check(self) -> list[DialogAct]:
        return self._ask(DialogAct(ActKind.CHECK_SCENE, nobjects=self.seg.n_segments))

    def _emit(self, acts: list[DialogAct]) -> list[DialogAct]:
        self.history.extend(acts)
        return acts

    def start(self) -> list[DialogAct]:
        """The opening: ``Scene`` then ``CheckScene(nobjects=n)``."""
        return self._emit([self.scene_act(), *self._check()])

    # ------------------------------------------------------------------ policy

    def _signature(self, segment_id: int, seg: Segmentation | None = None) -> Signature:
        labels = (seg if seg is not None else self.seg).labels
        idx = np.flatnonzero(labels == segment_id)
        return (int(idx[0]), len(idx)) if len(idx) else (-1, 0)

    def _refuse_pair(self, a: int, b: int) -> None:
        self._s.refused_pairs.add(frozenset((self._signature(a), self._signature(b))))

    def _next_split_candidate(self) -> int | None:
        for sid, _ in self.ranking():
            if self._signature(sid) not in self._s.refused:
                return sid
        return None

    def _ask_split(self, nobjects: int) -> list[DialogAct]:
        sid = self._next_split_candidate()
        if sid is None:
            return self._add_missing()
        self._s.tried_relations = set()
        return self._ask(
            DialogAct(ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=sid), nobjects=nobjects)
        )

    def _merge_candidates(self) -> list[tuple[int, int]]:
        """Pairs of segments to propose merging, refused ones left out: touching pairs
        first, by the points a yes would join (the smaller segment's) times the lower of the
        two doubts, so a likely sliver waits behind a likely half of an object; then the
        others (an occluded object can show as two separate parts), nearest first."""
        from scipy.spatial import cKDTree

        p = self.uncertainty()
        ids = [s.id for s in self.seg.segments]
        pts = self.seg.cloud.points_world
        lab = self.seg.labels
        trees = {i: cKDTree(pts[lab == i]) for i in ids if np.any(lab == i)}
        pairs: list[tuple[bool, float, int, int]] = []
        for i, a in enumerate(ids):
            for b in ids[i + 1 :]:
                if a not in trees or b not in trees:
                    continue
                d, _ = trees[a].query(trees[b].data, k=1, distance_upper_bound=0.25)
                gap = float(np.min(d)) if len(d) else np.inf
                touching = gap <= 0.02
                joined = min(trees[a].n, trees[b].n) * min(p.get(a, 0.0), p.get(b, 0.0))
                key = -joined if touching else gap
                if np.isfinite(gap):
                    pairs.append((not touching, key, a, b))
        pairs.sort()
        return [
            (a, b)
            for _, _, a, b in pairs
            if frozenset((self._signature(a), self._signature(b))) not in self._s.refused_pairs
        ]

    def _ask_merge(self) -> list[DialogAct]:
        cands = self._merge_candidates()
        if not cands:
            return self._check()
        a, b = cands[0]
        return self._ask(
            DialogAct(ActKind.REQUEST_MERGE, objects=[ObjectRef(id=a), ObjectRef(id=b)])
        )

    def _ask_relation(self, sid: int, nobjects: int) -> list[DialogAct]:
        guess = guess_relation(self.seg, sid)
        if guess in self._s.tried_relations:
            left = [r for r in RELATION_ORDER if r not in self._s.tried_relations]
            if not left:
                self._s.tried_relations = set()
                left = list(RELATION_ORDER)
            guess = left[0]
        self._s.tried_relations.add(guess)
        return self._ask(
            DialogAct(
                ActKind.REQUEST_RESEGMENT,
                object=ObjectRef(id=sid),
                nobjects=nobjects,
                relation=guess,
            )
        )

    def _changed(self, op: Operation, new: Segmentation) -> list[DialogAct]:
        self.operations.append(op)
        self.seg = new
        self._ranking = None
        self._s.tried_relations = set()
        self._s.last_ref = None
        return [DialogAct(ActKind.REQUEST_HOLD), self.scene_act(), *self._follow_up()]

    def _follow_up(self) -> list[DialogAct]:
        """After a change: go on towards the count the person gave, else ask to check."""
        claimed, n = self._s.claimed_count, self.seg.n_segments
        if claimed is not None and claimed > n and self._next_split_candidate() is not None:
            return self._ask_split(claimed - n + 1)
        if claimed is not None and claimed < n and self._merge_candidates():
            return self._ask_merge()
        return self._check()

    def _points(self, ids: list[int]) -> np.ndarray:
        return np.asarray(np.isin(self.seg.labels, ids))

    def _split(self, sid: int, n: int, relation: Relation) -> list[DialogAct]:
        op = Operation("split", [sid], self._points([sid]), n, relation)
        return self._changed(op, self.ops.split(self.seg, sid, n, relation))

    def _merge(self, *ids: int) -> list[DialogAct]:
        """Merge two or more segments into one (pairwise, following their points)."""
        op = Operation("merge", list(ids), self._points(list(ids)))
        masks = [self.seg.mask(i) for i in ids]
        seg = self.seg
        for m in masks[1:]:
            a = int(np.bincount(seg.labels[masks[0]]).argmax())
            b = int(np.bincount(seg.labels[m]).argmax())
            if a != b and a > 0 and b > 0:
                seg = self.ops.merge(seg, a, b)
        # the person just joined these: the joined segment is not proposed for a split in
        # this dialog (chasing a count said earlier); the person may still ask for one
        joined = int(np.bincount(seg.labels[masks[0]]).argmax())
        if joined > 0:
            self._s.refused.add(self._signature(joined, seg))
        return self._changed(op, seg)

    def _add_missing(self) -> list[DialogAct]:
        total = self._s.claimed_count
        if total is None or total <= self.seg.n_segments:
            return self._check()
        op = Operation("add", [], np.zeros(len(self.seg.labels), dtype=bool), total)
        new = self.ops.add(self.seg, total)
        if new.n_segments == self.seg.n_segments:
            log.info("add_object found nothing to add; confirming what there is")
            self.seg = new
            return self._check()
        op.points = np.asarray(new.labels > 0) & ~np.asarray(self.seg.labels > 0)
        return self._changed(op, new)

    def _assert_resegment(
        self, ref: ObjectRef | None, nobjects: int | None, relation: Relation | None
    ) -> list[DialogAct]:
        pending = self._s.pending
        sid = self.resolve(ref)
        if sid is None and (ref is None or ref.is_empty()) and pending is not None:
            sid = self.resolve(pending.object)
        if sid is None:
            # Could not tell which segment: ask again, about the most doubtful one.
            return self._ask_split(nobjects or 2)
        self._s.last_ref = sid
        n = nobjects or (pending.nobjects if pending is not None else None) or 2
        if self._s.claimed_count is not None and nobjects is None and pending is None:
            n = max(2, self._s.claimed_count - self.seg.n_segments + 1)
        if relation is None:
            return self._ask_relation(sid, n)
        return self._split(sid, n, relation)

    def handle(self, act: DialogAct) -> list[DialogAct]:
        """Take one user act; return the robot's acts (possibly none).

        Raises nothing for odd input: an act that does not fit the dialog state gets the
        pending question again (or nothing when there is none).
        """
        self.history.append(act)
        if self.done:
            return []
        out = self._handle(act)
        return self._emit(out)

    def _repeat(self) -> list[DialogAct]:
        return [self._s.pending] if self._s.pending is not None else []

    def _handle(self, act: DialogAct) -> list[DialogAct]:
        kind = act.kind
        pending = self._s.pending
        pk = pending.kind if pending is not None else None
        if kind == ActKind.CONFIRM_SCENE:
            return self._confirm()
        if kind == ActKind.ASSERT_SCENE:
            if act.nobjects is None or act.nobjects < 0:
                return self._repeat()
            self._s.claimed_count = act.nobjects
            n = self.seg.n_segments
            if act.nobjects > n:
                return self._ask_split(act.nobjects - n + 1)
            if act.nobjects < n:
                return self._ask_merge()
            return self._check()
        if kind == ActKind.ASSERT_RESEGMENT:
            return self._assert_resegment(act.object, act.nobjects, act.relation)
        if kind == ActKind.ASSERT_MERGE:
            ids = [self.resolve(r) for r in act.objects]
            good = list(dict.fromkeys(i for i in ids if i is not None))
            if len(good) < 2 and pk == ActKind.REQUEST_MERGE and pending is not None:
                good = list(
                    dict.fromkeys(i for i in (self.resolve(r) for r in pending.objects) if i)
                )
            if len(good) < 2:
                return self._repeat()
            if pk == ActKind.REQUEST_MERGE and pending is not None:
                asked = [self.resolve(r) for r in pending.objects]
                if len(asked) == 2 and None not in asked and not set(asked) <= set(good):
                    self._refuse_pair(*(i for i in asked if i is not None))  # "no, merge those"
            return self._merge(*good)
        if kind == ActKind.EXPLORE:
            return self._explore()
        if kind == ActKind.NO_ANSWER:
            return self._repeat()
        if kind == ActKind.POS_FEEDBACK:
            return self._positive(pending)
        if kind == ActKind.NEG_FEEDBACK:
            return self._negative(act, pending)
        return self._repeat()

    def _confirm(self) -> list[DialogAct]:
        self.done = True
        self._s.pending = None
        return [DialogAct(ActKind.CONFIRM_SCENE, nobjects=self.seg.n_segments)]

    def _positive(self, pending: DialogAct | None) -> list[DialogAct]:
        if pending is None:
            return []
        if pending.kind == ActKind.CHECK_SCENE:
            return self._confirm()
        if pending.kind == ActKind.REQUEST_RESEGMENT:
            return self._assert_resegment(pending.object, pending.nobjects, pending.relation)
        if pending.kind == ActKind.REQUEST_MERGE:
            ids = [self.resolve(r) for r in pending.objects]
            if len(ids) == 2 and ids[0] is not None and ids[1] is not None:
                return self._merge(ids[0], ids[1])
        return self._repeat()

    def _negative(self, act: DialogAct, pending: DialogAct | None) -> list[DialogAct]:
        if pending is None:
            return self._check()
        if pending.kind == ActKind.CHECK_SCENE:
            if act.nobjects is not None:
                return self._handle(DialogAct(ActKind.ASSERT_SCENE, nobjects=act.nobjects))
            claimed = self._s.claimed_count
            if claimed is not None and claimed < self.seg.n_segments:
                return self._ask_merge()
            return self._ask_split(2)
        if pending.kind == ActKind.REQUEST_RESEGMENT:
            if pending.relation is None:  # "should I split X?" — "no, (split) Y"
                if act.object is not None and not act.object.is_empty():
                    return self._assert_resegment(
                        act.object, act.nobjects or pending.nobjects, None
                    )
                if pending.object is not None and pending.object.id is not None:
                    self._s.refused.add(self._signature(pending.object.id))
                return self._ask_split(pending.nobjects or 2)
            # "are they on top of each other?" — "no, next to each other"
            sid = self.resolve(pending.object)
            if sid is None:
                return self._ask_split(pending.nobjects or 2)
            if act.relation is not None:
                return self._split(sid, pending.nobjects or 2, act.relation)
            return self._ask_relation(sid, pending.nobjects or 2)
        if pending.kind == ActKind.REQUEST_MERGE:
            if len(act.objects) >= 2:
                return self._handle(DialogAct(ActKind.ASSERT_MERGE, objects=act.objects))
            ids = [self.resolve(r) for r in pending.objects]
            if len(ids) == 2 and ids[0] is not None and ids[1] is not None:
                self._refuse_pair(ids[0], ids[1])
            cands = self._merge_candidates()
            if not cands:
                return self._check()
            return self._ask_merge()
        return self._repeat()

    def _explore(self) -> list[DialogAct]:
        """The person hands the question back: split the most doubtful segment in two."""
        sid = self._next_split_candidate()
        if sid is None or self.uncertainty().get(sid, 0.0) < 0.5:
            return self._check()
        rel = guess_relation(self.seg, sid)
        op = Operation("explore", [sid], self._points([sid]), 2, rel)
        return self._changed(op, self.ops.split(self.seg, sid, 2, rel))


AnswerFn = Callable[[DialogAct, Segmentation], DialogAct | None]


@dataclass
class DialogOutcome:
    """What :func:`run_dialog` did.

    Attributes:
        questions: robot questions answered (CheckScene, RequestResegment, RequestMerge).
        confirmed: the person confirmed the final scene.
        acts: every act of the exchange, robot and user, in order.
    """

    questions: int
    confirmed: bool
    acts: list[DialogAct]


def run_dialog(analysis: SceneAnalysis, answer: AnswerFn, max_questions: int = 3) -> DialogOutcome:
    """Run the dialog loop between the analysis and an answering person.

    Args:
        analysis: a fresh :class:`SceneAnalysis`.
        answer: robot question + current segmentation → the person's act (None: no answer).
        max_questions: stop after this many answered questions.
    """
    acts = analysis.start()
    questions = 0
    while not analysis.done and questions < max_questions:
        asked = [a for a in acts if a.kind in QUESTION_KINDS]
        if not asked:
            break
        reply = answer(asked[-1], analysis.seg)
        questions += 1
        if reply is None:
            break
        if reply.speaker == "robot":
            reply.speaker = "user"
        acts = analysis.handle(reply)
    return DialogOutcome(questions, analysis.done, list(analysis.history))
