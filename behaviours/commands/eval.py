"""``interseg eval DATA``: segmentation quality on labelled real data, with and without help.

For every frame of DATA (a folder of labelled mOSD ``.pcd`` files, or an RGB-D folder with
``label/`` in the OCID convention) this segments the frame, scores it (overlap / boundary
P/R/F, share of objects with F ≥ 0.75, point accuracy), lets an interactor answer the scene
analysis' questions (``--interact``), scores the result again, and runs the DBSCAN baseline
on the same above-table cloud. It also scores the *ceiling*: every cloud point labelled with
its own ground-truth object, the best any re-segmentation of that cloud can reach (object
pixels that never reach the cloud are lost to every answer), and names the objects most of
whose pixels never reach it (``out_of_cloud``: a room labelled as an object, an object off the
table) on stderr and in the JSON. Each scene's ``steps`` list,
per answered question, the question, the answer, the segment counts and overlap F before
and after it. Progress goes to stderr; ``--json`` writes::

    {"mean": {"before": M, "after": M}, "baseline": M, "ceiling": M,
     "gain_per_question": [{"scenes": n, "gain": g}, ...], "questions_per_scene": q,
     "seconds_per_frame": s, "scenes": [...], ...}

Interactors are pluggable: :func:`register_interactor` maps a name (``--interact NAME``) to
a factory that gets the ground-truth object of every cloud point and returns an answer
function (robot act, current segmentation) → user act.

Over 500 lines because the whole real-data evaluation is here: reading both data layouts, the
interactors that answer questions (none, oracle, oracle-speech), scoring each scene and the
summaries by category or split; each part is small and only this command uses them.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from behaviours.commands._common import (
    existing_file,
    intrinsics_text,
    output_dir,
    output_file,
    path_text,
    whole,
)
from behaviours.config import load_config
from bus.acts import DialogAct
from bus.errors import InputError
from bus.messages import RgbdFrame
from bus.wording import counted
from perception.types import Segmentation

if TYPE_CHECKING:
    from perception.segment import SegmentConfig

log = logging.getLogger(__name__)

AnswerFn = Callable[[DialogAct, Segmentation], "DialogAct | None"]
#: factory(gt per cloud point (N,) int32, 0 = none) → answer function.
InteractorFactory = Callable[[np.ndarray], AnswerFn]

_INTERACTORS: dict[str, InteractorFactory] = {}


def register_interactor(name: str, factory: InteractorFactory) -> None:
    """Make ``--interact NAME`` available (e.g. ``oracle-speech`` from the dialog side)."""
    _INTERACTORS[name] = factory


#: Modules that register interactors when imported (``oracle-speech``: the dialog side).
_INTERACTOR_MODULES = ("behaviours.commands.ask",)


def interactor_names() -> list[str]:
    """``none`` and every registered interactor (the registering modules imported first)."""
    import importlib

    for name in _INTERACTOR_MODULES:
        try:
            importlib.import_module(name)
        except ImportError as exc:  # a build without the dialog: its interactor is not offered
            log.debug("interactors of %s not registered: %s", name, exc)
    return ["none", *sorted(_INTERACTORS)]


def _oracle_factory(gt: np.ndarray) -> AnswerFn:
    from perception.oracle import Oracle

    return Oracle(gt).answer


register_interactor("oracle", _oracle_factory)


# ----------------------------------------------------------------------------- data


def data_root() -> Path:
    """``$INTERSEG_DATA`` or ``<repo>/../shared/data``."""
    import os

    env = os.environ.get("INTERSEG_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / "shared" / "data"


def object_ids(path: str, raw: np.ndarray) -> np.ndarray:
    """Ground-truth object ids (0 = none) from a frame's raw labels, by data set."""
    from perception.metrics import mosd_objects, ocid_objects

    return mosd_objects(raw) if path.lower().endswith(".pcd") else ocid_objects(raw)


@dataclass
class Scene:
    """One labelled frame."""

    path: str
    frame: RgbdFrame
    gt_image: np.ndarray


