"""``interseg ranker train|eval``: build and measure the segment-uncertainty ranker.

Examples come from labelled frames (mOSD ``.pcd`` or OCID RGB-D folders, default
``$INTERSEG_DATA/mosd-learn``): the segments of the real segmentation of each frame
(``--source segmenter``), ground-truth hypotheses (every object, touching pairs merged, the
largest object halved; ``--source gt``) or both (default). Each segment is labelled wrong or
correct by the rule of :mod:`perception.ranker` (80 % purity and 80 % coverage). A segment
whose point set another hypothesis of the same scene already gave (each object of the
ground truth is in every merged-pair hypothesis) is counted once. Twin examples come the same
way from random twin scenes (:func:`sim.scene.random_scene`, rendered by
:class:`sim.twin.Twin`, labelled by the twin's ground truth); their features are used as the
twin gives them, as the perception service sees them when the twin runs.

``ranker train`` splits the frames of DATA by scene, in their listed order: of every five
consecutive frames the first three train the SVM, the fourth calibrates its probabilities
(:meth:`perception.ranker.Ranker.calibrate`) and the fifth is held out; frames given with
``--held-out`` are held out too. Twin scenes are drawn from three disjoint seed ranges, one
each for training (``--twin N``), calibration (``--twin-calibration N``) and held-out
(``--twin-held-out N``). Real and twin examples weigh the same in total, in training and in
calibration (:func:`perception.ranker.domain_weights`). The model's metadata records the
frames and seeds of each role, and the ROC AUC and expected calibration error (10
equal-count bins, :mod:`perception.calibration`) on the held-out real and twin examples,
before and after calibration: what :meth:`~perception.ranker.Ranker.calibration_shown` reads.

``ranker eval`` reports the ROC AUC as in the paper: 5 random splits, 50 training examples
(25 wrong and 25 correct, as in the paper; ``--unbalanced`` draws them at random), the
rest for testing; ``C`` and ``gamma`` are chosen by cross-validation on the 50 alone
(``--no-tune``: the defaults). With ``--twin N`` also train on the segments of N random
twin scenes and test on the real ones; the twin features are first given the real ones'
per-feature mean and spread (:func:`perception.ranker.align_moments`, no labels used),
because the twin's flat colours and small objects put its hue entropy and sizes far outside
the real range. Then it measures a model (``--model``, default the shipped one) on held-out
sets: the frames of DATA the model was neither trained nor calibrated on (real), and
``--held-out-twin N`` twin scenes from a seed range the model never used (twin): ROC AUC,
ECE and reliability bins (cases per bin) of each, and a reliability diagram
(``--plot FILE.png``). ``--json FILE`` writes ``{"auc": a, "splits": [...], "held_out":
{"real": {...}, "twin": {...}}, ...}`` (``"twin": {...}`` with ``--twin``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from behaviours.commands._common import intrinsics_text, output_file, path_text, seed, whole
from bus.errors import InputError

#: Where ``ranker train`` writes its model unless told (the shipped one is replaced only with
#: ``--replace-shipped``).
TRAIN_OUT = "ranker.json"

if TYPE_CHECKING:
    from perception.ranker import Ranker

SOURCES = ("segmenter", "gt", "both")
#: Roles of the frames of DATA in ``ranker train``, by position modulo the cycle's length.
ROLE_CYCLE = ("train", "train", "train", "calibration", "held_out")
#: Seed range of each role's twin scenes (scene k of a range has seed ``range · 1000 + k``).
TWIN_SEED_RANGE = {"train": 0, "calibration": 1, "held_out": 2}
#: Twin scenes one seed range holds.
TWIN_RANGE_SIZE = 1000


def _default_data() -> list[str]:
    from behaviours.commands.eval import data_root

    return [str(data_root() / "mosd-learn")]


def frame_key(path: str) -> str:
    """A frame's name in model metadata: ``set/file.pcd`` or ``set/rgb/file.png``."""
    parts = Path(path).parts
    return "/".join(parts[-3:] if Path(path).suffix.lower() == ".png" else parts[-2:])


