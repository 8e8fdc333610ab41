"""A simulated person who answers the scene analysis from ground truth.

Given the ground-truth object of every cloud point, :class:`Oracle` answers each robot
question with the dialog act a careful person would give (the dialog system later turns
these into sentences):

- ``CheckScene(nobjects=n)``: ``AssertScene(nobjects=true count)`` when ``n`` is wrong,
  else ``PosFeedback`` if every segment is correct, ``NegFeedback`` otherwise;
- ``RequestResegment(object, nobjects)``: ``PosFeedback`` when that segment holds that many
  objects, ``AssertResegment(object, nobjects=true)`` when it holds another number,
  ``NegFeedback(object=the segment that does)`` when another one does, bare ``NegFeedback``
  when no segment holds several objects;
- ``RequestResegment(object, relation)``: ``PosFeedback`` or ``NegFeedback(relation=true)``;
- ``RequestMerge(objects=[a, b])``: ``PosFeedback`` when exactly these are the parts of one
  object, else ``AssertMerge`` of all the parts of one object (the asked ones' if they are,
  else the object whose parts merging would join the most points, among those the person
  can name first), or bare ``NegFeedback``.

Definitions: an object *is in* a segment when at least ``min_share`` of the object's points,
or of the segment's points, belong to both; a segment is *correct* by the rule of
:mod:`perception.ranker`. The relation of two objects is TopOf when one rests on the other,
else the horizontal split axis (:func:`perception.resegment.split_axis`: across the view for
NextTo, along it for InFrontOf) their centroids differ most along.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from perception.ranker_examples import segment_correctness
from perception.types import Segmentation


@dataclass(frozen=True)
class OracleConfig:
    """Thresholds of the simulated person.

    Attributes:
        min_share: an object is in a segment when this share of the object's points or of
            the segment's points are shared.
        min_object_points: smaller ground-truth objects are not counted (not visible).
    """

    min_share: float = 0.25
    min_object_points: int = 30


class Oracle:
    """Answers robot dialog acts from ground truth.

    Args:
        gt: (N,) int ground-truth object per point of the segmentations' cloud, 0 = none.
        cfg: thresholds.
        nameable: segmentation → the ids of the segments this person can refer to (a
            speaking person only the segments their words tell apart); the mistakes they
            name are among those first. None: every segment (a person who points).
    """

    def __init__(
        self,
        gt: np.ndarray,
        cfg: OracleConfig | None = None,
        nameable: Callable[[Segmentation], set[int]] | None = None,
    ) -> None:
        self.gt = np.asarray(gt).astype(np.int64)
        self.cfg = cfg or OracleConfig()
        self.nameable = nameable
        ids, counts = np.unique(self.gt[self.gt > 0], return_counts=True)
        self.objects = [
            int(i) for i, c in zip(ids, counts, strict=True) if c >= self.cfg.min_object_points
        ]

    # ------------------------------------------------------------------ ground truth

    def _check(self, seg: Segmentation) -> None:
        if len(seg.labels) != len(self.gt):
            raise ValueError(
                f"segmentation has {len(seg.labels)} points, ground truth {len(self.gt)}"
            )

    def objects_in(self, seg: Segmentation, segment_id: int) -> list[int]:
        """Objects in a segment, the most represented first."""
        self._check(seg)
        m = seg.labels == segment_id
        n_seg = int(np.count_nonzero(m))
        if n_seg == 0:
            return []
        out: list[tuple[int, int]] = []
        for o in self.objects:
            obj = self.gt == o
            both = int(np.count_nonzero(obj & m))
            if both == 0:
                continue
            if (
                both >= self.cfg.min_share * np.count_nonzero(obj)
                or both >= self.cfg.min_share * n_seg
            ):
                out.append((both, o))
        return [o for _, o in sorted(out, reverse=True)]

    def multi_object_segments(self, seg: Segmentation) -> list[tuple[int, int]]:
        """``(segment id, object count)`` of segments holding several objects, biggest first."""
        out = []
        for s in seg.segments:
            objs = self.objects_in(seg, s.id)
            if len(objs) >= 2:
                out.append((s.id, len(objs), s.n_points))
        return [(sid, n) for sid, n, _ in sorted(out, key=lambda t: (-t[2], t[0]))]

    def same_object_groups(self, seg: Segmentation) -> list[list[int]]:
        """Groups (≥ 2) of segments that are mostly parts of one object, the most
        conspicuous first: the most points outside the group's largest part (what merging
        it would join), as a person points at the biggest visible mistake, not at ids."""
        self._check(seg)
        owner: dict[int, int] = {}
        size: dict[int, int] = {}
        for s in seg.segments:
            inside = self.gt[seg.labels == s.id]
            if len(inside) == 0:
                continue
            counts = np.bincount(inside)
            counts[0] = 0
            best = int(np.argmax(counts))
            if best > 0 and counts[best] >= 0.6 * len(inside):
                owner[s.id] = best
                size[s.id] = len(inside)
        groups: dict[int, list[int]] = {}
        for sid in sorted(owner):
            groups.setdefault(owner[sid], []).append(sid)
        out = [g for g in groups.values() if len(g) >= 2]

        def joined(g: list[int]) -> int:
            return sum(size[i] for i in g) - max(size[i] for i in g)

        names = self.nameable(seg) if self.nameable is not None else None
        return sorted(out, key=lambda g: (names is not None and not set(g) <= names, -joined(g), g))

    def same_object_pairs(self, seg: Segmentation) -> list[tuple[int, int]]:
        """Pairs of segments that are mostly parts of one object."""
        return [
            (a, b)
            for g in self.same_object_groups(seg)
            for i, a in enumerate(g)
            for b in g[i + 1 :]
        ]

    def relation(self, seg: Segmentation, segment_id: int) -> Relation | None:
        """The true relation of the two biggest objects in a segment (None if fewer).

        TopOf when the higher object rests on the other (its bottom is at least half-way
        up the lower one's top, and not beside it); otherwise NextTo or InFrontOf,
        whichever horizontal split axis their centroids differ more along.
        """
        objs = self.objects_in(seg, segment_id)
        if len(objs) < 2:
            return None
        from perception.resegment import split_axis

        m = seg.labels == segment_id
        pts = seg.cloud.points_world
        height = seg.cloud.height_above_plane()
        ma, mb = m & (self.gt == objs[0]), m & (self.gt == objs[1])
        ca, cb = pts[ma].mean(axis=0), pts[mb].mean(axis=0)
        lo, hi = (ma, mb) if np.median(height[ma]) <= np.median(height[mb]) else (mb, ma)
        bottom_hi = float(np.percentile(height[hi], 5))
        top_lo = float(np.percentile(height[lo], 95))
        horizontal = {
            r: abs(float((cb - ca) @ split_axis(seg, segment_id, r)))
            for r in (Relation.NEXT_TO, Relation.IN_FRONT_OF)
        }
        vertical = abs(float((cb - ca) @ split_axis(seg, segment_id, Relation.TOP_OF)))
        if bottom_hi >= 0.5 * top_lo and vertical > max(horizontal.values()):
            return Relation.TOP_OF
        return max(horizontal, key=lambda r: horizontal[r])

    # ------------------------------------------------------------------ answers

    def answer(self, act: DialogAct, seg: Segmentation) -> DialogAct | None:
        """The person's reply to a robot act (None for acts that need no answer)."""
        if act.kind == ActKind.CHECK_SCENE:
            return self._answer_check(act, seg)
        if act.kind == ActKind.REQUEST_RESEGMENT:
            if act.relation is not None and act.object is not None and act.object.id is not None:
                true = self.relation(seg, act.object.id)
                if true is None or true == act.relation:
                    return _user(ActKind.POS_FEEDBACK)
                return _user(ActKind.NEG_FEEDBACK, relation=true)
            return self._answer_split(act, seg)
        if act.kind == ActKind.REQUEST_MERGE:
            ids = {r.id for r in act.objects if r.id is not None}
            groups = self.same_object_groups(seg)
            for g in groups:
                if ids == set(g):
                    return _user(ActKind.POS_FEEDBACK)
            with_asked = [g for g in groups if ids <= set(g)]
            if with_asked or groups:
                g = (with_asked or groups)[0]
                return _user(ActKind.ASSERT_MERGE, objects=[ObjectRef(id=i) for i in g])
            return _user(ActKind.NEG_FEEDBACK)
        return None

    def _answer_check(self, act: DialogAct, seg: Segmentation) -> DialogAct:
        true_n = len(self.objects)
        n = act.nobjects if act.nobjects is not None else seg.n_segments
        if n != true_n:
            return _user(ActKind.ASSERT_SCENE, nobjects=true_n)
        correct = segment_correctness(seg.labels, self.gt)
        if all(correct.values()):
            return _user(ActKind.POS_FEEDBACK)
        return _user(ActKind.NEG_FEEDBACK)

    def _answer_split(self, act: DialogAct, seg: Segmentation) -> DialogAct:
        multi = self.multi_object_segments(seg)
        asked = act.object.id if act.object is not None else None
        counts = dict(multi)
        if asked is not None and asked in counts:
            if act.nobjects is None or act.nobjects == counts[asked]:
                return _user(ActKind.POS_FEEDBACK)
            return _user(
                ActKind.ASSERT_RESEGMENT, object=ObjectRef(id=asked), nobjects=counts[asked]
            )
        if multi:
            sid, n = multi[0]
            return _user(ActKind.NEG_FEEDBACK, object=ObjectRef(id=sid), nobjects=n)
        return _user(ActKind.NEG_FEEDBACK)


def _user(kind: ActKind, **kwargs: object) -> DialogAct:
    return DialogAct(kind, speaker="user", **kwargs)  # type: ignore[arg-type]