def load_scene(path: str, intrinsics: str | None = None) -> Scene:
    """Load a frame and its (H, W) int32 ground-truth object image.

    Args:
        path: a ``.pcd`` file or an RGB-D frame (``folder/rgb/x.png``).
        intrinsics: ``"fx,fy,cx,cy"`` for RGB-D recordings without ``intrinsics.json``.

    Raises:
        InputError: unreadable frame, or a frame without labels.
    """
    from hw.replay import Intrinsics, load_frame

    frame = load_frame(path, Intrinsics.parse(intrinsics) if intrinsics else None)
    if frame.labels is None:
        raise InputError(f"{path}: frame has no ground-truth labels")
    return Scene(path, frame, object_ids(path, frame.labels))


def list_scenes(paths: list[str]) -> list[str]:
    """Every frame under the given files / folders."""
    from hw.replay import list_frames

    out: list[str] = []
    for p in paths:
        out.extend(list_frames(p))
    return out


# ----------------------------------------------------------------------------- one scene


@dataclass
class SceneResult:
    """Everything measured on one frame."""

    name: str
    before: dict[str, float]
    after: dict[str, float]
    baseline: dict[str, float]
    questions: int
    confirmed: bool
    n_objects: int
    n_segments_before: int
    n_segments_after: int
    n_segments_baseline: int
    seconds: dict[str, float]
    helped_objects: list[int]
    helped_accuracy_before: float | None
    helped_accuracy_after: float | None
    acts: list[dict[str, Any]] = field(default_factory=list)
    error: str | None = None
    confusion: dict[str, Any] = field(default_factory=dict)
    group: str = ""
    ceiling: dict[str, float] = field(default_factory=dict)
    steps: list[dict[str, Any]] = field(default_factory=list)
    out_of_cloud: list[dict[str, Any]] = field(default_factory=list)


#: an object most of whose pixels never reach the cloud is flagged (share of its pixels)
OUT_OF_CLOUD_SHARE = 0.5


def objects_out_of_cloud(
    gt_img: np.ndarray, reached_img: np.ndarray, share: float = OUT_OF_CLOUD_SHARE
) -> list[dict[str, Any]]:
    """The ground-truth objects of ``gt_img`` (H, W; 0 = none) of which at least ``share`` of
    the pixels are not labelled with that object in ``reached_img`` (H, W: each cloud point's
    own object, 0 where no point): objects off the table (a room labelled as an object) or lost
    before the segmentation, which no answer can segment. Each: object id, pixels, share out."""
    gt = np.asarray(gt_img)
    reached = np.asarray(reached_img)
    if gt.shape != reached.shape:
        raise InputError(f"label images differ in shape: {gt.shape} and {reached.shape}")
    out: list[dict[str, Any]] = []
    for obj in np.unique(gt[gt > 0]):
        mask = gt == obj
        n = int(mask.sum())
        lost = float(np.count_nonzero(reached[mask] != obj)) / n
        if lost >= share:
            out.append({"object": int(obj), "pixels": n, "out_of_cloud": round(lost, 3)})
    return out


def _confusion_json(pred: np.ndarray, gt: np.ndarray) -> dict[str, Any]:
    """Row-normalised confusion of objects (rows, 0 = not an object) against segments."""
    from perception.metrics import confusion_matrix

    matrix, gt_ids, pred_ids = confusion_matrix(pred, gt)
    return {
        "object_ids": gt_ids,
        "segment_ids": pred_ids,
        "matrix": [[round(float(v), 4) for v in row] for row in matrix],
    }


def _act_json(act: DialogAct) -> dict[str, Any]:
    return {"speaker": act.speaker, "kind": act.kind.value, **act.args()}


@dataclass
class _Talk:
    """What the dialog of :func:`_interact` did: the final segmentation, the questions
    asked, whether it ended confirmed, its acts, the objects its operations touched and,
    per answered question, the question, the answer and the segmentation it was asked on."""

    final: Segmentation
    questions: int = 0
    confirmed: bool = False
    acts: list[dict[str, Any]] = field(default_factory=list)
    helped: list[int] = field(default_factory=list)
    asked: list[tuple[DialogAct, DialogAct | None, Segmentation]] = field(default_factory=list)