@dataclass
class Examples:
    """Training examples and the frames they came from.

    Attributes:
        X: (S, F) float64 features.
        y: (S,) int64 labels, 1 = wrong.
        scene: (S,) int64 index in ``frames`` of each example's frame.
        frames: the frames' keys (:func:`frame_key`).
    """

    X: np.ndarray
    y: np.ndarray
    scene: np.ndarray
    frames: list[str]

    def of_frames(self, keys: set[str]) -> tuple[np.ndarray, np.ndarray]:
        """``(X, y)`` of the examples whose frame is in ``keys``."""
        m = np.isin(self.scene, [k for k, f in enumerate(self.frames) if f in keys])
        return self.X[m], self.y[m]


def collect_examples(
    paths: list[str], source: str, cache: str | None = None, intrinsics: str | None = None
) -> Examples:
    """Features and labels of every training segment of the given frames.

    The cache (``.npz``) always holds both kinds of examples and is filtered by ``source``.

    Args:
        paths: frames and folders of frames.
        source: ``segmenter``, ``gt`` or ``both`` (see the module docstring).
        cache: ``.npz`` file to reuse / store the examples.
        intrinsics: ``"fx,fy,cx,cy"`` for RGB-D frames without ``intrinsics.json``
            (``.pcd`` frames always use their own).
    """
    X, y, s, kind, frames = _all_examples(paths, cache, intrinsics)
    keep = np.ones(len(y), dtype=bool)
    if source == "segmenter":
        keep = kind == 0
    elif source == "gt":
        keep = kind == 1
    if not keep.any():
        raise InputError(f"no {source} training examples in {paths}")
    return Examples(X[keep], y[keep], s[keep], [frame_key(f) for f in frames])


