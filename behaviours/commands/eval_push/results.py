"""What an evaluation collects (:class:`Collected`, of :class:`ObjectTrial` and :class:`PushRow`)
and its summary (:func:`summarise`, :class:`EvalPushResult`), written as JSON with the keys
earlier runs wrote (Fig. 6 is drawn from it by :func:`behaviours.plotting.plot_fig6`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Table I's conditions, in the order the JSON lists them
CONDITIONS = ("similar_view", "different_view", "occluded", "false_positive", "after_push_3")


def _without_none(pairs: Sequence[tuple[str, Any]]) -> dict[str, Any]:
    return {k: v for k, v in pairs if v is not None}


@dataclass
class PushRow:
    """One push of a trial.

    Attributes:
        push: its number in the trial, from 1.
        segmentation_ratio: share of the object's pixels the segmentation covers (0-1).
        false_positive_rate: share of the segmentation not on the object (0-1).
        status: the push's outcome (``pushed…``, refused, stopped on contact, no hypothesis).
        out_of_reach: refused, every try, as beyond the arms' reach (``None``: no push tried).
        changed: whether the analysis saw the scene change.
        seconds: how long the analysis took.
        object_moved_m: how far the object truly moved.
        tilt_deg: how far the object truly tilted.
        relocalised: whether the tracked hypothesis was relocalised onto the object
            (``None``: not judged).
        relocalised_o3d: the same for Open3D's coloured ICP (``None``: not compared).
    """

    push: int
    segmentation_ratio: float
    false_positive_rate: float
    status: str
    out_of_reach: bool | None = None
    changed: bool | None = None
    seconds: float | None = None
    object_moved_m: float | None = None
    tilt_deg: float | None = None
    relocalised: bool | None = None
    relocalised_o3d: bool | None = None

    def to_json(self) -> dict[str, Any]:
        """The row as JSON (fields that are ``None`` left out)."""
        return _without_none(
            [
                ("push", self.push),
                ("segmentation_ratio", self.segmentation_ratio),
                ("false_positive_rate", self.false_positive_rate),
                ("status", self.status),
                ("out_of_reach", self.out_of_reach),
                ("made", self.made),
                ("changed", self.changed),
                ("seconds", self.seconds),
                ("object_moved_m", self.object_moved_m),
                ("tilt_deg", self.tilt_deg),
                ("relocalised", self.relocalised),
                ("relocalised_o3d", self.relocalised_o3d),
            ]
        )

    @property
    def made(self) -> bool:
        """Whether the hand made the push (status ``pushed…``, and not refused as out of
        reach): only such a push is scored as one of Fig. 6's pushes."""
        return str(self.status).startswith("pushed") and not self.out_of_reach


@dataclass
class ObjectTrial:
    """One trial of one object.

    Attributes:
        scene: the scene's name.
        label: the object's ground-truth label (its index in the scene + 1).
        per_push: the trial's pushes in order.
        name: the object's URDF (``None`` when no hypothesis stood for it).
        recognition: Table I's outcome per condition (``None``: no model learned).
        occluders_left_out: per view, the URDFs of the objects left out of it.
        learned_tilt_deg: how far the object was tilted when its model was learned.
    """

    scene: str
    label: int
    per_push: list[PushRow]
    name: str | None = None
    recognition: dict[str, bool] | None = None
    occluders_left_out: dict[str, list[str]] | None = None
    learned_tilt_deg: float | None = None

    @property
    def out_of_reach(self) -> bool:
        """Whether every push was refused as beyond the arms' reach (see :func:`out_of_reach`)."""
        return bool(self.per_push) and all(bool(r.out_of_reach) for r in self.per_push)

    @property
    def made(self) -> list[PushRow]:
        """The pushes the hand made (:attr:`PushRow.made`), in order: its first, second, …
        push of Fig. 6."""
        return [r for r in self.per_push if r.made]

    def to_json(self) -> dict[str, Any]:
        """The trial as JSON (fields that are ``None`` left out)."""
        return _without_none(
            [
                ("scene", self.scene),
                ("label", self.label),
                ("name", self.name),
                ("per_push", [r.to_json() for r in self.per_push]),
                ("recognition", self.recognition),
                ("occluders_left_out", self.occluders_left_out),
                ("learned_tilt_deg", self.learned_tilt_deg),
            ]
        )


