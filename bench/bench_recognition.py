"""Benchmark of object recognition from the learned RFCH descriptor (paper §V-D, Table I).

In the pybullet twin, for every object of random scenes (``sim.random_scenes.random_scene``,
the head camera opposite the arm and the images halved, as ``interseg eval push`` does), a
descriptor is learned from a mask of the object and the object is looked for in four new frames:

- similar view: the object moved to a free spot 8–20 cm away and turned by up to ±20°
  (about what three pushes do);
- different view: the object turned 90° in place;
- occluded: a grey cube between the camera and the object (as the eval places it);
- without: the scene without the object; anything found is a false positive.

A recognition counts when more than half of the learned points that the found motion puts on
the surface the camera saw land on the object's ground-truth pixels (as the eval scores it).
Besides the rates it prints how often one of the candidate windows recognition confirms by ICP
lies on the object (most of the window's seed pixels on it or an identical copy): the rest
are misses ICP cannot repair.
Masks:

- ``gt``: the ground-truth mask in the first frame (isolates recognition itself);
- ``tracked``: the push tracker's segmentation after two pushes, exactly as the eval learns
  it (``--mask tracked`` or ``both``; much slower, it pushes).

Both models are tested on the same frames, so the difference is due to the mask (but the
tracked model was learned after two pushes, where the object has moved and turned, so its
"similar view" is less similar than the eval's frame after the third push).

The test scenes pin every object's colour (:func:`pin_colours`): the twin colours untextured
models by their index, so removing an object would otherwise recolour the others. A match on
an identical copy (same model, colour and scale) counts as recognised; the scene without the
object also leaves its identical copies out.

With ``--dset KEY=VALUE`` every model is tested a second time, on the same frames, with that
descriptor parameter overridden (printed as ``gt+dset``): the twin does not render a scene
identically from run to run on a loaded machine (seeds 0-9, ground-truth masks, two runs an
hour apart: occluded 0.950 and 0.825), so only such a paired run compares two settings.

Run: ``.venv/bin/python bench/bench_recognition.py --seeds 0-5 [--mask gt|tracked|both]
[--dset KEY=VALUE]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import dataclasses
import json
import logging
import math
import time
from typing import Any

import numpy as np
from bench_push_offline import configure_descriptor  # type: ignore[import-not-found]

from behaviours.commands.eval_push import (
    Episode,
    EvalPushConfig,
    PushSetup,
    landed_on,
    pin_colours,
    same_look,
    start_on_object,
    table_one_scenes,
)
from behaviours.config import AppConfig
from bus.errors import InputError
from bus.messages import RgbdFrame
from manipulation.retry import PushMemory
from perception.push.cloud import fit_support_plane, organise
from perception.push.descriptor import (
    Candidate,
    DescriptorConfig,
    ObjectModel,
    Recognition,
    candidate_windows,
    learn,
    recognise,
)

CONDITIONS = ("similar_view", "different_view", "occluded", "false_positive")


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out += list(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    return out


def _radius(spec: Any) -> float:
    from sim.models import model_half_extents_xy
    from sim.scene import resolve_model

    hx, hy = model_half_extents_xy(resolve_model(spec.urdf, "", None), spec.scale)
    return float(math.hypot(hx, hy))


def _moved_scene(scene: Any, i_obj: int, rng: np.random.Generator) -> Any | None:
    """The scene with object ``i_obj`` at a free spot 8–20 cm away, turned by ≤ 20°."""
    from sim.scene import VISIBLE_REGION_XY_M

    objs = list(scene.objects)
    me = objs[i_obj]
    r_me = _radius(me)
    others = [(np.array(o.position), _radius(o)) for j, o in enumerate(objs) if j != i_obj]
    x0, x1, y0, y1 = VISIBLE_REGION_XY_M
    p0 = np.array(me.position)
    for _ in range(300):
        ang = float(rng.uniform(-np.pi, np.pi))
        d = float(rng.uniform(0.08, 0.20))
        p = p0 + d * np.array([math.cos(ang), math.sin(ang)])
        if not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1):
            continue
        if all(np.linalg.norm(p - q) > r_me + r + 0.01 for q, r in others):
            moved = dataclasses.replace(
                me,
                position=(float(p[0]), float(p[1])),
                yaw_deg=me.yaw_deg + float(rng.uniform(-20.0, 20.0)),
            )
            return dataclasses.replace(
                scene, objects=tuple([*objs[:i_obj], moved, *objs[i_obj + 1 :]])
            )
    return None


def _test_scenes(scene: Any, i_obj: int, rng: np.random.Generator) -> dict[str, Any]:
    """The four test scenes of Table I: the eval's three and a moved copy (similar view; the
    eval's own similar view puts the object back where it was learned, which for a model
    learned from the first frame is that frame)."""
    out: dict[str, Any] = {}
    moved = _moved_scene(scene, i_obj, rng)
    if moved is not None:
        out["similar_view"] = moved
    rest = {k: v for k, v in table_one_scenes(scene, i_obj).items() if k != "similar_view"}
    return {**out, **rest}


def _landed_on(model: ObjectModel, rec: Recognition, frame: RgbdFrame) -> int:
    """Ground-truth label under most of the moved learned points in sight (0: table, -1:
    none), as the eval scores it (:func:`~behaviours.commands.eval_push.landed_on`)."""
    assert frame.labels is not None
    tol = DescriptorConfig().depth_tolerance_m
    return landed_on(model, rec.T, organise(frame), frame.labels, tol)


def _on_object(cand: Candidate, frame: RgbdFrame, labels: set[int]) -> bool:
    """Whether most of a candidate's seed pixels lie on one of the objects ``labels``."""
    assert frame.labels is not None
    if not len(cand.pixels):
        return False
    vals, counts = np.unique(frame.labels.reshape(-1)[cand.pixels], return_counts=True)
    return bool(counts.max() > 0.5 * len(cand.pixels) and int(vals[np.argmax(counts)]) in labels)


