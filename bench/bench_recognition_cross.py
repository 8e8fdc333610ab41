"""Recognition true and false positives from an ``eval push --dump`` folder, across scenes.

Table I has one false-positive test per learned object (its own scene without it). This script
learns each dumped trial's model as ``bench_push_offline.py --recognition`` does (the tracker
replayed up to the second push) and looks for it in its own Table I frames (true positives, the
eval's rule) and in the Table I frames of every *other* scene of the dump that holds no object
of the same model (false positives: anything found there is one), so a few twin scenes give
many false-positive tests. The scenes' models are read back from ``sim.random_scenes`` with the
seeds in the stems (``random-M-seedK``), so ``--models`` and ``--objects`` must be the eval's.
With ``--render N --seed K`` it first renders N more random scenes (seeds K…, the same models,
no pushes: the twin reset and one frame from Table I's camera) as further false-positive frames.

Run: ``PYTHONPATH=. python bench/bench_recognition_cross.py DUMP --models DIR [--objects 4]
[--render N --seed K] [--dset KEY=VALUE ...] [-v]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import dataclasses
import re
import time
from typing import Any

from behaviours.commands.eval_push.replay import (
    _replayed_pushes,
    learn_as_eval,
    load_table_one,
    trials,
    why_missed,
)
from behaviours.commands.eval_push.table_one import recognised
from perception.push.descriptor import DescriptorConfig
from perception.push.tracker import TrackerConfig


def _scene_models(stem: str, models: Path, objects: int) -> list[str]:
    from sim.random_scenes import random_scene

    m = re.search(r"seed(\d+)", stem)
    assert m, stem
    scene = random_scene(objects, int(m.group(1)), models)
    return [Path(o.urdf).name for o in scene.objects]


def render(models: Path, objects: int, n: int, seed: int) -> list[tuple[str, list[str], Any]]:
    """``(scene name, its models, a frame of it from Table I's camera)`` of n random scenes."""
    from behaviours.commands.eval_push.episode import Episode
    from behaviours.commands.eval_push.options import EvalPushConfig, PushSetup
    from behaviours.config import AppConfig
    from sim.random_scenes import random_scene
    from sim.twin import Twin

    app = AppConfig()
    todo = [random_scene(objects, seed + i, models) for i in range(n)]
    cfg = dataclasses.replace(app.sim, models_dir=str(models), idle_speed_factor=0.0)
    out = []
    with Twin(todo[0], config=cfg) as twin:
        opts = EvalPushConfig(models=models)
        ep = Episode(twin, opts, PushSetup.of(app, opts, float(twin.config.table_top_z_m)))
        for sc in todo:
            out.append((sc.name, [Path(o.urdf).name for o in sc.objects], ep.reset(sc)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dump", type=Path)
    ap.add_argument("--models", type=Path, required=True)
    ap.add_argument("--objects", type=int, default=4)
    ap.add_argument("--dset", action="append", default=[], help="descriptor KEY=VALUE")
    ap.add_argument("--render", type=int, default=0, help="random scenes to render")
    ap.add_argument("--seed", type=int, default=0, help="the first rendered scene's seed")
    ap.add_argument("-v", action="store_true")
    args = ap.parse_args()
    dcfg = DescriptorConfig()
    for kv in args.dset:
        k, v = kv.split("=", 1)
        cur = getattr(dcfg, k)
        dcfg = dataclasses.replace(
            dcfg, **{k: type(cur)(v) if not isinstance(cur, bool) else v == "1"}
        )
    extra = render(args.models, args.objects, args.render, args.seed) if args.render else []
    tcfg = TrackerConfig()
    found: list[Any] = []
    for p0, stem, _index, label in trials(args.dump):
        pushes = _replayed_pushes(args.dump, stem, p0, label, tcfg, [1, 2])
        model, _ = learn_as_eval(pushes, label, dcfg)
        scene = stem.split("_")[1]
        urdf = _scene_models(stem, args.models, args.objects)[label - 1]
        found.append((stem, scene, urdf, label, model))
    tp: list[bool] = []
    fp: list[bool] = []
    t0 = time.perf_counter()
    for stem, scene, urdf, label, model in found:
        if model is None:
            continue
        own = load_table_one(args.dump, stem, label)
        for cond, (frame, labels, _o) in own.items():
            detail: dict[str, Any] = {}
            ok = recognised(model, frame, labels, dcfg, detail)
            (fp if cond == "false_positive" else tp).append(ok)
            if args.v:
                print(f"{stem} {urdf} own {cond}: {ok}; {why_missed(ok, cond, detail)}")
        seen: set[str] = set()
        for other, oscene, _u, _l, _m in found:
            if oscene == scene or oscene in seen:
                continue
            if urdf in _scene_models(other, args.models, args.objects):
                continue
            seen.add(oscene)
            tests = load_table_one(args.dump, other, _l)
            if "similar_view" not in tests:
                continue
            frame = tests["similar_view"][0]
            detail = {}
            ok = recognised(model, frame, None, dcfg, detail)
            fp.append(ok)
            if args.v or ok:
                print(f"{stem} {urdf} in {oscene}: {why_missed(ok, 'false_positive', detail)}")
        for name, urdfs, frame in extra:
            if urdf in urdfs:
                continue
            detail = {}
            ok = recognised(model, frame, None, dcfg, detail)
            fp.append(ok)
            if args.v or ok:
                print(f"{stem} {urdf} in {name}: {why_missed(ok, 'false_positive', detail)}")
    n_models = sum(m is not None for *_, m in found)
    print(
        f"models {n_models} of {len(found)} trials; true positives {sum(tp)}/{len(tp)}; "
        f"false positives {sum(fp)}/{len(fp)} ({time.perf_counter() - t0:.0f} s)"
    )


if __name__ == "__main__":
    main()