@dataclass
class Collected:
    """What a run collects, trial by trial (see :func:`summarise`).

    Attributes:
        objects: the object trials measured.
        skipped: the trials and Table I views skipped, the object too hidden, with why.
        no_hypothesis: trials where no hypothesis stood for the object.
        analysis_s: seconds of each analysis that saw a change.
        reloc: each judged relocalisation of ours.
        reloc_o3d: each judged relocalisation of Open3D's coloured ICP …
        reloc_o3d_pair: … ours on the same pushes …
        reloc_o3d_s: … Open3D's seconds …
        reloc_ours_s: … and ours.
        recognition: Table I's outcomes per condition (:data:`CONDITIONS`).
    """

    objects: list[ObjectTrial] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    no_hypothesis: int = 0
    analysis_s: list[float] = field(default_factory=list)
    reloc: list[bool] = field(default_factory=list)
    reloc_o3d: list[bool] = field(default_factory=list)
    reloc_o3d_pair: list[bool] = field(default_factory=list)
    reloc_o3d_s: list[float] = field(default_factory=list)
    reloc_ours_s: list[float] = field(default_factory=list)
    recognition: dict[str, list[bool]] = field(default_factory=lambda: {c: [] for c in CONDITIONS})


@dataclass(frozen=True)
class Fig6Point:
    """Mean segmentation ratio and false-positive rate after push ``push`` (from 1) over the
    ``n`` objects pushed that many times."""

    push: int
    segmentation_ratio: float
    false_positive_rate: float
    n: int = 0

    def to_json(self) -> dict[str, Any]:
        """The point as JSON."""
        return {
            "push": self.push,
            "segmentation_ratio": self.segmentation_ratio,
            "false_positive_rate": self.false_positive_rate,
            "n": self.n,
        }


@dataclass(frozen=True)
class EvalPushResult:
    """The summary of a run: Fig. 6 (objects out of reach left out), the relocalisation
    success, the median analysis time, Table I's rates, and the details (``details`` keeps
    the JSON's keys: counts, Open3D's figures, the out-of-reach and skipped trials, Fig. 6
    with every object, the object trials, the wall time, the twin's mode)."""

    per_push: list[Fig6Point]
    relocalisation_success: float
    seconds_per_analysis: float
    recognition: dict[str, float]
    details: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """The summary as JSON, with the keys earlier runs wrote."""
        return {
            "per_push": [p.to_json() for p in self.per_push],
            "relocalisation_success": self.relocalisation_success,
            "seconds_per_analysis": self.seconds_per_analysis,
            "recognition": self.recognition,
            "details": self.details,
        }


def learning_pushes(statuses: list[str]) -> list[int]:
    """Which pushes (0-based) of those with ``statuses`` Table I's model is learned from: the
    first two the hand made (status ``pushed…``; one refused or stopped on contact is no
    push). The model is learned after the second, or after the first when the second did
    not verify the object moving (:func:`~perception.push.descriptor.learn_after_push`), as
    :class:`~perception.push.session.PushSession` learns it."""
    return [k for k, st in enumerate(statuses) if str(st).startswith("pushed")][:2]


def out_of_reach(per_push: Sequence[Mapping[str, Any]]) -> bool:
    """Whether a trial's every push (as the JSON lists them) was refused before the arm moved
    because no arm can reach the object: it was never pushed, so it is no pushed object of
    Fig. 6 or Table I."""
    return bool(per_push) and all(r.get("out_of_reach", False) for r in per_push)


