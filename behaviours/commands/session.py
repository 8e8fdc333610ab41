"""``interseg session``: the same tree with a person in the loop (typed, or spoken)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from behaviours.commands._common import existing_file, existing_path
from behaviours.commands.explore import add_run_args, app_config, execute
from bus.errors import ConfigError

if TYPE_CHECKING:
    from behaviours.config import AppConfig

#: A session's time budget when neither --seconds nor the config file gives one, seconds
#: (longer than an exploration's: a person takes time to answer).
SESSION_SECONDS = 900.0


def _config_sets(path: Path | None, section: str, field: str) -> bool:
    """Whether the config file ``path`` gives ``section.field`` (it has been read and checked
    by :func:`behaviours.config.load_config` already)."""
    if path is None:
        return False
    import yaml

    data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    part = data.get(section) if isinstance(data, dict) else None
    return isinstance(part, dict) and field in part


def register(sub: Any) -> None:
    """Add the ``session`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "session",
        help="human-in-the-loop session: the robot asks you about what it is unsure of",
        description="Look, segment, rank; ask the person about the most doubtful segment and "
        "re-segment with the answer (push instead when they say 'find out yourself' or do not "
        "answer); until the person confirms the scene or the budget is spent. Typed on this "
        "terminal (robot lines are printed as `robot: …`); one utterance per line when stdin is "
        "not a terminal; --voice speaks and listens. Same report as `interseg explore`.",
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--scene", type=existing_file, help="twin scene YAML (default: sim/scenes/default.yaml)"
    )
    src.add_argument(
        "--replay",
        type=existing_path,
        help="recorded frames instead of the twin (.pcd or RGB-D folder; default: the twin)",
    )
    p.add_argument("--voice", action="store_true", help="speak (espeak-ng) and listen (mic)")
    add_run_args(p, "interseg-session", seconds_default=SESSION_SECONDS)
    p.set_defaults(func=run)


def session_config(args: argparse.Namespace) -> AppConfig:
    """The session's configuration: the file and flags as for ``explore``, with a person, a
    time budget of ``SESSION_SECONDS`` unless the file or ``--seconds`` gives one (a person
    answers slower than the arm pushes), and no push on a replay (it has no arm).

    Raises:
        ConfigError: the replay is missing, or ``--pushes`` is given with it.
    """
    cfg = app_config(args, person=True)
    budget = cfg.budget
    if args.seconds is None and not _config_sets(args.config, "budget", "max_seconds"):
        budget = dataclasses.replace(budget, max_seconds=SESSION_SECONDS)
    if args.replay is not None:
        if not args.replay.exists():
            raise ConfigError(f"{args.replay}: no such recording")
        if args.pushes:
            raise ConfigError("--replay has no arm: --pushes cannot be used with it")
        budget = dataclasses.replace(budget, max_pushes=0)
    return dataclasses.replace(cfg, budget=budget)


def run(args: argparse.Namespace) -> int:
    """Handler of ``interseg session``."""
    cfg = session_config(args)
    return execute(
        args,
        cfg,
        "interseg session",
        scene_path=None if args.scene is None else str(args.scene),
        replay=None if args.replay is None else str(args.replay),
        person=True,
        voice=bool(args.voice),
    )