def _all_examples(
    paths: list[str], cache: str | None, intrinsics: str | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    from behaviours.commands.eval import list_scenes, load_scene, object_ids
    from perception.cloud import frame_to_cloud
    from perception.features import FEATURE_NAMES, FEATURE_VERSION
    from perception.ranker import ground_truth_hypotheses, training_examples
    from perception.segment import SegmentConfig, segment_cloud

    frames = list_scenes(paths)
    key = {
        "frames": frames,
        "features": list(FEATURE_NAMES),
        "version": FEATURE_VERSION,
        "intrinsics": intrinsics,
    }
    if cache and Path(cache).is_file():
        with np.load(cache, allow_pickle=False) as d:
            if json.loads(str(d["key"])) == key:
                print(f"examples from cache {cache}", file=sys.stderr)
                return d["X"], d["y"], d["scene"], d["kind"], frames
    Xs, ys, ss, ks = [], [], [], []
    cfg = SegmentConfig()
    for k, path in enumerate(frames):
        t = time.perf_counter()
        scene = load_scene(path, None if path.lower().endswith(".pcd") else intrinsics)
        cloud = frame_to_cloud(scene.frame, cfg.cloud)
        if cloud.gt_labels is None or len(cloud) == 0:
            print(f"[{k + 1}/{len(frames)}] {path}: no labelled points, skipped", file=sys.stderr)
            continue
        gt = object_ids(path, cloud.gt_labels)
        hyps: list[tuple[int, Any]] = [(0, segment_cloud(cloud, cfg, rgb=scene.frame.rgb))]
        hyps.extend((1, h) for h in ground_truth_hypotheses(cloud, gt))
        n = 0
        seen: set[bytes] = set()
        for kind, h in hyps:
            X, y = training_examples(h, gt, seen)
            Xs.append(X)
            ys.append(y)
            ss.append(np.full(len(y), k))
            ks.append(np.full(len(y), kind))
            n += len(y)
        print(
            f"[{k + 1}/{len(frames)}] {Path(path).name}: {n} examples "
            f"({time.perf_counter() - t:.1f} s)",
            file=sys.stderr,
            flush=True,
        )
    if not Xs:
        raise InputError(f"no training examples in {paths}")
    X, y, s, kk = (np.concatenate(a) for a in (Xs, ys, ss, ks))
    if cache:
        np.savez(cache, X=X, y=y, scene=s, kind=kk, key=np.array(json.dumps(key)))
    return X, y, s, kk, frames


def twin_examples(
    n_scenes: int, seed: int = 0, cache: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Examples (segmenter + ground-truth hypotheses) of ``n_scenes`` random twin scenes.

    Scene ``k`` has the random seed ``seed * 1000 + k`` (and 2–5 objects, drawn from
    ``seed``), so different ``seed`` values give disjoint sets of scenes.

    Args:
        n_scenes: scenes to render, at most 1000.
        seed: the seed range.
        cache: ``.npz`` file to reuse / store the examples (keyed by the seed, the number
            of scenes and the feature version; the scenes themselves depend on the twin's
            code too, so drop the cache when that changes).

    Returns:
        ``(X, y)``: (S, F) float64 features and (S,) int64 labels, 1 = wrong.
    """
    from perception.features import FEATURE_NAMES, FEATURE_VERSION

    if not 0 <= n_scenes <= TWIN_RANGE_SIZE:
        raise InputError(f"twin scenes must be 0..{TWIN_RANGE_SIZE}, got {n_scenes}")
    key = {"seed": seed, "scenes": n_scenes, "features": list(FEATURE_NAMES)}
    key["version"] = FEATURE_VERSION
    if cache and Path(cache).is_file():
        with np.load(cache, allow_pickle=False) as d:
            if json.loads(str(d["key"])) == key:
                print(f"twin examples from cache {cache}", file=sys.stderr)
                return d["X"], d["y"]
    X, y = _render_twin_examples(n_scenes, seed)
    if cache:
        np.savez(cache, X=X, y=y, key=np.array(json.dumps(key)))
    return X, y


def _render_twin_examples(n_scenes: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    from perception.cloud import frame_to_cloud
    from perception.ranker import ground_truth_hypotheses, training_examples
    from perception.segment import SegmentConfig, segment_cloud
    from sim.scene import random_scene
    from sim.twin import Twin

    rng = np.random.default_rng(seed)
    cfg = SegmentConfig()
    Xs, ys = [], []
    twin: Twin | None = None
    try:
        for k in range(n_scenes):
            t = time.perf_counter()
            scene = random_scene(int(rng.integers(2, 6)), seed=seed * TWIN_RANGE_SIZE + k)
            if twin is None:
                twin = Twin(scene)
                twin.start()
            else:
                twin.reset(scene)
            twin.run_for(0.5)
            frame = twin.head.capture()
            cloud = frame_to_cloud(frame, cfg.cloud)
            if cloud.gt_labels is None or len(cloud) == 0:
                continue
            gt = np.asarray(cloud.gt_labels, dtype=np.int32)  # twin labels: 1…n objects
            hyps = [segment_cloud(cloud, cfg, rgb=frame.rgb), *ground_truth_hypotheses(cloud, gt)]
            n = 0
            seen: set[bytes] = set()
            for h in hyps:
                X, y = training_examples(h, gt, seen)
                Xs.append(X)
                ys.append(y)
                n += len(y)
            print(
                f"[twin {k + 1}/{n_scenes}] {len(scene.objects)} objects: {n} examples "
                f"({time.perf_counter() - t:.1f} s)",
                file=sys.stderr,
                flush=True,
            )
    finally:
        if twin is not None:
            twin.close()
    if not Xs:
        raise InputError("the twin scenes gave no training examples")
    return np.concatenate(Xs), np.concatenate(ys)


def split_aucs(
    X: np.ndarray,
    y: np.ndarray,
    n_splits: int = 5,
    n_train: int = 50,
    seed: int = 0,
    balanced: bool = True,
    tune: bool = True,
) -> list[dict[str, Any]]:
    """ROC AUC over random splits: ``n_train`` examples to train, the rest to test.

    Args:
        X: (S, F) features; y: (S,) labels, 1 = wrong.
        n_splits: number of random splits.
        n_train: training examples per split.
        seed: random seed of the splits.
        balanced: draw half the training examples from each class (the paper's 25 + 25);
            otherwise at random (redrawn until both classes are in train and test).
        tune: choose ``C`` and ``gamma`` by cross-validation on each training set alone.
    """
    from sklearn.metrics import roc_auc_score

    from perception.ranker import Ranker

    half = n_train // 2
    if len(y) <= n_train or len(np.unique(y)) < 2:
        raise InputError(f"need more than {n_train} examples of both classes, got {len(y)}")
    if balanced and min(int(y.sum()), int(len(y) - y.sum())) <= half:
        raise InputError(
            f"need more than {half} examples of each class, got {int(y.sum())} wrong and "
            f"{int(len(y) - y.sum())} correct"
        )
    rng = np.random.default_rng(seed)
    out: list[dict[str, Any]] = []
    while len(out) < n_splits:
        if balanced:
            tr = np.concatenate(
                [
                    rng.choice(np.flatnonzero(y == 1), half, replace=False),
                    rng.choice(np.flatnonzero(y == 0), n_train - half, replace=False),
                ]
            )
        else:
            tr = rng.permutation(len(y))[:n_train]
        te = np.setdiff1d(np.arange(len(y)), tr)
        if len(np.unique(y[tr])) < 2 or len(np.unique(y[te])) < 2:
            continue
        ranker = Ranker(tune=tune).fit(X[tr], y[tr])
        p = ranker.decision_function(X[te])
        out.append(
            {
                "auc": float(roc_auc_score(y[te], p)),
                "n_train": len(tr),
                "n_test": len(te),
                "n_wrong_test": int(y[te].sum()),
                "C": float(ranker.C),
                "gamma": ranker.gamma,
            }
        )
    return out


def _twin_cache(cache: str | None, role: str) -> str | None:
    """The twin examples' cache file beside the real ones' (``X.npz`` → ``X.twin-ROLE.npz``)."""
    if not cache:
        return None
    p = Path(cache)
    return str(p.with_name(f"{p.stem}.twin-{role}.npz"))


def frame_roles(frames: list[str]) -> dict[str, str]:
    """``{frame key: role}`` by position in ``frames``: :data:`ROLE_CYCLE` over and over."""
    return {f: ROLE_CYCLE[k % len(ROLE_CYCLE)] for k, f in enumerate(frames)}


# ----------------------------------------------------------------------------- held-out sets


def _held_out_line(name: str, fig: dict[str, Any]) -> str:
    auc = "n/a" if fig["auc"] is None else format(fig["auc"], ".3f")
    counts = sorted({b["n"] for b in fig["bins"]})
    per_bin = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
    others = ", ".join(
        f"{k} {v['ece']:.3f}" for k, v in fig["candidates"].items() if k != fig["sigmoid"]
    )
    return (
        f"held-out {name}: {fig['n']} segments ({fig['n_wrong']} wrong), ROC AUC {auc}, "
        f"ECE {fig['ece']:.3f} ({fig['sigmoid']} sigmoid"
        + (f"; other sigmoid: {others}" if others else "")
        + f"; a perfectly calibrated ranker would show {fig['ece_floor']:.3f} on as many), "
        f"{len(fig['bins'])} {fig['binning']} bins of {per_bin} segments"
    )


def used_frames(ranker: Ranker) -> tuple[set[str], set[str]]:
    """Frames (keys) and data folders a model was trained or calibrated on, from its metadata.

    Models that name only the folders they were trained on (``meta["trained_on"]``) give
    those folders: every frame in them counts as used.
    """
    keys: set[str] = set()
    for role in ("train", "calibration"):
        keys.update(ranker.meta.get(role, {}).get("frames", []))
    folders = set() if keys else {str(d) for d in ranker.meta.get("trained_on", [])}
    return keys, folders


def used_twin_ranges(ranker: Ranker) -> set[int]:
    """Twin seed ranges a model was trained or calibrated on, from its metadata."""
    out: set[int] = set()
    for role in ("train", "calibration"):
        twin = ranker.meta.get(role, {}).get("twin", {})
        if int(twin.get("scenes", 0)) > 0:
            out.add(int(twin["seed"]))
    if int(ranker.meta.get("twin_scenes", 0)) > 0:  # models that trained on range 0 only
        out.add(TWIN_SEED_RANGE["train"])
    return out


def plot_reliability(sets: dict[str, dict[str, Any]], path: Path, title: str) -> None:
    """Reliability diagram of each held-out set (a column each), every sigmoid of the model.

    Top: observed fraction of wrong segments against mean predicted ``p_wrong`` per bin, with
    the diagonal of perfect calibration; bottom: how many segments each bin holds.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = list(sets) or ["none"]
    fig = Figure(figsize=(5.2 * len(names), 7.2), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, len(names), squeeze=False, height_ratios=[3, 1], sharex="col")
    styles = {"training-cv": ("s--", "tab:orange"), "calibration-split": ("o-", "tab:blue")}
    for col, name in enumerate(names):
        ax, ax_n = axes[0][col], axes[1][col]
        if name not in sets:
            ax.text(0.5, 0.5, "no held-out set", ha="center", va="center")
            continue
        s = sets[name]
        ax.plot([0, 1], [0, 1], ":", color="grey", label="perfect calibration")
        width = 0.8 / max(len(s["candidates"]), 1) / max(s["n_bins"], 1)
        for k, (sig, cand) in enumerate(s["candidates"].items()):
            style, colour = styles.get(sig, ("^-", "tab:green"))
            bins = cand["bins"]
            mark = " (ranks with it)" if sig == s["sigmoid"] else ""
            ax.plot(
                [b["mean_predicted"] for b in bins],
                [b["observed"] for b in bins],
                style,
                color=colour,
                label=f"{sig} sigmoid{mark}: ECE {cand['ece']:.3f}",
            )
            ax_n.bar(
                [b["mean_predicted"] + (k - 0.5) * width for b in bins],
                [b["n"] for b in bins],
                width=width,
                color=colour,
                alpha=0.7,
                label=f"{sig}",
            )
        auc = "n/a" if s["auc"] is None else format(s["auc"], ".3f")
        ax.set_title(
            f"held-out {name}: {s['n']} segments ({s['n_wrong']} wrong), ROC AUC {auc}\n"
            f"{s['n_bins']} {s['binning']} bins; a perfectly calibrated ranker would "
            f"show ECE {s['ece_floor']:.3f}",
            fontsize=9,
        )
        ax.set_ylabel("observed fraction of wrong segments in the bin (0–1)")
        ax.set_xlim(-0.02, 1.02)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
        ax_n.set_xlabel("predicted probability of a wrong segment, p_wrong (0–1)")
        ax_n.set_ylabel("segments per bin (count)")
        ax_n.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


# ----------------------------------------------------------------------------- train


def _stack(parts: list[tuple[np.ndarray, np.ndarray, str]]) -> tuple[np.ndarray, ...]:
    """Stack ``(X, y, domain)`` parts into ``X``, ``y`` and the (S,) domain of each row."""
    from perception.features import FEATURE_NAMES

    parts = [p for p in parts if len(p[1])]
    if not parts:
        return np.zeros((0, len(FEATURE_NAMES))), np.zeros(0, dtype=np.int64), np.zeros(0, str)
    X = np.concatenate([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts])
    return X, y, np.concatenate([np.full(len(p[1]), p[2]) for p in parts])


def _split_real(args: argparse.Namespace) -> tuple[Examples, dict[str, list[str]]]:
    """The real examples of DATA and ``--held-out``, and the frames of each role."""
    from behaviours.commands.eval import list_scenes

    data = args.data or _default_data()
    extra = list(args.held_out or [])
    real = collect_examples(data + extra, args.source, args.cache, args.intrinsics)
    extra_keys = {frame_key(f) for f in list_scenes(extra)} if extra else set()
    roles = frame_roles([f for f in real.frames if f not in extra_keys])
    roles.update(dict.fromkeys(extra_keys, "held_out"))
    frames = {
        role: [f for f in real.frames if roles.get(f) == role]
        for role in ("train", "calibration", "held_out")
    }
    return real, frames


def _role_examples(
    real: Examples,
    frames: dict[str, list[str]],
    twin: dict[str, tuple[np.ndarray, np.ndarray] | None],
    role: str,
) -> tuple[np.ndarray, ...]:
    """``X, y, domain`` of one role: its real frames' examples and its twin scenes'."""
    t = twin[role]
    parts = [(*real.of_frames(set(frames[role])), "real"), *([(*t, "twin")] if t else [])]
    return _stack(parts)


def run_train(args: argparse.Namespace) -> int:
    """Handler of ``interseg ranker train``."""
    from perception.ranker import (
        DEFAULT_MODEL_PATH,
        MAX_ECE,
        Ranker,
        domain_weights,
        held_out_figures,
    )

    if args.replace_shipped and args.out:
        raise InputError("--replace-shipped writes the shipped model: give it or --out, not both")
    out = DEFAULT_MODEL_PATH if args.replace_shipped else Path(args.out or TRAIN_OUT)
    output_file(out, "--out")  # before the training, not after it
    real, frames = _split_real(args)
    scenes = {
        "train": args.twin,
        "calibration": args.twin_calibration,
        "held_out": args.twin_held_out,
    }
    twin = {
        role: twin_examples(n, TWIN_SEED_RANGE[role], _twin_cache(args.cache, role)) if n else None
        for role, n in scenes.items()
    }
    X, y, dom = _role_examples(real, frames, twin, "train")
    ranker = Ranker(tune=args.tune).fit(X, y, domain_weights(dom))
    Xc, yc, dc = _role_examples(real, frames, twin, "calibration")
    if len(np.unique(yc)) < 2:
        raise InputError(
            f"the calibration set ({len(yc)} segments) needs wrong and correct segments: give "
            "more frames (every fifth from the fourth calibrates) or --twin-calibration N"
        )
    ranker.calibrate(Xc, yc, domain_weights(dc))
    held: dict[str, dict[str, Any]] = {}
    Xr, yr = real.of_frames(set(frames["held_out"]))
    if len(yr):
        held["real"] = {**held_out_figures(ranker, Xr, yr), "data": {"frames": frames["held_out"]}}
    if twin["held_out"] is not None:
        seeds = {"seed": TWIN_SEED_RANGE["held_out"], "scenes": scenes["held_out"]}
        held["twin"] = {**held_out_figures(ranker, *twin["held_out"]), "data": {"twin": seeds}}
    ranker.meta = {
        "trained_on": sorted({str(Path(d).name) for d in args.data or _default_data()}),
        "source": args.source,
        "n_examples": len(y),
        "n_wrong": int(y.sum()),
        "rule": "correct = >=80% of segment on one object and >=80% of that object in it",
        "params_chosen_by": "5-fold CV" if args.tune else "defaults",
        "weights": "real and twin examples weigh the same in total (training, calibration)",
        **{
            role: {
                "frames": frames[role],
                "twin": {"seed": TWIN_SEED_RANGE[role], "scenes": int(scenes[role])},
            }
            for role in ("train", "calibration")
        },
        "calibration_examples": len(yc),
        "held_out": held,
    }
    ranker.save(out)
    print(
        f"ranker trained on {len(y)} segments ({int(y.sum())} wrong) of "
        f"{len(frames['train'])} frames + {args.twin} twin scenes → {out}\n"
        f"calibrated on {len(yc)} segments ({len(frames['calibration'])} frames + "
        f"{args.twin_calibration} twin scenes)"
    )
    for name, fig in held.items():
        print(_held_out_line(name, fig))
    print(
        f"calibration shown (held-out ECE <= {MAX_ECE} on real and twin): "
        f"{ranker.calibration_shown()}"
    )
    if args.plot:
        plot_reliability(held, Path(args.plot), f"ranker model {out.name}: held-out reliability")
        print(f"reliability diagram → {args.plot}")
    return 0


# ----------------------------------------------------------------------------- eval


def held_out_of_model(
    ranker: Ranker,
    real: Examples,
    twin_scenes: int,
    twin_seed: int | None,
    cache: str | None,
    render: Callable[[int, int, str | None], tuple[np.ndarray, np.ndarray]] = twin_examples,
) -> dict[str, dict[str, Any]]:
    """Held-out figures of a model: real frames it never used, twin scenes from a fresh range.

    Args:
        ranker: the model.
        real: labelled real examples; those of frames the model was trained or calibrated
            on (:func:`used_frames`) are left out.
        twin_scenes: twin scenes to render (0: no twin set).
        twin_seed: their seed range (None: the model's recorded held-out range, or the
            default held-out range).
        cache: twin examples' cache (see :func:`twin_examples`).
        render: ``(n_scenes, seed, cache) → (X, y)`` (the twin; tests pass a fake).

    Raises:
        InputError: a twin seed range the model was trained or calibrated on.
    """
    from perception.ranker import held_out_figures

    out: dict[str, dict[str, Any]] = {}
    keys, folders = used_frames(ranker)
    fresh = [f for f in real.frames if f not in keys and f.split("/", 1)[0] not in folders]
    Xr, yr = real.of_frames(set(fresh))
    if len(yr):
        out["real"] = {
            **held_out_figures(ranker, Xr, yr),
            "data": {"frames": fresh, "left_out": len(real.frames) - len(fresh)},
        }
    if twin_scenes:
        recorded = ranker.meta.get("held_out", {}).get("twin", {}).get("data", {}).get("twin", {})
        seed = (
            twin_seed
            if twin_seed is not None
            else int(recorded.get("seed", TWIN_SEED_RANGE["held_out"]))
        )
        if seed in used_twin_ranges(ranker):
            raise InputError(
                f"twin seed range {seed} trained or calibrated this model; pick another "
                f"(used: {sorted(used_twin_ranges(ranker))})"
            )
        Xt, yt = render(twin_scenes, seed, cache)
        out["twin"] = {
            **held_out_figures(ranker, Xt, yt),
            "data": {"twin": {"seed": seed, "scenes": twin_scenes}},
        }
    return out


def _paper_protocol(args: argparse.Namespace, X: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    """The paper's ROC AUC over random splits of DATA (``{}`` when DATA holds too few)."""
    need = args.train if args.unbalanced else args.train // 2
    if len(y) <= args.train or min(int(y.sum()), int(len(y) - y.sum())) <= need:
        print(
            f"{len(y)} segments ({int(y.sum())} wrong): too few for the paper's protocol "
            f"({args.train} to train and more to test), skipped"
        )
        return {}
    splits = split_aucs(
        X,
        y,
        n_splits=args.splits,
        n_train=args.train,
        balanced=not args.unbalanced,
        tune=args.tune,
    )
    auc = float(np.mean([sp["auc"] for sp in splits]))
    print(
        f"{len(y)} segments ({int(y.sum())} wrong); ROC AUC over {len(splits)} splits of "
        f"{args.train} training examples: {auc:.3f} "
        f"({', '.join(format(sp['auc'], '.3f') for sp in splits)})"
    )
    return {"auc": auc, "splits": splits}


def _twin_to_real(args: argparse.Namespace, X: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    """ROC AUC on DATA of rankers trained on ``--twin N`` twin scenes alone."""
    from sklearn.metrics import roc_auc_score

    from perception.ranker import Ranker, align_moments

    Xt, yt = twin_examples(args.twin, TWIN_SEED_RANGE["train"], _twin_cache(args.cache, "train"))
    raw = Ranker(tune=args.tune).fit(Xt, yt).decision_function(X)
    p = Ranker(tune=args.tune).fit(align_moments(Xt, X), yt).decision_function(X)
    out = {
        "auc": float(roc_auc_score(y, p)),
        "auc_unaligned": float(roc_auc_score(y, raw)),
        "n_train": len(yt),
        "n_wrong_train": int(yt.sum()),
        "n_test": len(y),
        "scenes": int(args.twin),
    }
    print(
        f"train on {len(yt)} twin segments ({args.twin} scenes), test on {len(y)} real: "
        f"ROC AUC {out['auc']:.3f} (features aligned to the real ones' moments; "
        f"unaligned {out['auc_unaligned']:.3f})"
    )
    return out


def run_eval(args: argparse.Namespace) -> int:
    """Handler of ``interseg ranker eval``."""
    from perception.ranker import DEFAULT_MODEL_PATH, MAX_ECE, Ranker

    real = collect_examples(args.data, args.source, args.cache, args.intrinsics)
    result: dict[str, Any] = {
        **_paper_protocol(args, real.X, real.y),
        "n_examples": len(real.y),
        "n_wrong": int(real.y.sum()),
        "source": args.source,
    }
    if args.twin:
        result["twin"] = _twin_to_real(args, real.X, real.y)
    model_path = Path(args.model) if args.model else DEFAULT_MODEL_PATH
    ranker = Ranker.load(model_path)
    held = held_out_of_model(
        ranker,
        real,
        args.held_out_twin,
        args.held_out_twin_seed,
        _twin_cache(args.cache, "held_out"),
    )
    result["held_out"] = held
    result["model"] = {"path": str(model_path), "calibration_shown": ranker.calibration_shown()}
    if "real" not in held:
        print(f"held-out real: none (every frame of DATA trained or calibrated {model_path.name})")
    for name, fig in held.items():
        print(_held_out_line(name, fig))
    print(
        f"{model_path.name}: calibration shown by its recorded figures (held-out ECE <= "
        f"{MAX_ECE} on real and twin): {result['model']['calibration_shown']}"
    )
    plot = args.plot or (
        str(Path(args.json).with_suffix(".reliability.png")) if args.json else None
    )
    if plot:
        plot_reliability(held, Path(plot), f"ranker model {model_path.name}: held-out reliability")
        result["plot"] = plot
        print(f"reliability diagram → {plot}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=1))
    return 0


def register(subparsers: Any) -> None:
    """Add ``interseg ranker train|eval``."""
    p = subparsers.add_parser("ranker", help="train or evaluate the segment-uncertainty ranker")
    sub = p.add_subparsers(dest="ranker_command", metavar="ACTION")
    sub.required = True
    t = sub.add_parser(
        "train",
        help="fit, calibrate and measure the ranker on held-out data, and save it "
        f"(default: ./{TRAIN_OUT}; --replace-shipped to replace the shipped model)",
    )
    t.add_argument(
        "data",
        nargs="*",
        metavar="DATA",
        help="labelled frames / folders, split by scene: of every 5, 3 train, 1 calibrates, "
        "1 is held out (default: $INTERSEG_DATA/mosd-learn)",
    )
    t.add_argument(
        "--out", type=path_text, metavar="FILE", help=f"model file (default: ./{TRAIN_OUT})"
    )
    t.add_argument(
        "--replace-shipped",
        action="store_true",
        help="write the model over the shipped one (perception/models/ranker.json)",
    )
    t.add_argument(
        "--held-out", nargs="+", metavar="DATA", help="more labelled frames, held out only"
    )
    t.add_argument(
        "--twin",
        type=whole(0),
        default=60,
        metavar="N",
        help="random twin scenes to train on; the twin and the real frames weigh the same in "
        "total (default: 60)",
    )
    t.add_argument(
        "--twin-calibration",
        type=whole(0),
        default=60,
        metavar="N",
        help="random twin scenes to calibrate on (default: 60)",
    )
    t.add_argument(
        "--twin-held-out",
        type=whole(0),
        default=150,
        metavar="N",
        help="random twin scenes held out to measure the calibration on (default: 150)",
    )
    t.add_argument(
        "--plot", type=path_text, metavar="FILE.png", help="write the held-out reliability diagram"
    )
    e = sub.add_parser(
        "eval",
        help="ROC AUC over random splits; a model's held-out AUC, ECE and reliability diagram",
    )
    e.add_argument("data", nargs="+", metavar="DATA", help="labelled frames / folders")
    e.add_argument(
        "--json", type=path_text, metavar="FILE", help="write {'auc': a, 'splits': [...]} here"
    )
    e.add_argument("--splits", type=whole(1), default=5, help="random splits (default: 5)")
    e.add_argument(
        "--train", type=whole(1), default=50, help="training examples per split (default: 50)"
    )
    e.add_argument(
        "--unbalanced",
        action="store_true",
        help="draw the training examples at random (default: half wrong, half correct)",
    )
    e.add_argument(
        "--twin",
        type=whole(0),
        default=0,
        metavar="N",
        help="also train on N random twin scenes and test on the real data (default: 0)",
    )
    e.add_argument(
        "--model",
        type=path_text,
        metavar="FILE",
        help="model measured on held-out data (default: the shipped one)",
    )
    e.add_argument(
        "--held-out-twin",
        type=whole(0),
        default=150,
        metavar="N",
        help="twin scenes the model never saw to measure it on; 0: none (default: 150)",
    )
    e.add_argument(
        "--held-out-twin-seed",
        type=seed,
        metavar="RANGE",
        help="their seed range (default: the model's recorded held-out range)",
    )
    e.add_argument(
        "--plot",
        type=path_text,
        metavar="FILE.png",
        help="reliability diagram of the held-out sets (default: beside --json, when given)",
    )
    for q in (t, e):
        q.add_argument(
            "--source",
            choices=SOURCES,
            default="both",
            help="segments to learn from: the segmenter's, ground-truth hypotheses, or both "
            "(default: both)",
        )
        q.add_argument(
            "--cache", type=path_text, metavar="FILE.npz", help="reuse / store computed examples"
        )
        q.add_argument(
            "--intrinsics",
            type=intrinsics_text,
            metavar="FX,FY,CX,CY",
            help="for RGB-D frames without intrinsics.json (OCID: 615,615,320,240)",
        )
        q.add_argument(
            "--no-tune",
            dest="tune",
            action="store_false",
            help="keep the default C and gamma (default: chosen by cross-validation on the "
            "training examples)",
        )
    t.set_defaults(func=run_train)
    e.set_defaults(func=run_eval)