def question_steps(talk: _Talk, gt_img: np.ndarray) -> list[dict[str, Any]]:
    """Per answered question: the question, the answer, the overlap F of the segmentation it
    was asked on and of the one the answer left (the next question's, or the final one), the
    segment counts, and the F gain the answer brought."""
    from perception.metrics import evaluate

    segs = [s for _, _, s in talk.asked] + [talk.final]
    f = [evaluate(s.label_image(), gt_img).overlap_f for s in segs]
    return [
        {
            "question": _act_json(q),
            "answer": _act_json(a) if a is not None else None,
            "segments": [segs[k].n_segments, segs[k + 1].n_segments],
            "f": [round(f[k], 4), round(f[k + 1], 4)],
            "gain": round(f[k + 1] - f[k], 4),
        }
        for k, (q, a, _) in enumerate(talk.asked)
    ]


def _interact(
    seg: Segmentation,
    ranking: list[tuple[int, float]],
    rank: Callable[[Segmentation], list[tuple[int, float]]],
    interact: str,
    max_questions: int,
    gt_pts: np.ndarray,
) -> _Talk:
    """The dialog on ``seg`` with the ``interact`` interactor (``"none"``: no dialog); an
    object is helped when its operations touched at least half of its (N,) points of
    ``gt_pts``."""
    from perception.analysis import SceneAnalysis, run_dialog

    if interact == "none":
        return _Talk(seg)
    analysis = SceneAnalysis(seg, lambda s: ranking if s is seg else rank(s))
    person = _INTERACTORS[interact](gt_pts)
    asked: list[tuple[DialogAct, DialogAct | None, Segmentation]] = []

    def answer(act: DialogAct, now: Segmentation) -> DialogAct | None:
        reply = person(act, now)
        asked.append((act, reply, now))
        return reply

    outcome = run_dialog(analysis, answer, max_questions=max_questions)
    touched = np.zeros(len(gt_pts), dtype=bool)
    for op in analysis.operations:
        touched |= op.points
    helped = [
        int(o)
        for o in np.unique(gt_pts[gt_pts > 0])
        if np.count_nonzero(touched & (gt_pts == o)) >= 0.5 * np.count_nonzero(gt_pts == o)
    ]
    acts = [_act_json(a) for a in outcome.acts]
    return _Talk(analysis.seg, outcome.questions, outcome.confirmed, acts, helped, asked)


def evaluate_scene(
    scene: Scene,
    rank: Callable[[Segmentation], list[tuple[int, float]]],
    interact: str,
    max_questions: int,
    images: Path | None = None,
    segment: SegmentConfig | None = None,
) -> SceneResult:
    """Segment (as ``segment`` says; None: the defaults), score, interact, score again, and
    run the baseline on one frame."""
    from perception.baseline import euclidean_clusters
    from perception.cloud import frame_to_cloud
    from perception.metrics import evaluate, point_accuracy
    from perception.segment import SegmentConfig, segment_cloud

    cfg = segment or SegmentConfig()
    sec: dict[str, float] = {}
    t = time.perf_counter()
    cloud = frame_to_cloud(scene.frame, cfg.cloud)
    sec["cloud"] = time.perf_counter() - t
    t = time.perf_counter()
    seg = segment_cloud(cloud, cfg, rgb=scene.frame.rgb)
    sec["segment"] = time.perf_counter() - t
    t = time.perf_counter()
    ranking = rank(seg)
    sec["rank"] = time.perf_counter() - t
    gt_img = scene.gt_image
    before_img = seg.label_image()
    before = evaluate(before_img, gt_img)

    gt_pts = (
        object_ids(scene.path, cloud.gt_labels)
        if cloud.gt_labels is not None
        else np.zeros(len(cloud), np.int32)
    )
    t = time.perf_counter()
    talk = _interact(seg, ranking, rank, interact, max_questions, gt_pts)
    final, after_img = talk.final, talk.final.label_image()
    sec["interact"] = time.perf_counter() - t
    after = evaluate(after_img, gt_img)

    steps = question_steps(talk, gt_img)
    reached_img = cloud.label_image(gt_pts)

    t = time.perf_counter()
    base_labels = euclidean_clusters(cloud)
    sec["baseline"] = time.perf_counter() - t + sec["cloud"]
    base_img = cloud.label_image(base_labels)
    baseline = evaluate(base_img, gt_img)

    if images is not None:
        _write_images(images, Path(scene.path), scene.frame.rgb, before_img, after_img, base_img)
    return SceneResult(
        name=Path(scene.path).name,
        before=before.as_dict(),
        after=after.as_dict(),
        baseline=baseline.as_dict(),
        questions=talk.questions,
        confirmed=talk.confirmed,
        n_objects=len([o for o in np.unique(gt_img) if o > 0]),
        n_segments_before=seg.n_segments,
        n_segments_after=final.n_segments,
        n_segments_baseline=int(base_labels.max(initial=0)),
        seconds=sec,
        helped_objects=talk.helped,
        helped_accuracy_before=point_accuracy(before_img, gt_img, talk.helped)
        if talk.helped
        else None,
        helped_accuracy_after=point_accuracy(after_img, gt_img, talk.helped)
        if talk.helped
        else None,
        acts=talk.acts,
        confusion={
            "before": _confusion_json(before_img, gt_img),
            "after": _confusion_json(after_img, gt_img),
        },
        ceiling=evaluate(reached_img, gt_img).as_dict(),
        steps=steps,
        out_of_cloud=objects_out_of_cloud(gt_img, reached_img),
    )


