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
``--held-out`` are held out too (``--calibration out-of-fold``: the calibration frames train
too, and the map is fitted on the SVM's leave-category-out decision values). Twin scenes are
drawn from three disjoint seed ranges, one each for training (``--twin N``), calibration
(``--twin-calibration N``) and held-out (``--twin-held-out N``), or from three blocks of one
range (``--twin-range R``, :func:`twin_block`). Real and twin examples weigh the same in total,
in training and in calibration (:func:`perception.ranker_examples.domain_weights`). The model's
metadata records the frames and seeds of each role, and the ROC AUC and expected calibration
error (10 equal-count bins, :mod:`perception.calibration`) on the held-out real and twin
examples, before and after calibration: what
:meth:`~perception.ranker.Ranker.calibration_shown` reads.

``ranker eval`` (:mod:`behaviours.commands.ranker.evaluate`) measures rankers: the paper's
protocol, leave-category-out, and a model's held-out AUC, ECE and reliability diagram.

This module holds the training side: the examples (:class:`Examples`,
:func:`collect_examples`, :func:`twin_examples`), the split of frames and twin seeds into
roles (:func:`frame_roles`, :data:`TWIN_SEED_RANGE`), what a model was trained on
(:func:`used_frames`, :func:`used_twin_ranges`), ``ranker train`` (:func:`run_train`) and the
subcommand's arguments (:func:`register`).

Over 500 lines because the examples both sub-commands share live here — which frames and twin
scenes each role (train, held out) uses and their caches — so that training and evaluation
cannot drift apart on what is held out; the measurements are in ``evaluate``, the parsers in
``args``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from behaviours.commands._common import output_file
from bus.errors import InputError

__all__ = [
    "ROLE_CYCLE",
    "SOURCES",
    "TRAIN_OUT",
    "TWIN_RANGE_SIZE",
    "TWIN_ROLE_FIRST",
    "TWIN_SEED_RANGE",
    "Examples",
    "Settings",
    "collect_examples",
    "frame_key",
    "frame_roles",
    "register",
    "render_twin_examples",
    "run_train",
    "twin_block",
    "twin_cache",
    "twin_examples",
    "used_frames",
    "used_twin_ranges",
    "used_twin_seeds",
]

#: Where ``ranker train`` writes its model unless told (the shipped one is replaced only with
#: ``--replace-shipped``).
TRAIN_OUT = "ranker.json"

if TYPE_CHECKING:
    from perception.ranker import Ranker
    from perception.segment import SegmentConfig
    from sim.twin_config import TwinConfig

SOURCES = ("segmenter", "gt", "both")
#: Roles of the frames of DATA in ``ranker train``, by position modulo the cycle's length.
ROLE_CYCLE = ("train", "train", "train", "calibration", "held_out")
#: Seed range of each role's twin scenes (scene k of a range has seed ``range · 1000 + k``).
TWIN_SEED_RANGE = {"train": 0, "calibration": 1, "held_out": 2}
#: Twin scenes one seed range holds.
TWIN_RANGE_SIZE = 1000
#: With ``--twin-range R`` every role's scenes come from range R, from these scenes of it on
#: (a third of the range each, so the roles never share a scene).
TWIN_ROLE_FIRST = {"train": 0, "calibration": 333, "held_out": 666}


def twin_block(twin_range: int | None, role: str) -> tuple[int, int]:
    """``(seed range, first scene)`` of a role's twin scenes: range :data:`TWIN_SEED_RANGE`
    of the role from its scene 0, or with ``twin_range`` that range from
    :data:`TWIN_ROLE_FIRST` of the role."""
    if twin_range is None:
        return TWIN_SEED_RANGE[role], 0
    return int(twin_range), TWIN_ROLE_FIRST[role]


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


@dataclass(frozen=True)
class Settings:
    """How the examples are made: the segmentation and the twin of the configuration file
    (``--config``: ``perception.segment``, ``sim``); ``None``: their defaults.

    Attributes:
        segment: the segmenter (and the cloud it builds) the examples come from.
        sim: the twin that renders the twin scenes.
    """

    segment: SegmentConfig | None = None
    sim: TwinConfig | None = None

    @classmethod
    def of(cls, args: argparse.Namespace) -> Settings:
        """The settings of ``--config`` (checked: a bad file names the file and the field)."""
        if getattr(args, "config", None) is None:
            return cls()
        from behaviours.config import load_config

        app = load_config(args.config)
        return cls(app.perception.segment, app.sim)

    def cache_key(self) -> dict[str, str]:
        """What a cache of examples must have been made with beyond the defaults (an
        empty key for the defaults, so caches made before the settings existed still fit)."""
        from perception.segment import SegmentConfig
        from sim.twin_config import TwinConfig

        key = {}
        if self.segment is not None and self.segment != SegmentConfig():
            key["segment"] = repr(self.segment)
        if self.sim is not None and self.sim != TwinConfig():
            key["sim"] = repr(self.sim)
        return key

    def render(
        self,
        n_scenes: int,
        seed: int = 0,
        cache: str | None = None,
        purpose: str = "",
        first: int = 0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:func:`twin_examples` with these settings."""
        return twin_examples(n_scenes, seed, cache, purpose, self, first)


def collect_examples(
    paths: list[str],
    source: str,
    cache: str | None = None,
    intrinsics: str | None = None,
    settings: Settings | None = None,
) -> Examples:
    """Features and labels of every training segment of the given frames.

    The cache (``.npz``) always holds both kinds of examples and is filtered by ``source``.

    Args:
        paths: frames and folders of frames.
        source: ``segmenter``, ``gt`` or ``both`` (see the module docstring).
        cache: ``.npz`` file to reuse / store the examples.
        intrinsics: ``"fx,fy,cx,cy"`` for RGB-D frames without ``intrinsics.json``
            (``.pcd`` frames always use their own).
        settings: the segmentation of the examples (``None``: the defaults).
    """
    X, y, s, kind, frames = _all_examples(paths, cache, intrinsics, settings or Settings())
    keep = np.ones(len(y), dtype=bool)
    if source == "segmenter":
        keep = kind == 0
    elif source == "gt":
        keep = kind == 1
    if not keep.any():
        raise InputError(f"no {source} training examples in {paths}")
    return Examples(X[keep], y[keep], s[keep], [frame_key(f) for f in frames])


def _all_examples(
    paths: list[str], cache: str | None, intrinsics: str | None, settings: Settings
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    from behaviours.commands.eval import list_scenes, load_scene, object_ids
    from perception.cloud import frame_to_cloud
    from perception.features import FEATURE_NAMES, FEATURE_VERSION
    from perception.ranker_examples import ground_truth_hypotheses, training_examples
    from perception.segment import SegmentConfig, segment_cloud

    frames = list_scenes(paths)
    key = {
        "frames": frames,
        "features": list(FEATURE_NAMES),
        "version": FEATURE_VERSION,
        "intrinsics": intrinsics,
        **settings.cache_key(),
    }
    if cache and Path(cache).is_file():
        with np.load(cache, allow_pickle=False) as d:
            if json.loads(str(d["key"])) == key:
                print(f"examples from cache {cache}", file=sys.stderr)
                return d["X"], d["y"], d["scene"], d["kind"], frames
    Xs, ys, ss, ks = [], [], [], []
    cfg = settings.segment or SegmentConfig()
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
    n_scenes: int,
    seed: int = 0,
    cache: str | None = None,
    purpose: str = "",
    settings: Settings | None = None,
    first: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Examples (segmenter + ground-truth hypotheses) of ``n_scenes`` random twin scenes.

    Scene ``k`` has the random seed ``seed * 1000 + first + k`` (and 2–5 objects, drawn from
    ``seed`` and ``first``), so different ``seed`` values, or blocks of one range that do not
    overlap, give disjoint sets of scenes. Before rendering,
    one line on stderr says how many scenes, what for (``purpose``) and where they are kept.

    Args:
        n_scenes: scenes to render, at most 1000.
        seed: the seed range.
        cache: ``.npz`` file to reuse / store the examples, keyed by the seed, the number of
            scenes, the features and a digest of the twin's and perception's code
            (:func:`code_digest`), so a changed twin renders them again.
        purpose: what the scenes are for, as the line says it.
        settings: the segmentation and the twin (``None``: the defaults); a cache made
            with other settings is rendered again.
        first: the range's first scene (``first + n_scenes`` at most 1000).

    Returns:
        ``(X, y)``: (S, F) float64 features and (S,) int64 labels, 1 = wrong.
    """
    from perception.features import FEATURE_NAMES, FEATURE_VERSION

    if not 0 <= n_scenes <= TWIN_RANGE_SIZE - first or first < 0:
        raise InputError(
            f"twin scenes must be 0..{TWIN_RANGE_SIZE - first} from scene {first} of a range, "
            f"got {n_scenes}"
        )
    settings = settings or Settings()
    key: dict[str, Any] = {"seed": seed, "scenes": n_scenes, "features": list(FEATURE_NAMES)}
    if first:  # caches of a whole range's first scenes keep their key
        key["first"] = first
    key["version"] = FEATURE_VERSION
    key["code"] = code_digest()
    key.update(settings.cache_key())
    if cache and Path(cache).is_file():
        try:
            with np.load(cache, allow_pickle=False) as d:
                if json.loads(str(d["key"])) == key:
                    print(f"twin examples from cache {cache}", file=sys.stderr)
                    return d["X"], d["y"]
        except (OSError, ValueError, KeyError):
            print(f"{cache}: not a cache of twin examples, rendering again", file=sys.stderr)
    print(
        f"rendering {n_scenes} twin scenes (seed range {seed}"
        + (f", from its scene {first})" if first else ")")
        + (f" for {purpose}" if purpose else "")
        + (f"; kept in {cache} for the next run" if cache else ""),
        file=sys.stderr,
        flush=True,
    )
    X, y = render_twin_examples(n_scenes, seed, settings, first)
    if cache:
        try:
            Path(cache).parent.mkdir(parents=True, exist_ok=True)
            np.savez(cache, X=X, y=y, key=np.array(json.dumps(key)))
        except OSError as exc:
            print(f"{cache}: could not keep the twin examples ({exc})", file=sys.stderr)
    return X, y


def code_digest() -> str:
    """A digest of the source of ``sim`` and ``perception``: what renders and segments the
    twin scenes (a cache of their examples is stale when it changes)."""
    import hashlib

    root = Path(__file__).resolve().parents[3]
    h = hashlib.sha256()
    for pkg in ("sim", "perception"):
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def render_twin_examples(
    n_scenes: int, seed: int, settings: Settings | None = None, first: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Render ``n_scenes`` random twin scenes of the seed range ``seed`` and return their
    examples ``(X, y)`` as :func:`twin_examples` does, without its cache."""
    settings = settings or Settings()
    from perception.cloud import frame_to_cloud
    from perception.ranker_examples import ground_truth_hypotheses, training_examples
    from perception.segment import SegmentConfig, segment_cloud
    from sim.random_scenes import random_scene
    from sim.twin import Twin

    rng = np.random.default_rng(seed if not first else (seed, first))
    cfg = settings.segment or SegmentConfig()
    Xs, ys = [], []
    twin: Twin | None = None
    try:
        for k in range(n_scenes):
            t = time.perf_counter()
            scene = random_scene(int(rng.integers(2, 6)), seed=seed * TWIN_RANGE_SIZE + first + k)
            if twin is None:
                twin = Twin(scene, config=settings.sim)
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


def twin_cache(cache: str | None, role: str) -> str:
    """The twin examples' cache file beside the real ones' (``X.npz`` → ``X.twin-ROLE.npz``);
    without ``--cache``, ``twin-ROLE.npz`` in the user's cache folder
    (``$XDG_CACHE_HOME/interseg``, else ``~/.cache/interseg``): rendering the twin scenes
    takes minutes, reading them back a second."""
    if not cache:
        import os

        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        return str(Path(base) / "interseg" / f"twin-{role}.npz")
    p = Path(cache)
    return str(p.with_name(f"{p.stem}.twin-{role}.npz"))


def frame_roles(frames: list[str]) -> dict[str, str]:
    """``{frame key: role}`` by position in ``frames``: :data:`ROLE_CYCLE` over and over."""
    return {f: ROLE_CYCLE[k % len(ROLE_CYCLE)] for k, f in enumerate(frames)}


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


def used_twin_seeds(ranker: Ranker) -> list[tuple[int, int]]:
    """Twin scene seeds a model was trained or calibrated on, from its metadata: ``[lo, hi)``
    intervals (a role's ``seed · 1000 + first`` and its scenes)."""
    out: list[tuple[int, int]] = []
    for role in ("train", "calibration"):
        twin = ranker.meta.get(role, {}).get("twin", {})
        if int(twin.get("scenes", 0)) > 0:
            lo = int(twin["seed"]) * TWIN_RANGE_SIZE + int(twin.get("first", 0))
            out.append((lo, lo + int(twin["scenes"])))
    if int(ranker.meta.get("twin_scenes", 0)) > 0:  # models that trained on range 0 only
        lo = TWIN_SEED_RANGE["train"] * TWIN_RANGE_SIZE
        out.append((lo, lo + TWIN_RANGE_SIZE))
    return out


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
    real = collect_examples(
        data + extra, args.source, args.cache, args.intrinsics, Settings.of(args)
    )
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


def _out_of_fold_ranker(
    args: argparse.Namespace,
    real: Examples,
    frames: dict[str, list[str]],
    twin: dict[str, tuple[np.ndarray, np.ndarray] | None],
) -> tuple[Ranker, np.ndarray]:
    """``--calibration out-of-fold``: a ranker fitted on the training and calibration roles
    together (real and twin weighing the same), its map fitted on its own out-of-fold
    decision values with each scene category of the real frames and the twin left out in
    turn, sigmoid or isotonic by the ECE on the left-out groups
    (:meth:`perception.ranker.Ranker.calibrate_out_of_fold`): the map sees how the scores
    degrade on a kind of scene the SVM never saw. Returns the ranker and its labels."""
    from perception.categories import scene_category
    from perception.ranker import OUT_OF_FOLD, Ranker, RankerModelError
    from perception.ranker_examples import domain_weights

    parts, groups = [], []
    for role in ("train", "calibration"):
        keys = set(frames[role])
        m = np.isin(real.scene, [k for k, f in enumerate(real.frames) if f in keys])
        parts.append((real.X[m], real.y[m], "real"))
        groups.append(np.array([scene_category(real.frames[k]) for k in real.scene[m]], str))
        t = twin[role]
        if t is not None:
            parts.append((t[0], t[1], "twin"))
            groups.append(np.full(len(t[1]), "twin"))
    X, y, dom = _stack(parts)
    g = np.concatenate([a for a in groups if len(a)]) if len(y) else np.zeros(0, str)
    try:
        ranker = Ranker(tune=args.tune).fit(X, y, domain_weights(dom))
        return ranker.calibrate_out_of_fold(g), y
    except RankerModelError as exc:
        raise InputError(f"--calibration {OUT_OF_FOLD}: {exc}") from exc


def _model_meta(
    args: argparse.Namespace,
    n: int,
    n_wrong: int,
    n_calibration: int,
    frames: dict[str, list[str]],
    blocks: dict[str, tuple[int, int]],
    scenes: dict[str, int],
    held: dict[str, dict[str, Any]],
) -> dict[str, Any]:
    """What ``ranker train`` records in the model: data, rule, roles and held-out figures."""
    return {
        "trained_on": sorted({str(Path(d).name) for d in args.data or _default_data()}),
        "source": args.source,
        "n_examples": n,
        "n_wrong": n_wrong,
        "rule": "correct = >=80% of segment on one object and >=80% of that object in it",
        "params_chosen_by": "5-fold CV" if args.tune else "defaults",
        "weights": "real and twin examples weigh the same in total (training, calibration)",
        **{
            role: {
                "frames": frames[role],
                "twin": {
                    "seed": blocks[role][0],
                    "first": blocks[role][1],
                    "scenes": int(scenes[role]),
                },
            }
            for role in ("train", "calibration")
        },
        "calibration_examples": n_calibration,
        "calibration_fit": args.calibration,
        "held_out": held,
    }


def _print_trained(
    args: argparse.Namespace,
    ranker: Ranker,
    out: Path,
    n: int,
    n_wrong: int,
    n_calibration: int,
    frames: dict[str, list[str]],
) -> None:
    """``ranker train``'s summary: what it trained on and how the map was calibrated."""
    from perception.ranker import OUT_OF_FOLD, map_name

    if args.calibration == OUT_OF_FOLD and ranker.calibration is not None:
        choice = ", ".join(f"{k} {v:.3f}" for k, v in ranker.calibration_choice.items())
        print(
            f"ranker trained on {n} segments ({n_wrong} wrong) of "
            f"{len(frames['train']) + len(frames['calibration'])} frames + "
            f"{args.twin + args.twin_calibration} twin scenes → {out}\n"
            f"calibrated out of fold, each scene category and the twin left out in turn: "
            f"{map_name(OUT_OF_FOLD, ranker.calibration)} (left-out ECE {choice})"
        )
    else:
        print(
            f"ranker trained on {n} segments ({n_wrong} wrong) of "
            f"{len(frames['train'])} frames + {args.twin} twin scenes → {out}\n"
            f"calibrated on {n_calibration} segments ({len(frames['calibration'])} frames + "
            f"{args.twin_calibration} twin scenes)"
        )


def run_train(args: argparse.Namespace) -> int:
    """Handler of ``interseg ranker train``."""
    from perception.ranker import (
        DEFAULT_MODEL_PATH,
        MAX_ECE,
        OUT_OF_FOLD,
        Ranker,
        held_out_figures,
    )
    from perception.ranker_examples import domain_weights

    if args.replace_shipped and args.out:
        raise InputError("--replace-shipped writes the shipped model: give it or --out, not both")
    out = DEFAULT_MODEL_PATH if args.replace_shipped else Path(args.out or TRAIN_OUT)
    output_file(out, "--out")  # before the training, not after it
    settings = Settings.of(args)
    real, frames = _split_real(args)
    scenes = {
        "train": args.twin,
        "calibration": args.twin_calibration,
        "held_out": args.twin_held_out,
    }
    blocks = {role: twin_block(args.twin_range, role) for role in scenes}
    twin = {
        role: settings.render(
            n, blocks[role][0], twin_cache(args.cache, role), role, blocks[role][1]
        )
        if n
        else None
        for role, n in scenes.items()
    }
    X, y, dom = _role_examples(real, frames, twin, "train")
    Xc, yc, dc = _role_examples(real, frames, twin, "calibration")
    if args.calibration == OUT_OF_FOLD:
        ranker, y = _out_of_fold_ranker(args, real, frames, twin)
    else:
        ranker = Ranker(tune=args.tune).fit(X, y, domain_weights(dom))
        if len(np.unique(yc)) < 2:
            raise InputError(
                f"the calibration set ({len(yc)} segments) needs wrong and correct segments: "
                "give more frames (every fifth from the fourth calibrates) or "
                "--twin-calibration N"
            )
        ranker.calibrate(Xc, yc, domain_weights(dc))
    held: dict[str, dict[str, Any]] = {}
    Xr, yr = real.of_frames(set(frames["held_out"]))
    if len(yr):
        held["real"] = {**held_out_figures(ranker, Xr, yr), "data": {"frames": frames["held_out"]}}
    if twin["held_out"] is not None:
        seeds = {
            "seed": blocks["held_out"][0],
            "first": blocks["held_out"][1],
            "scenes": scenes["held_out"],
        }
        held["twin"] = {**held_out_figures(ranker, *twin["held_out"]), "data": {"twin": seeds}}
    ranker.meta = _model_meta(args, len(y), int(y.sum()), len(yc), frames, blocks, scenes, held)
    ranker.save(out)
    _print_trained(args, ranker, out, len(y), int(y.sum()), len(yc), frames)
    from behaviours.commands.ranker.evaluate import held_out_line, plot_reliability

    for name, fig in held.items():
        print(held_out_line(name, fig))
    print(
        f"calibration shown (held-out ECE <= {MAX_ECE} on real and twin): "
        f"{ranker.calibration_shown()}"
    )
    if args.plot:
        plot_reliability(held, Path(args.plot), f"ranker model {out.name}: held-out reliability")
        print(f"reliability diagram → {args.plot}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``interseg ranker train|eval``."""
    from behaviours.commands.ranker.args import add_parsers
    from behaviours.commands.ranker.evaluate import run_eval

    p = subparsers.add_parser("ranker", help="train or evaluate the segment-uncertainty ranker")
    sub = p.add_subparsers(dest="ranker_command", metavar="ACTION")
    sub.required = True
    t, e = add_parsers(sub)
    t.set_defaults(func=run_train)
    e.set_defaults(func=run_eval)