#: A tracked mask with more than this share of its pixels off the object counts as bad.
BAD_MASK_FP = 0.2


def _tracked_model(
    ep: Episode, scene: Any, label: int
) -> tuple[ObjectModel | None, str, float | None]:
    """Learn as the eval does: push the hypothesis most on the object twice, then learn.

    Returns the model (None when there is no segmentation), a note and the mask's
    false-positive share (None without a mask)."""
    frame = ep.reset(scene)
    session = start_on_object(frame, label, ep.setup.tracking)
    if session.target is None:
        return None, "no hypothesis", None
    ep.memory = PushMemory()
    before = frame
    for k in range(2):
        pts = session.target_points
        assert pts is not None
        status = ep.push(pts, before, k)
        after = ep.capture()
        a = session.after_push(after, ep.push_vector, status.startswith("pushed")).analysis
        before = after
    if a.segment_mask is None or not a.segment_mask.any():
        return None, "no segmentation", None
    assert after.labels is not None
    seg = a.segment_mask.reshape(-1)
    gt = after.labels.reshape(-1) == label
    ratio = (seg & gt).sum() / max(1, gt.sum())
    fp = (seg & ~gt).sum() / max(1, seg.sum())
    note = f"mask ratio {ratio:.2f} fp {fp:.2f}"
    try:
        return learn(organise(after), a.segment_mask), note, float(fp)
    except InputError as exc:
        return None, str(exc), float(fp)


@dataclasses.dataclass
class Tally:
    """Outcomes per mask name and condition, recognition times (s), whether a candidate window
    lay on the object (per mask name), and one record per trial and condition."""

    names: list[str]
    res: dict[str, dict[str, list[bool]]] = dataclasses.field(default_factory=dict)
    times: list[float] = dataclasses.field(default_factory=list)
    recall: dict[str, list[bool]] = dataclasses.field(default_factory=dict)
    cases: list[dict[str, Any]] = dataclasses.field(default_factory=list)

    def __post_init__(self) -> None:
        self.res = {m: {c: [] for c in CONDITIONS} for m in self.names}
        self.recall = {m: [] for m in self.names}