def _colour_labels(rgb: np.ndarray, labels: np.ndarray) -> np.ndarray:
    import cv2

    lut = cv2.applyColorMap(
        ((np.arange(256) * 37) % 256).astype(np.uint8).reshape(256, 1), cv2.COLORMAP_HSV
    ).reshape(256, 3)
    out = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR) // 3
    m = labels > 0
    out[m] = (0.4 * out[m] + 0.6 * lut[labels[m] % 256]).astype(np.uint8)
    return np.asarray(out)


def _write_images(
    folder: Path,
    path: Path,
    rgb: np.ndarray,
    before: np.ndarray,
    after: np.ndarray,
    base: np.ndarray,
) -> None:
    import cv2

    folder.mkdir(parents=True, exist_ok=True)
    stem = path.stem if path.suffix == ".pcd" else f"{path.parent.parent.name}_{path.stem}"
    row = np.hstack([_colour_labels(rgb, x.astype(np.int64)) for x in (before, after, base)])
    cv2.imwrite(str(folder / f"{stem}_before_after_dbscan.png"), row)


# ----------------------------------------------------------------------------- summary


def _mean(rows: list[dict[str, float]]) -> dict[str, float]:
    from perception.metrics import METRIC_NAMES

    if not rows:
        return dict.fromkeys(METRIC_NAMES, 0.0)
    return {k: float(np.mean([r[k] for r in rows])) for k in METRIC_NAMES}


def by_group(results: list[SceneResult]) -> dict[str, dict[str, Any]]:
    """Per group (``SceneResult.group``, in order of first appearance): scenes and means."""
    out: dict[str, dict[str, Any]] = {}
    for g in dict.fromkeys(r.group for r in results):
        rows = [r for r in results if r.group == g and r.error is None]
        out[g] = {
            "n_scenes": len(rows),
            "before": _mean([r.before for r in rows]),
            "after": _mean([r.after for r in rows]),
            "baseline": _mean([r.baseline for r in rows]),
            "ceiling": _mean([r.ceiling for r in rows if r.ceiling]),
            "questions_per_scene": float(np.mean([r.questions for r in rows])) if rows else 0.0,
        }
    return out


def gain_per_question(results: list[SceneResult]) -> list[dict[str, float]]:
    """Per question position (first, second, …): the scenes that got that many answers and
    the mean overlap-F gain the answer brought there."""
    longest = max((len(r.steps) for r in results), default=0)
    out = []
    for k in range(longest):
        gains = [r.steps[k]["gain"] for r in results if len(r.steps) > k]
        out.append({"scenes": len(gains), "gain": float(np.mean(gains))})
    return out


