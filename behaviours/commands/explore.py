"""``interseg explore``: the autonomous exploration run — push until every object is segmented."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Any

from behaviours.commands._common import (
    add_bus_args,
    bus_config,
    existing_file,
    nonnegative_int,
    nonnegative_seconds,
    output_dir,
    path_arg,
    port,
    positive_seconds,
    pushes_words,
    run_folder_free,
    serve_viewer,
    wait_for_interrupt,
)
from behaviours.config import AppConfig, BudgetConfig, load_config
from bus.errors import ConfigError
from bus.session import open_session
from bus.wording import counted

if TYPE_CHECKING:
    from behaviours.wiring import Embedded, RunResult


def add_run_args(
    p: argparse.ArgumentParser, default_report: str, seconds_default: float | None = None
) -> None:
    """Options shared by ``explore`` and ``session`` (``seconds_default``: the time budget
    when neither --seconds nor the config gives one; ``None``: the config's default)."""
    p.add_argument(
        "--config",
        type=existing_file,
        metavar="FILE",
        help="the YAML configuration (docs/config.md; default: the built-in defaults)",
    )
    p.add_argument(
        "--report",
        type=path_arg,
        default=Path(default_report),
        help="folder for the report, run.jsonl and images (default: %(default)s)",
    )
    p.add_argument(
        "--pushes",
        type=nonnegative_int,
        help="push budget (default: from the config: two per segment seen, at most 24)",
    )
    p.add_argument("--questions", type=nonnegative_int, help="question budget (default: 6)")
    default_s = BudgetConfig.max_seconds if seconds_default is None else seconds_default
    p.add_argument(
        "--seconds",
        type=positive_seconds,
        help=f"time budget, seconds (default: the config's budget.max_seconds, else {default_s:g})",
    )
    p.add_argument(
        "--no-embedded",
        action="store_true",
        help="run only the tree; the services run elsewhere (`interseg serve …`)",
    )
    p.add_argument(
        "--wait",
        type=nonnegative_seconds,
        default=60.0,
        help="seconds to wait for the services' liveliness (default: %(default)s)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.add_argument(
        "--viewer",
        type=port,
        metavar="PORT",
        help="serve the live viewer on http://127.0.0.1:PORT/ while the tree runs "
        "(default: no viewer)",
    )
    add_bus_args(p)


def register(sub: Any) -> None:
    """Add the ``explore`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "explore",
        help="autonomous exploration run on the twin: push until every object is segmented",
        description="Look, segment, rank; push the most doubtful segment, track what moved, "
        "re-segment, verify; again until every segment is confident or the budget is spent. "
        "Writes report.html, metrics.json and run.jsonl into --report. Everything runs in "
        "this process unless --no-embedded.",
    )
    p.add_argument(
        "--scene", type=existing_file, help="twin scene YAML (default: sim/scenes/default.yaml)"
    )
    add_run_args(p, "interseg-report")
    p.set_defaults(func=run)


def app_config(args: argparse.Namespace, person: bool) -> AppConfig:
    """The configuration file overridden by the command-line flags."""
    cfg = load_config(args.config)
    budget = cfg.budget
    if args.pushes is not None:
        budget = dataclasses.replace(budget, max_pushes=args.pushes)
    if args.questions is not None:
        budget = dataclasses.replace(budget, max_questions=args.questions)
    if args.seconds is not None:
        budget = dataclasses.replace(budget, max_seconds=float(args.seconds))
    return dataclasses.replace(cfg, budget=budget, person=person, robot=args.robot)


def start_embedded(
    stack: ExitStack, cfg: AppConfig, robot: str, listen: tuple[str, ...], **embedded: Any
) -> tuple[Embedded, AppConfig]:
    """Start the twin (or replay head) and every service in this process, closed with
    ``stack``, the services configured by ``cfg`` (its push section); returns the system and
    ``cfg`` with its push workspace on the twin's table.

    ``embedded`` goes to :class:`behaviours.wiring.Embedded` (``scene_path``, ``person``…).
    """
    from behaviours import wiring

    system = stack.enter_context(
        wiring.Embedded(robot=robot, listen=listen, config=cfg, **embedded)
    )
    if system.twin is not None:
        cfg = dataclasses.replace(cfg, workspace=system.workspace(cfg.workspace))
    return system, cfg


def _refuse_remote_flags(args: argparse.Namespace) -> None:
    """An embedded run opens its own sessions: refuse the bus flags it would not use.

    Raises:
        ConfigError: naming ``--connect``, ``--zenoh-config`` or ``--scouting``.
    """
    given = [
        flag
        for flag, value in (
            ("--connect", args.connect),
            ("--zenoh-config", args.zenoh_config),
            ("--scouting", args.scouting),
        )
        if value
    ]
    if given:
        raise ConfigError(
            f"{', '.join(given)}: only with --no-embedded (the embedded run's nodes meet on a "
            "private loopback port; --listen lets a viewer or other nodes join it)"
        )


def execute(args: argparse.Namespace, cfg: AppConfig, title: str, **embedded: Any) -> int:
    """Run the tree embedded or distributed; print the outcome; its :func:`exit_status`."""
    from behaviours import wiring
    from dialog.console import CONSOLE

    def say(line: str) -> None:  # never inside a robot line the dialog is streaming
        CONSOLE.line(sys.stderr, line)

    if not args.no_embedded:
        _refuse_remote_flags(args)
    output_dir(args.report, "--report")
    run_folder_free(args.report, "--report")
    progress = None if args.quiet else say
    t0 = time.monotonic()
    with ExitStack() as viewing:
        view = server = None
        if args.viewer is not None:
            from behaviours.viewer import ViewerState

            view = ViewerState(run_dir=args.report)
            server = viewing.enter_context(serve_viewer(view, args.viewer, "--viewer"))
            say(f"live viewer at {server.url}")
        with ExitStack() as stack:
            if args.no_embedded:
                session = stack.enter_context(open_session(bus_config(args)))
                say(f"waiting for the services ({', '.join(wiring.required_nodes(cfg))})")
                wiring.wait_for_services(session, cfg, args.wait)
            else:
                say("starting the twin and the services in this process …")
                system, cfg = start_embedded(stack, cfg, args.robot, tuple(args.listen), **embedded)
                assert system.tree_session is not None
                session = system.tree_session
                say(f"up in {time.monotonic() - t0:.1f} s: {', '.join(system.nodes)}")
            info = _describe(cfg, None if args.no_embedded else system)
            result = wiring.run_tree(
                session, cfg, args.report, progress, title=title, viewer=view, run_info=info
            )
        print_outcome(result)
        if view is not None and server is not None and not result.interrupted:
            if result.run_file is not None and result.run_file.is_file():
                view.finish(result.run_file)
            else:
                view.end_live(result.verdict or result.status)
            say(
                f"the run is over; the viewer stays at {server.url} as a recorded run — "
                "Ctrl-C stops it"
            )
            wait_for_interrupt()
    return exit_status(result)


def _describe(cfg: AppConfig, system: Any) -> dict[str, Any]:
    """The report's account of the run: the twin's scene and seed when it runs here."""
    from behaviours.report import describe_run

    scene = getattr(getattr(system, "twin", None), "scene", None)
    if scene is None:
        replay = getattr(system, "replay", None)
        return describe_run(cfg, replay=None if replay is None else str(replay))
    return describe_run(cfg, str(getattr(scene, "name", "")), getattr(scene, "seed", None))


def print_outcome(result: RunResult) -> None:
    """The run's verdict, metrics, report and run file on stdout."""
    m = result.metrics
    print(f"verdict: {result.verdict or result.status}")
    if m.get("ground_truth"):
        print(
            f"segmented {m['segmented']} of {counted(m['objects'], 'object')}, "
            f"overlap F {m['overlap_f']:.3f}, "
            f"{pushes_words(m['pushes'], m.get('push_attempts'), m.get('pushes_made'))}, "
            f"{counted(m['questions'], 'question')}, {m['seconds']:.1f} s"
            + (f" and the report {result.report_s:.1f} s" if result.report_s else "")
        )
    else:
        pushes, questions = int(m.get("pushes", 0)), int(m.get("questions", 0))
        print(f"{counted(pushes, 'push')}, {counted(questions, 'question')} (no ground truth)")
    if result.report is not None:
        print(f"report: {result.report}")
    if result.run_file is not None:
        print(f"run: {result.run_file} (replay: interseg viewer --run {result.run_file})")
    sys.stdout.flush()


def exit_status(result: RunResult) -> int:
    """The process's exit code for a run: 130 after Ctrl-C, 1 when it failed (saying why on
    stderr), 0 when it finished."""
    if result.interrupted:
        return 130
    if result.failure:
        print(f"the run failed: {result.failure}", file=sys.stderr)
        return 1
    return 0


def run(args: argparse.Namespace) -> int:
    """Handler of ``interseg explore``."""
    cfg = app_config(args, person=False)
    return execute(
        args,
        cfg,
        "interseg exploration",
        scene_path=None if args.scene is None else str(args.scene),
    )