def run(args: argparse.Namespace) -> dict[str, Any]:
    from sim.random_scenes import random_scene
    from sim.twin import Twin

    masks = ["gt", "tracked"] if args.mask == "both" else [args.mask]
    # with --dset every model is also tested with the overridden parameters, on the same frames
    configs: dict[str, DescriptorConfig | None] = {m: None for m in masks}
    if args.dset:
        configs.update({f"{m}+dset": configure_descriptor(args.dset) for m in masks})
    tally = Tally(list(configs))
    scenes = [random_scene(args.objects, s) for s in _seeds(args.seeds)]
    ep_args = EvalPushConfig(scene_camera=False, full_res=False, fixed_height=False, pushes=3)
    with Twin(scenes[0]) as twin:
        setup = PushSetup.of(AppConfig(), ep_args, float(twin.config.table_top_z_m))
        setup = dataclasses.replace(
            setup, tracking=dataclasses.replace(setup.tracking, learn=False)
        )
        ep = Episode(twin, ep_args, setup)
        for scene in scenes:
            for i_obj in range(len(scene.objects)):
                label = i_obj + 1
                frame = ep.reset(scene)
                scene = pin_colours(twin, scene)  # the same scene, colours pinned
                assert frame.labels is not None
                if (frame.labels == label).sum() < 50:
                    continue
                trial = _learn_models(ep, scene, frame, label, masks, configs)
                rng = np.random.default_rng(1000 * scene.seed + i_obj)
                for cond, sc in _test_scenes(scene, i_obj, rng).items():
                    f = ep.reset(sc)
                    cloud = organise(f)
                    plane = fit_support_plane(cloud)
                    for m, model in trial.models.items():
                        look = Look(cond, sc, f, cloud, plane)
                        _look_for(tally, trial, m, model, look, configs[m], args.verbose)
    return _summary(tally, masks, args.json)


@dataclasses.dataclass
class Trial:
    """One object of one scene: its learned models and notes by mask name, and the share of
    the tracked mask off the object (``None``: no tracked model)."""

    scene: Any
    i_obj: int
    models: dict[str, ObjectModel | None]
    notes: dict[str, str]
    mask_fp: float | None


def _learn_models(
    ep: Episode,
    scene: Any,
    frame: RgbdFrame,
    label: int,
    masks: list[str],
    configs: dict[str, DescriptorConfig | None],
) -> Trial:
    """The object's models from each mask (the ``+dset`` names share their mask's model)."""
    models: dict[str, ObjectModel | None] = {}
    notes: dict[str, str] = {}
    assert frame.labels is not None
    if "gt" in masks:
        models["gt"] = learn(organise(frame), frame.labels == label)
    mask_fp: float | None = None
    if "tracked" in masks:
        models["tracked"], notes["tracked"], mask_fp = _tracked_model(ep, scene, label)
    for m in masks:
        if f"{m}+dset" in configs:
            models[f"{m}+dset"], notes[f"{m}+dset"] = models[m], notes.get(m, "")
    return Trial(scene, label - 1, models, notes, mask_fp)


@dataclasses.dataclass(frozen=True)
class Look:
    """One test frame: its condition, scene, frame, cloud and support plane."""

    cond: str
    sc: Any
    f: RgbdFrame
    cloud: Any
    plane: Any