def summarise(
    results: list[SceneResult], interact: str, max_questions: int, by: str | None = None
) -> dict[str, Any]:
    """The ``--json`` document (with ``"by"`` and ``"groups"`` when grouped)."""
    ok = [r for r in results if r.error is None]
    stages = ["cloud", "segment", "rank", "interact", "baseline"]
    per_stage = {
        s: float(np.mean([r.seconds.get(s, 0.0) for r in ok])) if ok else 0.0 for s in stages
    }
    hb = [r.helped_accuracy_before for r in ok if r.helped_accuracy_before is not None]
    ha = [r.helped_accuracy_after for r in ok if r.helped_accuracy_after is not None]
    return {
        "mean": {"before": _mean([r.before for r in ok]), "after": _mean([r.after for r in ok])},
        "baseline": _mean([r.baseline for r in ok]),
        "ceiling": _mean([r.ceiling for r in ok if r.ceiling]),
        "gain_per_question": gain_per_question(ok),
        "questions_per_scene": float(np.mean([r.questions for r in ok])) if ok else 0.0,
        "seconds_per_frame": per_stage["cloud"] + per_stage["segment"] + per_stage["rank"],
        "seconds_per_stage": per_stage,
        "helped_point_accuracy": {
            "scenes": len(hb),
            "before": float(np.mean(hb)) if hb else None,
            "after": float(np.mean(ha)) if ha else None,
            "gain": float(np.mean(ha) - np.mean(hb)) if hb else None,
        },
        "interact": interact,
        "max_questions": max_questions,
        "n_scenes": len(ok),
        "n_failed": len(results) - len(ok),
        **({"by": by, "groups": by_group(results)} if by else {}),
        "scenes": [vars(r) for r in results],
    }


def print_groups(summary: dict[str, Any]) -> None:
    """The per-group table of a grouped summary: overlap F before / after / DBSCAN / the
    cloud's ceiling."""
    print(
        f"by {summary['by']}: {'scenes':>6s} {'F before':>9s} {'F after':>9s} {'dbscan':>9s} "
        f"{'ceiling':>9s}"
    )
    for g, row in summary["groups"].items():
        print(
            f"  {g:14s} {row['n_scenes']:4d} {row['before']['overlap_f']:9.3f} "
            f"{row['after']['overlap_f']:9.3f} {row['baseline']['overlap_f']:9.3f} "
            f"{row['ceiling']['overlap_f']:9.3f}"
        )


def print_summary(summary: dict[str, Any]) -> None:
    """The table of a summary: mean metrics before / after / DBSCAN / ceiling, the groups,
    the gain per question, the helped objects and the time per stage."""
    m = summary["mean"]
    print(f"scenes: {summary['n_scenes']} ({summary['n_failed']} failed)")
    print(f"{'':10s} " + " ".join(f"{k:>14s}" for k in m["before"]))
    for label, row in (
        ("before", m["before"]),
        ("after", m["after"]),
        ("dbscan", summary["baseline"]),
        ("ceiling", summary["ceiling"]),
    ):
        print(f"{label:10s} " + " ".join(f"{v:14.3f}" for v in row.values()))
    if "groups" in summary:
        print_groups(summary)
    if summary["gain_per_question"]:
        print(
            "overlap F gain per question (scenes): "
            + ", ".join(
                f"q{k} {g['gain']:+.3f} ({g['scenes']})"
                for k, g in enumerate(summary["gain_per_question"], start=1)
            )
        )
    hp = summary["helped_point_accuracy"]
    if hp["scenes"]:
        print(
            f"point accuracy of helped objects ({counted(hp['scenes'], 'scene')}): "
            f"{hp['before']:.3f} → {hp['after']:.3f} ({100 * hp['gain']:+.1f} points)"
        )
    print(
        f"questions per scene: {summary['questions_per_scene']:.2f}; seconds per frame "
        f"(frame → labels + rank): {summary['seconds_per_frame']:.2f}; per stage: "
        + ", ".join(f"{k} {v:.3f}" for k, v in summary["seconds_per_stage"].items())
    )


# ----------------------------------------------------------------------------- command


