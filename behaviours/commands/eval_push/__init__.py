"""``interseg eval push``: segmentation by pushing, measured in the twin.

For each object of each scene (and each trial) the twin is reset, the head captures a frame,
and a push tracking session (:class:`~perception.push.session.PushSession`, the one the
perception service keeps per pushed object for the tree) generates hypotheses; the hypothesis
lying most on the object is pushed through the manipulation service's retry policy
(:func:`~manipulation.retry.push_with_retries`; later pushes push the tracked hypothesis). The
command's ``--help`` says what is measured; the modules:

- :mod:`.options`: the command line, parsed once into :class:`EvalPushConfig`, and the push
  pipeline it sets up from the application's configuration (:class:`PushSetup`);
- :mod:`.episode`: the twin with a scene, capturing and pushing (:class:`Episode`);
- :mod:`.trial`: one trial of one object, its pushes scored (:func:`run_trial`);
- :mod:`.table_one`: Table I, the learned object looked for in its test scenes;
- :mod:`.frames`: scoring against the ground truth, frames saved for offline replay;
- :mod:`.results`: the typed rows and summary, written as JSON with the keys earlier runs
  wrote, and Fig. 6.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from behaviours.commands._common import output_dir, output_file
from behaviours.commands.eval_push.episode import (
    OPPOSITE_CAMERA,
    Episode,
    halve,
    hidden_pixels,
    jitter,
    scenes,
    start_on_object,
)
from behaviours.commands.eval_push.frames import (
    dump_overlay,
    ratio_fp,
    relocalisation_ok,
    save_frame,
)
from behaviours.commands.eval_push.options import EvalPushConfig, PushSetup
from behaviours.commands.eval_push.options import register as _register
from behaviours.commands.eval_push.results import (
    Collected,
    EvalPushResult,
    Fig6Point,
    ObjectTrial,
    PushRow,
    learning_pushes,
    out_of_reach,
    plot_fig6,
    summarise,
)
from behaviours.commands.eval_push.table_one import (
    landed_on,
    learned_view,
    learned_view_tilt_xyzw,
    learned_view_yaw_deg,
    occluders,
    pin_colours,
    recognised,
    recognition_trials,
    same_look,
    table_one_scenes,
    without_objects,
)
from behaviours.commands.eval_push.trial import run_trial
from behaviours.config import load_config
from bus.errors import InputError

__all__ = [
    "OPPOSITE_CAMERA",
    "Collected",
    "Episode",
    "EvalPushConfig",
    "EvalPushResult",
    "Fig6Point",
    "ObjectTrial",
    "PushRow",
    "PushSetup",
    "dump_overlay",
    "evaluate",
    "halve",
    "hidden_pixels",
    "jitter",
    "landed_on",
    "learned_view",
    "learned_view_tilt_xyzw",
    "learned_view_yaw_deg",
    "learning_pushes",
    "occluders",
    "out_of_reach",
    "pin_colours",
    "plot_fig6",
    "ratio_fp",
    "recognised",
    "recognition_trials",
    "register",
    "relocalisation_ok",
    "run",
    "run_trial",
    "same_look",
    "save_frame",
    "scenes",
    "start_on_object",
    "summarise",
    "table_one_scenes",
    "without_objects",
]


def register(sub: Any) -> None:
    """Add the ``eval push`` command."""
    _register(sub, run)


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
    from sim.twin import Twin, TwinConfig

    if options.pushes < 1 or options.trials < 1:
        raise InputError("eval push: --pushes and --trials must be at least 1")
    for path, flag in ((options.json, "--json"), (options.plot, "--plot")):
        if path is not None:
            output_file(path, flag)
    if options.dump is not None:
        output_dir(options.dump, "--dump")
    todo = scenes(options)
    cfg = TwinConfig(
        models_dir=None if options.models is None else str(options.models),
        # lockstep: between moves the world only changes in run_for, so what the camera sees
        # does not depend on how long the analysis took on a loaded machine
        idle_speed_factor=1.0 if options.free_running else 0.0,
    )
    rows = Collected()
    t0 = time.perf_counter()
    n_done = 0
    app = load_config(options.config)
    with Twin(todo[0], config=cfg) as twin:
        ep = Episode(twin, options, PushSetup.of(app, options, float(twin.config.table_top_z_m)))
        for scene in todo:
            for i_obj in range(len(scene.objects)):
                if options.max_objects and n_done >= options.max_objects:
                    break
                for trial in range(options.trials):
                    run_trial(ep, jitter(scene, trial), i_obj, options, rows)
                n_done += 1
                if options.json is not None:  # partial results survive an interrupted run
                    _write(options, _summary(rows, options, t0))
                print(
                    f"object {n_done}: {scene.name} #{i_obj + 1} done "
                    f"({time.perf_counter() - t0:.0f} s)",
                    flush=True,
                )
    result = _summary(rows, options, t0)
    _print(result)
    if options.json is not None:
        _write(options, result)
    plot = options.plot or (options.json.with_suffix(".png") if options.json is not None else None)
    if plot is not None:
        plot_fig6(result.per_push, plot)
        print(f"Fig. 6 written to {plot}")
    return result


def _summary(rows: Collected, options: EvalPushConfig, t0: float) -> EvalPushResult:
    return summarise(rows, options.pushes, time.perf_counter() - t0, options.free_running)


def _write(options: EvalPushConfig, result: EvalPushResult) -> None:
    assert options.json is not None
    options.json.parent.mkdir(parents=True, exist_ok=True)
    options.json.write_text(json.dumps(result.to_json(), indent=2, default=float))


def _print(result: EvalPushResult) -> None:
    """The summary on stdout."""
    for r in result.per_push:
        print(
            f"push {r.push}: segmentation ratio {r.segmentation_ratio:.3f}, "
            f"false positive rate {r.false_positive_rate:.3f}"
        )
    d = result.details
    if d["out_of_reach"]:
        last = d["per_push_all_objects"][-1]
        print(
            f"{len(d['out_of_reach'])} object trial(s) out of every arm's reach, never pushed "
            f"and left out above: {', '.join(d['out_of_reach'])}; counted as 0, push "
            f"{last['push']} would be {last['segmentation_ratio']:.3f} / "
            f"{last['false_positive_rate']:.3f}"
        )
    print(
        f"relocalisation success {result.relocalisation_success:.3f} "
        f"(n={d['n_relocalisations']}); on the {d['n_open3d_comparisons']} pushes compared: "
        f"ours {d['ours_success_on_open3d_pushes']:.3f}, Open3D coloured ICP "
        f"{d['open3d_coloured_icp_success']:.3f}"
    )
    print(
        f"relocalisation time per hypothesis: ours {d['ours_median_s_per_hypothesis']:.3f} s, "
        f"Open3D {d['open3d_coloured_icp_median_s']:.3f} s (medians)"
    )
    print(f"analysis per push: median {result.seconds_per_analysis:.3f} s")
    print(
        "recognition: "
        + ", ".join(
            f"{k} {v:.3f} (n={d['recognition_counts'][k]})" for k, v in result.recognition.items()
        )
    )
