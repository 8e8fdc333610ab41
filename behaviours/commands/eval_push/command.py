"""The ``eval push`` run: the scenes and objects in turn, their trials, the summary and the
files it writes (the command line is :mod:`.options`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from typing import Any

from behaviours.commands._common import output_dir, output_file
from behaviours.commands.eval_push.episode import (
    Episode,
    jitter,
    scenes,
)
from behaviours.commands.eval_push.options import EvalPushConfig, PushSetup
from behaviours.commands.eval_push.results import (
    Collected,
    EvalPushResult,
    summarise,
)
from behaviours.commands.eval_push.trial import run_trial
from behaviours.config import load_config
from bus.errors import InputError
from bus.wording import counted


def run(args: argparse.Namespace) -> int:
    """The command: run the evaluation of the parsed ``args``; prints a summary and writes
    ``--json`` and the plot."""
    evaluate(EvalPushConfig.from_args(args))
    return 0


def evaluate(options: EvalPushConfig) -> EvalPushResult:
    """Run the evaluation; prints a summary and writes ``options.json`` and the plot.

    Raises:
        InputError: fewer than one push or trial, or an output path that cannot be written.
    """
    from sim.twin import Twin

    if options.pushes < 1 or options.trials < 1:
        raise InputError("eval push: --pushes and --trials must be at least 1")
    for path, flag in ((options.json, "--json"), (options.plot, "--plot")):
        if path is not None:
            output_file(path, flag)
    if options.dump is not None:
        output_dir(options.dump, "--dump")
    app = load_config(options.config)
    todo = scenes(options)
    cfg = dataclasses.replace(
        app.sim,
        models_dir=app.sim.models_dir if options.models is None else str(options.models),
        # lockstep: between moves the world only changes in run_for, so what the camera sees
        # does not depend on how long the analysis took on a loaded machine
        idle_speed_factor=1.0 if options.free_running else 0.0,
    )
    rows = Collected()
    t0 = time.perf_counter()
    n_done = 0
    n_all = sum(len(s.objects) for s in todo)
    n_todo = min(n_all, options.max_objects) if options.max_objects else n_all
    with Twin(todo[0], config=cfg) as twin:
        ep = Episode(twin, options, PushSetup.of(app, options, float(twin.config.table_top_z_m)))
        for scene in todo:
            for i_obj in range(len(scene.objects)):
                if options.max_objects and n_done >= options.max_objects:
                    break
                print(
                    started_line(n_done + 1, n_todo, scene.name, i_obj, options.trials), flush=True
                )
                for trial in range(options.trials):
                    run_trial(ep, jitter(scene, trial), i_obj, options, rows)
                n_done += 1
                if options.json is not None:  # partial results survive an interrupted run
                    _write(options, _summary(rows, options, t0))
                print(
                    progress_line(n_done, n_todo, time.perf_counter() - t0, scene.name, i_obj),
                    flush=True,
                )
    result = _summary(rows, options, t0)
    print_summary(result)
    if options.json is not None:
        _write(options, result)
    plot = options.plot or (options.json.with_suffix(".png") if options.json is not None else None)
    if plot is not None:
        from behaviours.plotting import plot_fig6

        plot_fig6(result.per_push, plot)
        print(f"Fig. 6 written to {plot}")
    return result


def started_line(k: int, total: int, scene: str, i_obj: int, trials: int) -> str:
    """``object k of N: started`` before its trials run (one object can take minutes, so the
    first line does not wait for the first object to finish)."""
    return f"object {k} of {total}: started ({scene} #{i_obj + 1}, {trials} trial(s))"


def progress_line(done: int, total: int, elapsed_s: float, scene: str, i_obj: int) -> str:
    """``object i of N`` done, the time so far and an estimate of the time left (the mean
    time per object so far, times the objects left)."""
    left = max(0, total - done)
    eta = f", about {_duration(elapsed_s / done * left)} left" if done and left else ""
    return f"object {done} of {total} done: {scene} #{i_obj + 1} ({_duration(elapsed_s)}{eta})"


def _duration(seconds: float) -> str:
    """``42 s``, ``3 min 05 s`` or ``1 h 02 min``."""
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def _summary(rows: Collected, options: EvalPushConfig, t0: float) -> EvalPushResult:
    return summarise(rows, options.pushes, time.perf_counter() - t0, options.free_running)


def _write(options: EvalPushConfig, result: EvalPushResult) -> None:
    assert options.json is not None
    options.json.parent.mkdir(parents=True, exist_ok=True)
    options.json.write_text(json.dumps(result.to_json(), indent=2, default=float))


def tally_line(details: dict[str, Any]) -> str:
    """``pushes: 30 made of 36 tried; 4 refused as out of reach (s/2 box push 2, …); 2 not
    made otherwise (s/3 can push 3: contact …)``: what the figures above are of."""
    out = f"pushes: {details['pushes_made']} made of {details['pushes_tried']} tried"
    far, other = details["out_of_reach"], details["not_made"]
    if far:
        out += f"; {len(far)} refused as out of reach ({', '.join(far)})"
    if other:
        short = [o if len(o) <= 120 else o[:119] + "…" for o in other]  # the JSON has them whole
        out += f"; {len(other)} not made otherwise ({'; '.join(short)})"
    return out + ("; a push not made is not scored" if far or other else "")


def print_summary(result: EvalPushResult) -> None:
    """The summary on stdout."""
    for r in result.per_push:
        print(
            f"push {r.push}: segmentation ratio {r.segmentation_ratio:.3f}, "
            f"false positive rate {r.false_positive_rate:.3f} ({counted(r.n, 'object')} "
            f"pushed {counted(r.push, 'time')})"
        )
    d = result.details
    print(tally_line(d))
    if d["out_of_reach_trials"]:
        last = d["per_push_all_objects"][-1]
        print(
            f"{len(d['out_of_reach_trials'])} object trial(s) out of every arm's reach, never "
            f"pushed and left out above: {', '.join(d['out_of_reach_trials'])}; with every "
            f"push not made counted as 0, push {last['push']} would be "
            f"{last['segmentation_ratio']:.3f} / {last['false_positive_rate']:.3f}"
        )
    reloc = (
        f"relocalisation success {result.relocalisation_success:.3f} (n={d['n_relocalisations']})"
        if d["n_relocalisations"]
        else "relocalisation success: skipped (no relocalisation measured)"
    )
    if d["n_open3d_comparisons"]:
        print(
            f"{reloc}; on the {counted(d['n_open3d_comparisons'], 'push')} compared: "
            f"ours {d['ours_success_on_open3d_pushes']:.3f}, Open3D coloured ICP "
            f"{d['open3d_coloured_icp_success']:.3f}"
        )
        print(
            f"relocalisation time per hypothesis: ours {d['ours_median_s_per_hypothesis']:.3f}"
            f" s, Open3D {d['open3d_coloured_icp_median_s']:.3f} s (medians)"
        )
    else:
        print(f"{reloc}; Open3D coloured-ICP comparison: skipped")
    print(
        f"analysis per push: median {result.seconds_per_analysis:.3f} s"
        if d["mean_seconds_per_analysis"]
        else "analysis per push: skipped (no push analysed)"
    )
    print(
        "recognition (Table I): "
        + ", ".join(
            f"{k} {v:.3f} (n={d['recognition_counts'][k]})"
            if d["recognition_counts"][k]
            else f"{k} skipped"
            for k, v in result.recognition.items()
        )
    )