def fig6_points(
    objects: Sequence[ObjectTrial], pushes: int, missing_as_zero: bool = False
) -> list[Fig6Point]:
    """Mean segmentation ratio and false-positive rate after each push the hand made over
    ``objects``: point k is each object's row after its k-th made push (a refused push is no
    push and is not scored); an object made fewer is left out of it, or, with
    ``missing_as_zero``, counted as ratio 0 and false-positive rate 0."""
    out = []
    for k in range(pushes):
        rs = [o.made[k] for o in objects if len(o.made) > k]
        n_zero = sum(1 for o in objects if len(o.made) <= k) if missing_as_zero else 0
        ratios = [r.segmentation_ratio for r in rs] + [0.0] * n_zero
        fps = [r.false_positive_rate for r in rs] + [0.0] * n_zero
        out.append(Fig6Point(k + 1, _mean(ratios), _mean(fps), len(ratios)))
    return out


def push_tally(objects: Sequence[ObjectTrial]) -> dict[str, Any]:
    """How many pushes were tried (every row but those of a trial without a hypothesis),
    made (:attr:`PushRow.made`) and not made; each push refused as beyond every arm's reach
    (``out_of_reach``) and each other push not made, with its status (``not_made``), as
    ``scene/label name push k``."""
    tried = [(o, r) for o in objects for r in o.per_push if r.status != "no hypothesis"]

    def name(o: ObjectTrial, r: PushRow) -> str:
        return f"{o.scene}/{o.label} {o.name or ''}".strip() + f" push {r.push}"

    return {
        "pushes_tried": len(tried),
        "pushes_made": sum(1 for _, r in tried if r.made),
        "pushes_not_pushed": sum(1 for _, r in tried if not r.made),
        "out_of_reach": [name(o, r) for o, r in tried if r.out_of_reach],
        "not_made": [
            f"{name(o, r)}: {r.status}" for o, r in tried if not r.made and not r.out_of_reach
        ],
    }


def _mean(xs: Sequence[float | bool]) -> float:
    return float(np.mean(xs)) if xs else 0.0


def _median(xs: Sequence[float]) -> float:
    return float(np.median(xs)) if xs else 0.0


def summarise(rows: Collected, pushes: int, wall_s: float, free_running: bool) -> EvalPushResult:
    """The result from the rows collected so far, of ``pushes`` per trial, after ``wall_s``
    seconds: Fig. 6 over the pushes made (:func:`fig6_points`; objects out of the arms' reach
    left out and listed in ``out_of_reach_trials``; ``details.per_push_all_objects`` counts
    every trial, a push not made as 0) and the pushes tried, made and not made
    (:func:`push_tally`)."""
    reached = [o for o in rows.objects if not o.out_of_reach]
    rec = rows.recognition
    every_push = [r for o in rows.objects for r in o.per_push]
    details: dict[str, Any] = {
        "n_object_trials": len(rows.objects),
        "n_relocalisations": len(rows.reloc),
        "open3d_coloured_icp_success": _mean(rows.reloc_o3d),
        "ours_success_on_open3d_pushes": _mean(rows.reloc_o3d_pair),
        "n_open3d_comparisons": len(rows.reloc_o3d),
        "open3d_coloured_icp_median_s": _median(rows.reloc_o3d_s),
        "ours_median_s_per_hypothesis": _median(rows.reloc_ours_s),
        "mean_seconds_per_analysis": _mean(rows.analysis_s),
        **push_tally(rows.objects),
        "pushes_toppled": sum((r.tilt_deg or 0.0) > 30.0 for r in every_push),
        "recognition_counts": {k: len(v) for k, v in rec.items()},
        "objects_without_hypothesis": rows.no_hypothesis,
        "views_without_occluders": sum(len(o.occluders_left_out or {}) for o in rows.objects),
        "out_of_reach_trials": [
            f"{o.scene}/{o.label} {o.name or ''}".strip() for o in rows.objects if o.out_of_reach
        ],
        "per_push_all_objects": [
            p.to_json() for p in fig6_points(rows.objects, pushes, missing_as_zero=True)
        ],
        "skipped": rows.skipped,
        "objects": [o.to_json() for o in rows.objects],
        "wall_s": wall_s,
        "twin": "free-running" if free_running else "lockstep",
    }
    return EvalPushResult(
        per_push=fig6_points(reached, pushes),
        relocalisation_success=_mean(rows.reloc),
        seconds_per_analysis=_median(rows.analysis_s),
        recognition={k: _mean(v) for k, v in rec.items()},
        details=details,
    )