def run_eval(args: argparse.Namespace) -> int:
    """Handler of ``interseg eval``."""
    from perception.categories import group_of
    from perception.ranker import Ranker, load_default

    if args.interact not in interactor_names():
        raise InputError(
            f"--interact {args.interact!r}: choose one of {', '.join(interactor_names())}"
        )
    if args.max_questions < 0:
        raise InputError(f"--max-questions must be ≥ 0, got {args.max_questions}")
    if args.json:
        output_file(Path(args.json), "--json")
    if args.images:
        output_dir(Path(args.images), "--images")
    segment = load_config(args.config).perception.segment
    ranker = Ranker.load(args.model) if args.model else load_default()
    paths = list_scenes(args.data)
    images = Path(args.images) if args.images else None
    results: list[SceneResult] = []
    for k, path in enumerate(paths, start=1):
        name = Path(path).name
        try:
            scene = load_scene(path, args.intrinsics)
            res = evaluate_scene(
                scene, ranker.rank, args.interact, args.max_questions, images, segment
            )
        except Exception as exc:  # one scene's failure is recorded; the evaluation goes on
            what = "skipped" if isinstance(exc, InputError) else "failed"
            error = str(exc) if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}"
            if not isinstance(exc, InputError):
                log.warning("scene %s failed", name, exc_info=True)
            print(f"[{k}/{len(paths)}] {name}: {what}: {error}", file=sys.stderr)
            results.append(
                SceneResult(name, {}, {}, {}, 0, False, 0, 0, 0, 0, {}, [], None, None, [], error)
            )
            if args.by:
                results[-1].group = group_of(path, args.by)
            continue
        if args.by:
            res.group = group_of(path, args.by)
        results.append(res)
        print(
            f"[{k}/{len(paths)}] {name}: objects {res.n_objects}, segments "
            f"{res.n_segments_before}→{res.n_segments_after} (dbscan {res.n_segments_baseline}), "
            f"F {res.before['overlap_f']:.2f}→{res.after['overlap_f']:.2f} "
            f"(dbscan {res.baseline['overlap_f']:.2f}), {res.questions} q, "
            f"{sum(res.seconds.values()):.1f} s",
            file=sys.stderr,
            flush=True,
        )
        for o in res.out_of_cloud:
            print(
                f"    object {o['object']}: {100 * o['out_of_cloud']:.0f} % of its "
                f"{o['pixels']} pixels never reach the cloud (off the table, or lost before "
                "the segmentation): no answer can segment it",
                file=sys.stderr,
            )
    summary = summarise(results, args.interact, args.max_questions, args.by)
    if summary["n_scenes"]:
        print_summary(summary)
    else:  # no table of zeros for frames that were never scored
        print(f"scenes: 0 ({summary['n_failed']} failed): nothing scored")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(summary, indent=1))
    return 0 if summary["n_scenes"] else 1


def register(subparsers: Any) -> None:
    """Add ``interseg eval``."""
    p = subparsers.add_parser(
        "eval",
        help="score segmentation (before/after questions, DBSCAN baseline) on labelled data",
        description="Segmentation quality on labelled real data, with and without help: each "
        "frame of DATA (labelled mOSD .pcd files, or an RGB-D folder with label/ as in OCID) is "
        "segmented and scored (overlap and boundary P/R/F, objects with F ≥ 0.75, point "
        "accuracy), an interactor answers the scene analysis' questions, the result is scored "
        "again, and the DBSCAN baseline runs on the same cloud.",
    )
    p.add_argument(
        "data",
        nargs="+",
        metavar="DATA",
        help="labelled .pcd file(s) / folder, or RGB-D folder with label/",
    )
    p.add_argument(
        "--interact",
        default="oracle",
        help="who answers the questions: none, oracle, or a registered interactor "
        "(default: oracle)",
    )
    p.add_argument(
        "--max-questions", type=whole(0, 100), default=3, help="questions per scene (default: 3)"
    )
    p.add_argument(
        "--json", type=path_text, metavar="FILE", help="write the results as JSON (default: not)"
    )
    p.add_argument(
        "--images",
        type=path_text,
        metavar="DIR",
        help="write before/after/DBSCAN overlays (default: not)",
    )
    p.add_argument(
        "--model", type=path_text, metavar="FILE", help="ranker model (default: the shipped one)"
    )
    p.add_argument(
        "--by",
        choices=("category", "split"),
        help="also report per scene category (mOSD boxes, stacked, occluded, cylinders, "
        "cluttered; other data by its folder) or per named split (the data folder; default: "
        "overall only)",
    )
    p.add_argument(
        "--intrinsics",
        type=intrinsics_text,
        metavar="FX,FY,CX,CY",
        help="for RGB-D recordings without intrinsics.json (OCID: 615,615,320,240; default: "
        "the recording's intrinsics.json)",
    )
    p.add_argument(
        "--config",
        type=existing_file,
        help="the application's YAML configuration: its perception.segment section "
        "(default: the built-in defaults)",
    )
    p.set_defaults(func=run_eval)