def _look_for(
    tally: Tally,
    trial: Trial,
    m: str,
    model: ObjectModel | None,
    look: Look,
    config: DescriptorConfig | None,
    verbose: bool,
) -> None:
    """Look for the model of mask ``m`` in a test frame; the outcome into ``tally`` (no
    model: a miss where the object is in view)."""
    scene, i_obj, label = trial.scene, trial.i_obj, trial.i_obj + 1
    cond, sc, f, cloud, plane = look.cond, look.sc, look.f, look.cloud, look.plane
    if model is None:
        if cond != "false_positive":
            tally.res[m][cond].append(False)
            tally.cases.append(
                {
                    "seed": scene.seed,
                    "object": label,
                    "mask": m,
                    "condition": cond,
                    "ok": False,
                    "mask_fp": trial.mask_fp,
                    "note": trial.notes.get(m, ""),
                }
            )
        return
    t0 = time.perf_counter()
    rec = recognise(model, cloud, plane, config)
    tally.times.append(time.perf_counter() - t0)
    landed = _landed_on(model, rec, f) if rec.found else -1
    on = "-" if landed < 1 else sc.objects[landed - 1].urdf
    if cond == "false_positive":
        ok = rec.found
    else:
        ok = landed >= 1 and same_look(sc.objects[landed - 1], scene.objects[i_obj])
    tally.res[m][cond].append(ok)
    good_window: bool | None = None
    if cond != "false_positive":
        copies = {j + 1 for j, o in enumerate(sc.objects) if same_look(o, scene.objects[i_obj])}
        good_window = any(
            _on_object(c, f, copies) for c in candidate_windows(model, cloud, plane, config)
        )
        tally.recall[m].append(good_window)
    tally.cases.append(
        {
            "seed": scene.seed,
            "object": label,
            "urdf": scene.objects[i_obj].urdf,
            "mask": m,
            "condition": cond,
            "ok": ok,
            "found": rec.found,
            "distance_m": rec.distance_m,
            "intersection": rec.intersection,
            "landed_on": on,
            "good_window": good_window,
            "check": None if rec.check is None else dataclasses.asdict(rec.check),
            "mask_fp": trial.mask_fp if m.startswith("tracked") else 0.0,
            "note": trial.notes.get(m, ""),
        }
    )
    if verbose:
        print(
            f"seed {scene.seed} obj {label} {scene.objects[i_obj].urdf:35s} "
            f"{m:7s} {cond:15s} ok={ok!s:5s} found={rec.found!s:5s} "
            f"d={rec.distance_m:.4f} inter={rec.intersection:.2f} on={on} "
            f"{getattr(rec, 'check', '')} "
            f"{trial.notes.get(m, '')}",
            flush=True,
        )


def _summary(tally: Tally, masks: list[str], json_path: Path | None) -> dict[str, Any]:
    """Print the rates, the tracked mask's failures, the window recall and the times; write
    ``json_path`` (with every case) when given; return the rates and the median time."""
    res, cases, times = tally.res, tally.cases, tally.times
    summary: dict[str, Any] = {
        m: {c: float(np.mean(v)) if v else 0.0 for c, v in r.items()} for m, r in res.items()
    }
    for m, r in res.items():
        print(
            f"{m:7s}: "
            + ", ".join(f"{c} {np.mean(v) if v else 0.0:.3f} (n={len(v)})" for c, v in r.items())
        )
    if "tracked" in masks:
        # why tracked-mask trials failed: no model, a mask mostly off the object, recognition
        for c in CONDITIONS:
            failed = [
                x
                for x in cases
                if x["mask"] == "tracked"
                and x["condition"] == c
                and x["ok"] == (c == CONDITIONS[3])
            ]
            none = sum(x["mask_fp"] is None for x in failed)
            bad = sum(x["mask_fp"] is not None and x["mask_fp"] > BAD_MASK_FP for x in failed)
            print(
                f"tracked {c} failures: {len(failed)} (no model {none}, "
                f"mask > {BAD_MASK_FP:.0%} off the object {bad}, "
                f"recognition {len(failed) - none - bad})"
            )
    for m, v in tally.recall.items():
        if v:
            print(
                f"{m:7s}: a window on the object among the candidates in {np.mean(v):.3f} "
                f"of the trials with the object (n={len(v)})"
            )
    if times:
        print(
            f"time per recognition: median {np.median(times):.3f} s, "
            f"90th percentile {np.percentile(times, 90):.3f} s (n={len(times)})"
        )
    out = {"recognition": summary, "median_s": float(np.median(times)) if times else 0.0}
    if json_path is not None:
        json_path.write_text(json.dumps({**out, "cases": cases}, indent=2, default=float))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", default="0-5", help="scene seeds, e.g. 0-5 or 1,3,7")
    p.add_argument("--objects", type=int, default=4, help="objects per scene")
    p.add_argument("--mask", choices=("gt", "tracked", "both"), default="gt")
    p.add_argument(
        "--dset",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="also test every model with this descriptor parameter overridden (same frames)",
    )
    p.add_argument("--json", type=Path, help="write per-case results here")
    p.add_argument("-v", "--verbose", action="store_true", help="print every case")
    logging.basicConfig(level=logging.WARNING)
    run(p.parse_args())


if __name__ == "__main__":
    main()
