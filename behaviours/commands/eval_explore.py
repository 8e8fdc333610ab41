"""``interseg eval explore``: the exploration run over many twin scenes.

Each scene is explored as ``interseg explore --scene FILE`` explores it: the same configuration
(``--config``, ``--pushes``, ``--questions``, ``--seconds``, read by
:func:`behaviours.commands.explore.app_config`), the twin and every service started in this
process (:func:`behaviours.commands.explore.start_embedded`), and the tree built, ticked and
scored by :func:`behaviours.tree_run.run_tree`. Scenes are random (``--random N``: seeds K,
K+1, …, see :func:`sim.random_scenes.random_scene`) or scene files (``--scenes``).

Per scene it reports the run's own metrics (``metrics.json``): objects, segmented (the final
segment matched to an object has overlap F ≥ ``segmented_f``, 0.75), overlap F, pushes (those
that moved something: their analysis accepted a motion), pushes made (also those that moved
nothing) and push attempts (the budget's count: also those that met something on the way down
or were stopped), questions, verdict; ``seconds``: the wait from the tree's first
step to its report written (``run_seconds`` before the report, ``report_seconds`` writing it;
the report is always written, in a temporary folder without ``--report``, as ``interseg
explore`` writes it), ``wall_seconds`` the whole command's wait for the scene with the start-up
and shut-down of the twin and the services (``startup_seconds``); and the same scores after
each push spent (``after_push``: the segmentation the tree held last with that many push
attempts spent, scored against that frame's ground truth the way the final one is). A scene that
raises is recorded with its error and the others still run; its objects count as not
segmented in the totals.

Progress goes to stderr, one line as each scene starts and ends; the totals to stdout;
``--json FILE`` gets ``{"scenes": [...], "total": {...}, "config": {...}}`` after every scene,
and a PNG (``--plot``, default the JSON's name with ``.png``) shows the objects segmented and
the overlap F against the pushes spent.

A little over 500 lines because it is one command read top to bottom: its flags, the scenes,
one scene's run and record, the totals and the loop over the scenes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import tempfile
import time
import traceback
from collections import Counter
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from behaviours.commands._common import (
    existing_dir,
    existing_file,
    nonnegative_int,
    output_dir,
    output_file,
    path_arg,
    positive_seconds,
    pushes_words,
    whole,
)
from behaviours.commands.scene import add_random_args, gap_m
from behaviours.config import AppConfig
from bus.errors import ConfigError, InputError
from bus.keys import DEFAULT_ROBOT
from bus.wording import counted

log = logging.getLogger(__name__)


def register(sub: Any) -> None:
    """Add the ``eval explore`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "eval explore",
        help="measure the exploration run (interseg explore) over many twin scenes",
        description="Explore each scene as 'interseg explore --scene FILE' does (the same "
        "--config, --pushes, --questions, --seconds; the twin and every service in this "
        "process) and score it: objects, segmented (final overlap F ≥ the config's "
        "segmented_f), overlap F, pushes, questions, seconds, verdict, and the same scores "
        "after each push spent. A scene that fails is recorded with its error and the others "
        "still run. --json gets the scenes and the totals after every scene; --plot draws the "
        "objects segmented and F against the pushes spent.",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--random", type=whole(1), metavar="N", help="N random scenes (default: 5 without --scenes)"
    )
    src.add_argument(
        "--scenes",
        type=existing_dir,
        metavar="DIR",
        help="folder of scene YAML files (default: random)",
    )
    g = p.add_argument_group("random scenes (with --random; scene i has seed K + i)")
    add_random_args(g, objects=4)
    p.add_argument("--json", type=path_arg, required=True, metavar="FILE", help="results as JSON")
    p.add_argument(
        "--plot", type=path_arg, metavar="FILE", help="PNG (default: FILE.png of --json)"
    )
    p.add_argument(
        "--report",
        type=path_arg,
        metavar="DIR",
        help="each scene's report and scene file in DIR/NAME/ (default: none kept; each is "
        "still written, to a temporary folder, so that the seconds count it)",
    )
    p.add_argument(
        "--config",
        type=existing_file,
        metavar="FILE",
        help="the YAML configuration (docs/config.md; default: the built-in defaults)",
    )
    p.add_argument(
        "--pushes", type=nonnegative_int, help="push budget per scene (default: from the config)"
    )
    p.add_argument(
        "--questions", type=nonnegative_int, help="question budget (default: from the config)"
    )
    p.add_argument(
        "--seconds",
        type=positive_seconds,
        help="time budget per scene, seconds (default: the config's budget.max_seconds)",
    )
    p.set_defaults(func=run, robot=DEFAULT_ROBOT)


# ----------------------------------------------------------------------------- scenes


@dataclass(frozen=True)
class SceneJob:
    """One scene to explore.

    Attributes:
        name: the scene's name (its folder under ``--report``).
        source: where it comes from: its file, or ``random seed K``.
        path: its scene file; ``None`` for a random scene not written yet.
        scene: the random scene (``None`` for a file).
    """

    name: str
    source: str
    path: Path | None = None
    scene: Any = None


def scene_jobs(
    args: argparse.Namespace, not_generated: list[dict[str, Any]] | None = None
) -> list[SceneJob]:
    """The scenes ``--random`` or ``--scenes`` name; a random seed whose objects find no
    placement is left out and listed in ``not_generated`` (seed and why).

    Raises:
        InputError: ``--random`` below 1.
        ConfigError: no scene file in ``--scenes``; random scenes that cannot be made (no
            usable model, a model that fails to load, a bad gap).
    """
    if args.scenes is not None:
        folder: Path = args.scenes
        files = [folder] if folder.is_file() else sorted(folder.glob("*.yaml"))
        if not files:
            raise ConfigError(f"eval explore: no scene YAML files in {folder}")
        return [SceneJob(f.stem, str(f), path=f) for f in files]
    from sim.random_scenes import NoLayout, random_scene

    if args.random < 1:
        raise InputError(f"eval explore: --random must be at least 1, got {args.random}")
    jobs = []
    for i in range(args.random):
        seed = args.seed + i
        try:
            scene = random_scene(args.objects, seed, args.models, gap_m=gap_m(args))
        except NoLayout as exc:
            if not_generated is None:
                raise
            not_generated.append({"seed": seed, "why": str(exc)})
            continue
        jobs.append(SceneJob(scene.name, f"random seed {seed}", scene=scene))
    return jobs


# ----------------------------------------------------------------------------- one scene


class SegmentationLog:
    """The segmentation the tree held last with each number of pushes spent.

    Fed like the live viewer (``viewer`` of :func:`behaviours.tree_run.run_tree`): after every
    tick that changed something it looks at the blackboard and keeps a reference; scoring
    waits until the run is over, so it costs the run no time.
    """

    def __init__(self) -> None:
        self.by_pushes: dict[int, Any] = {}

    def feed_tree(self, structure: list[dict[str, Any]]) -> None:
        """The tree's structure (not needed)."""

    def feed(self, data: dict[str, Any]) -> None:
        """One tick record: keep the current segmentation under the pushes spent so far."""
        from behaviours import blackboard as bbk
        from behaviours.steps import SceneState

        state = bbk.get(bbk.SEGMENTATION)
        if isinstance(state, SceneState):
            pushes = bbk.get(bbk.PUSHES, 0)
            self.by_pushes[pushes if isinstance(pushes, int) else 0] = state

    def after_push(self, final: dict[str, Any], segmented_f: float) -> list[dict[str, Any]]:
        """``{"pushes", "segmented", "overlap_f"}`` after 0, 1, … pushes up to the run's
        last; the last is the run's final metrics, each earlier one the segmentation held
        last with that many pushes (the one before when none was made then)."""
        from behaviours.run_metrics import compute_metrics
        from behaviours.tree_run import ground_truth_objects

        n_pushes = int(final.get("push_attempts", final.get("pushes")) or 0)
        out: list[dict[str, Any]] = []
        state = None
        for k in range(n_pushes):
            state = self.by_pushes.get(k, state)
            if state is None:
                out.append({"pushes": k, "segmented": 0, "overlap_f": 0.0})
                continue
            m = compute_metrics(
                state.labels,
                ground_truth_objects(state.frame),
                k,
                0,
                0.0,
                final.get("objects"),
                segmented_f,
            )
            out.append({"pushes": k, "segmented": m["segmented"], "overlap_f": m["overlap_f"]})
        out.append(
            {"pushes": n_pushes, "segmented": final["segmented"], "overlap_f": final["overlap_f"]}
        )
        return out


def explore_scene(
    job: SceneJob, cfg: AppConfig, scene_dir: Path, report_dir: Path | None
) -> dict[str, Any]:
    """Explore one scene as ``interseg explore --scene`` does and return its record.

    Args:
        job: the scene.
        cfg: the configuration (``interseg explore``'s, from the same flags).
        scene_dir: where a random scene's file is written.
        report_dir: the scene's report folder (``None``: no report).

    Raises:
        Exception: whatever the run raised (the caller records it).
    """
    from behaviours import wiring
    from behaviours.commands.explore import start_embedded
    from sim.scene_file import load_scene, scene_to_yaml

    path = job.path
    if path is None:
        scene_dir.mkdir(parents=True, exist_ok=True)
        path = scene_dir / "scene.yaml"
        path.write_text(scene_to_yaml(job.scene), encoding="utf-8")
    n_objects = len(load_scene(path).objects)
    log_ = SegmentationLog()
    t0 = time.monotonic()
    with ExitStack() as stack:
        system, run_cfg = start_embedded(stack, cfg, cfg.robot, (), scene_path=str(path))
        assert system.tree_session is not None
        startup_s = time.monotonic() - t0
        result = wiring.run_tree(
            system.tree_session,
            run_cfg,
            report_dir,
            None,
            title=f"interseg exploration: {job.name}",
            viewer=log_,
        )
    wall_s = time.monotonic() - t0
    m = result.metrics
    if not m.get("ground_truth"):
        raise RuntimeError(f"the run ended without metrics against ground truth: {m}")
    return {
        "scene": job.name,
        "source": job.source,
        "file": str(path),
        "objects": int(m["objects"] if m["objects"] is not None else n_objects),
        "segmented": int(m["segmented"]),
        "overlap_f": float(m["overlap_f"]),
        "pushes": int(m["pushes"]),
        "pushes_made": int(m.get("pushes_made", m["pushes"])),
        "push_attempts": int(m.get("push_attempts", m["pushes"])),
        "questions": int(m["questions"]),
        "seconds": round(float(m["seconds"]) + result.report_s, 2),
        "run_seconds": float(m["seconds"]),
        "report_seconds": round(result.report_s, 2),
        "startup_seconds": round(startup_s, 2),
        "wall_seconds": round(wall_s, 2),
        "verdict": result.verdict or result.status,
        "segments": m.get("segments"),
        "per_object_f": m.get("per_object_f", {}),
        "after_push": log_.after_push(m, cfg.segmented_f),
        "steps": result.step_timing,
        "report": None if result.report is None else str(result.report),
        "interrupted": result.interrupted,
        "error": None,
    }


def failed_scene(job: SceneJob, exc: BaseException, wall_s: float) -> dict[str, Any]:
    """The record of a scene whose run raised ``exc``."""
    n_objects = None if job.scene is None else len(job.scene.objects)
    if n_objects is None and job.path is not None:
        try:
            from sim.scene_file import load_scene

            n_objects = len(load_scene(job.path).objects)
        except Exception:
            n_objects = None
    return {
        "scene": job.name,
        "source": job.source,
        "file": None if job.path is None else str(job.path),
        "objects": n_objects,
        "segmented": 0,
        "overlap_f": None,
        "pushes": None,
        "pushes_made": None,
        "push_attempts": None,
        "questions": None,
        "seconds": None,
        "wall_seconds": round(wall_s, 2),
        "verdict": "failed",
        "error": f"{type(exc).__name__}: {exc}",
        "traceback": "".join(traceback.format_exception(exc)),
    }


# ----------------------------------------------------------------------------- totals


def _mean(xs: list[float]) -> float | None:
    return float(np.mean(xs)) if xs else None


def after_push_totals(done: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Over the scenes that ran, after 0, 1, … pushes: the share of objects segmented and the
    mean overlap F (a scene that stopped pushing earlier keeps its last figures), and how
    many scenes had spent at least that many pushes (``scenes_pushing``)."""
    if not done:
        return []
    top = max(len(s["after_push"]) for s in done)
    objects = sum(s["objects"] for s in done)
    out = []
    for k in range(top):
        rows = [s["after_push"][min(k, len(s["after_push"]) - 1)] for s in done]
        out.append(
            {
                "pushes": k,
                "segmented": int(sum(r["segmented"] for r in rows)),
                "segmented_share": sum(r["segmented"] for r in rows) / objects if objects else 0.0,
                "overlap_f": float(np.mean([r["overlap_f"] for r in rows])),
                "scenes_pushing": sum(1 for s in done if len(s["after_push"]) > k),
            }
        )
    return out


def step_totals(done: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Over the scenes that ran, each step of the tree in the order first met: its runs,
    wall and CPU seconds in all, per scene and per object (``seconds_per_object``,
    ``cpu_s_per_object``: the sums over the scenes divided by their objects)."""
    objects = sum(int(s["objects"] or 0) for s in done)
    rows: dict[str, dict[str, Any]] = {}
    for s in done:
        for t in s.get("steps") or []:
            row = rows.setdefault(
                t["step"], {"step": t["step"], "runs": 0, "seconds": 0.0, "cpu_s": 0.0}
            )
            row["runs"] += int(t["runs"])
            row["seconds"] += float(t["total_s"])
            row["cpu_s"] += float(t.get("cpu_s", 0.0))
    out = []
    for row in rows.values():
        n = max(len(done), 1)
        out.append(
            {
                **row,
                "seconds": round(row["seconds"], 2),
                "cpu_s": round(row["cpu_s"], 2),
                "runs_per_object": round(row["runs"] / objects, 3) if objects else None,
                "seconds_per_scene": round(row["seconds"] / n, 2),
                "seconds_per_object": round(row["seconds"] / objects, 3) if objects else None,
                "cpu_s_per_object": round(row["cpu_s"] / objects, 3) if objects else None,
            }
        )
    return out


def totals(scenes: list[dict[str, Any]]) -> dict[str, Any]:
    """The totals over every scene; a failed scene's objects count as not segmented, and it
    is left out of the means; a scene someone interrupted (Ctrl-C, SIGTERM) did not run to
    its end and is left out altogether (counted in ``scenes_interrupted``)."""
    stopped = [s for s in scenes if s.get("interrupted")]
    scenes = [s for s in scenes if not s.get("interrupted")]
    done = [s for s in scenes if s.get("error") is None]
    objects = sum(int(s["objects"] or 0) for s in scenes)
    segmented = sum(int(s["segmented"] or 0) for s in scenes)
    done_objects = sum(s["objects"] for s in done)
    pushes = sum(s["pushes"] for s in done)
    attempts = sum(int(s.get("push_attempts", s["pushes"])) for s in done)
    made = sum(int(s.get("pushes_made", s["pushes"])) for s in done)
    return {
        "scenes": len(scenes),
        "scenes_interrupted": len(stopped),
        "scenes_failed": len(scenes) - len(done),
        "scenes_whole": sum(1 for s in done if s["segmented"] == s["objects"]),
        "objects": objects,
        "segmented": segmented,
        "segmented_share": segmented / objects if objects else None,
        "overlap_f_mean": _mean([s["overlap_f"] for s in done]),
        "pushes": pushes,
        "pushes_per_object": pushes / done_objects if done_objects else None,
        "pushes_made": made,
        "pushes_made_per_object": made / done_objects if done_objects else None,
        "push_attempts": attempts,
        "push_attempts_per_object": attempts / done_objects if done_objects else None,
        "questions": sum(s["questions"] for s in done),
        "seconds_mean": _mean([s["seconds"] for s in done]),
        "seconds_max": max((s["seconds"] for s in done), default=None),
        "report_seconds_mean": _mean([float(s.get("report_seconds", 0.0)) for s in done]),
        "wall_seconds_mean": _mean([s["wall_seconds"] for s in scenes]),
        "wall_seconds_max": max((s["wall_seconds"] for s in scenes), default=None),
        "wall_seconds_total": round(sum(s["wall_seconds"] for s in scenes), 2),
        "verdicts": dict(Counter(str(s["verdict"]) for s in scenes)),
        "after_push": after_push_totals(done),
        "seconds_per_object": (
            sum(s["seconds"] for s in done) / done_objects if done_objects else None
        ),
        "steps": step_totals(done),
    }


# ----------------------------------------------------------------------------- the command


def _line(s: dict[str, Any]) -> str:
    if s.get("error") is not None:
        return f"FAILED after {s['wall_seconds']:.1f} s: {s['error']}"
    return (
        f"{s['segmented']} of {s['objects']} segmented, overlap F {s['overlap_f']:.3f}, "
        f"{pushes_words(s['pushes'], s.get('push_attempts'), s.get('pushes_made'))}, "
        f"{counted(s['questions'], 'question')}, "
        f"{s['seconds']:.1f} s (of which the report {s.get('report_seconds', 0.0):.1f}; "
        f"wall {s['wall_seconds']:.1f} s with the start-up): {s['verdict']}"
    )


def _write(path: Path, result: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1, default=str), encoding="utf-8")


def run(args: argparse.Namespace) -> int:
    """Explore every scene; print progress and totals; write ``--json`` and the plot.

    Returns 0 when every scene ran, 1 when one failed, 130 when interrupted.
    """
    from behaviours.commands.explore import app_config

    cfg = app_config(args, person=False)
    output_file(args.json, "--json")
    if args.plot is not None:
        output_file(args.plot, "--plot")
    if args.report is not None:
        output_dir(args.report, "--report")
    not_generated: list[dict[str, Any]] = []
    jobs = scene_jobs(args, not_generated)
    scenes: list[dict[str, Any]] = []
    result = _result(args, cfg, scenes)
    if not_generated:
        result["not_generated"] = not_generated
        for ng in not_generated:
            _say(f"seed {ng['seed']}: not generated ({ng['why']}); left out")
    if not jobs:
        raise ConfigError("eval explore: no random scene could be generated")
    interrupted = _explore_all(jobs, args, cfg, result, scenes)
    total = result["total"]
    plot = args.plot or args.json.with_suffix(".png")
    from behaviours.plotting import plot_after_push

    plot_after_push(scenes, total, plot, cfg.segmented_f)
    print(_total_line(total))
    for line in step_lines(total["steps"]):
        print(line)
    print(f"results: {args.json}; plot: {plot}")
    if interrupted:
        return 130
    return 1 if total["scenes_failed"] else 0


def _say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _result(
    args: argparse.Namespace, cfg: AppConfig, scenes: list[dict[str, Any]]
) -> dict[str, Any]:
    """The ``--json`` record before any scene ran: the command, its source and configuration;
    ``scenes`` is its list of scene records, filled as they run."""
    result: dict[str, Any] = {
        "command": "eval explore",
        "source": str(args.scenes) if args.scenes is not None else f"random {args.random}",
        "config_file": None if args.config is None else str(args.config),
        "config": dataclasses.asdict(cfg),
        "scenes": scenes,
        "total": totals(scenes),
    }
    if args.random is not None:
        result["random"] = {
            "n": args.random,
            "seed": args.seed,
            "objects": args.objects,
            "models": None if args.models is None else str(args.models),
            "gap_m": list(gap_m(args)),
        }
    return result


def _explore_all(
    jobs: list[SceneJob],
    args: argparse.Namespace,
    cfg: AppConfig,
    result: dict[str, Any],
    scenes: list[dict[str, Any]],
) -> bool:
    """Explore the scenes one after another, adding each record to ``scenes`` and writing
    ``--json`` after each; a scene that raised is recorded as failed. Returns whether Ctrl-C
    stopped it (the scenes after it are not run)."""
    interrupted = False
    with tempfile.TemporaryDirectory(prefix="interseg-eval-explore-") as tmp:
        for i, job in enumerate(jobs):
            tag = f"[{i + 1}/{len(jobs)}] {job.name}"
            _say(f"{tag}: exploring ({job.source}) …")
            base = Path(tmp) if args.report is None else args.report
            report = base / job.name  # always written: the seconds count the report
            t0 = time.monotonic()
            try:
                record = explore_scene(job, cfg, base / job.name, report)
                if args.report is None:  # the temporary folder goes with the loop
                    record["report"] = None
            except KeyboardInterrupt as exc:
                record = failed_scene(job, exc, time.monotonic() - t0)
                record["verdict"] = "interrupted (Ctrl-C)"
                record["interrupted"] = True
                interrupted = True
            except Exception as exc:
                log.debug("scene %s failed", job.name, exc_info=True)
                record = failed_scene(job, exc, time.monotonic() - t0)
            scenes.append(record)
            interrupted = interrupted or bool(record.get("interrupted"))
            _say(f"{tag}: {_line(record)}")
            result["total"] = totals(scenes)
            _write(args.json, result)
            if interrupted:
                break
    return interrupted


def _total_line(total: dict[str, Any]) -> str:
    """The totals in one line (what the command prints last but one)."""
    share = total["segmented_share"]
    f_mean = total["overlap_f_mean"]
    per_obj = total["pushes_per_object"]
    return (
        f"{counted(total['scenes'], 'scene')} ({total['scenes_failed']} failed, "
        f"{total['scenes_whole']} whole"
        + (
            f"; {total['scenes_interrupted']} interrupted, left out"
            if total["scenes_interrupted"]
            else ""
        )
        + f"): {total['segmented']} of {counted(total['objects'], 'object')} segmented"
        + (f" ({100 * share:.0f} %)" if share is not None else "")
        + (f", mean overlap F {f_mean:.3f}" if f_mean is not None else "")
        + (f", {per_obj:.2f} pushes per object that moved something" if per_obj is not None else "")
        + (
            f" ({total['pushes_made_per_object']:.2f} made, "
            f"{total['push_attempts_per_object']:.2f} attempts)"
            if total.get("push_attempts_per_object") is not None
            and total.get("pushes_made_per_object") is not None
            and total["push_attempts"] != total["pushes"]
            else ""
        )
        + f", {counted(total['questions'], 'question')}"
        + (
            f", {total['seconds_mean']:.1f} s per run with its report (max "
            f"{total['seconds_max']:.1f}; {total['seconds_per_object']:.1f} s per object; "
            f"the report {total['report_seconds_mean']:.1f} s per run)"
            if total["seconds_mean"] is not None and total["seconds_per_object"] is not None
            else ""
        )
        + f", wall {total['wall_seconds_total']:.0f} s in all"
    )


def step_lines(steps: list[dict[str, Any]]) -> list[str]:
    """The time per step as a table: runs, wall seconds per scene and per object, this
    process's CPU seconds per object; the longest steps first."""
    if not steps:
        return []
    rows = sorted(steps, key=lambda r: -r["seconds"])
    width = max(len(r["step"]) for r in rows)
    head = f"{'time per step':{width}s}  runs  s/scene  s/object  CPU s/object"
    lines = [head]
    for r in rows:
        per_obj = r["seconds_per_object"]
        cpu_obj = r["cpu_s_per_object"]
        lines.append(
            f"{r['step']:{width}s}  {r['runs']:4d}  {r['seconds_per_scene']:7.1f}  "
            + (f"{per_obj:8.2f}" if per_obj is not None else f"{'-':>8s}")
            + "  "
            + (f"{cpu_obj:12.2f}" if cpu_obj is not None else f"{'-':>12s}")
        )
    return lines
