"""The ``interseg`` command line.

Each sub-command lives in a module of :mod:`behaviours.commands` that exposes
``register(subparsers)``; this module lists them in :data:`COMMANDS` (name, module, one-line
help) and imports only the module of the command being run, so ``interseg --help`` and the
light commands start without loading what the heavy ones need (scipy, scikit-learn, Open3D).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence
from typing import Any

from behaviours.signals import sigterm_interrupts, what_interrupted
from bus.errors import IntersegError

log = logging.getLogger(__name__)


class _VersionAction(argparse.Action):
    """``--version``: looks the version up only when asked (importlib.metadata is slow)."""

    def __call__(self, parser: argparse.ArgumentParser, *args: object, **kw: object) -> None:
        print(f"interseg {_version()}")
        parser.exit()


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("interseg")
    except Exception:
        return "0.0.0+checkout"


#: The one way each kind of value is written in the help and usage lines, by the option's
#: name (its ``dest``): an option that names no metavar of its own gets this one, not
#: argparse's upper-cased name (``--config CONFIG`` in one command, ``--config FILE`` in another).
METAVARS: dict[str, str] = {
    **dict.fromkeys(("config", "json", "log", "zenoh_config", "scene", "calibration"), "FILE"),
    **dict.fromkeys(("plot",), "FILE.png"),
    **dict.fromkeys(("scenes", "replay", "run", "out", "base_pose"), "PATH"),
    **dict.fromkeys(("report", "models", "dump", "images", "speech_out"), "DIR"),
    **dict.fromkeys(
        ("pushes", "questions", "trials", "objects", "max_objects", "splits", "train"), "N"
    ),
    **dict.fromkeys(("max_questions", "random", "num_disparities", "width", "height"), "N"),
    **dict.fromkeys(("seconds", "timeout", "wait", "word_delay"), "SECONDS"),
    **dict.fromkeys(("seed",), "K"),
    **dict.fromkeys(("port", "viewer"), "PORT"),
    **dict.fromkeys(("fps",), "HZ"),
    **dict.fromkeys(("robot", "interact", "arm_id"), "NAME"),
    **dict.fromkeys(("rendezvous", "connect", "listen"), "ENDPOINT"),
    **dict.fromkeys(("host", "ft_host"), "HOST"),
    **dict.fromkeys(("intrinsics",), "FX,FY,CX,CY"),
    **dict.fromkeys(("left", "right"), "SOURCE"),
    **dict.fromkeys(("serial",), "SERIAL"),
    **dict.fromkeys(("counts_per_force", "counts_per_torque"), "COUNTS"),
}


class _HelpFormatter(argparse.HelpFormatter):
    """Help in one style: each option's value written as :data:`METAVARS` says, and its
    default shown — ``(default: X)`` added to a help text that names none, for an option
    whose default is a value (an option without one says in its own words what happens)."""

    def _get_default_metavar_for_optional(self, action: argparse.Action) -> str:
        return METAVARS.get(action.dest, action.dest.upper())

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        takes_value = action.nargs != 0 and action.option_strings
        default = action.default
        if (
            takes_value
            and "default" not in text
            and default not in (None, argparse.SUPPRESS, "", [])
            and "%(default)" not in text
        ):
            text += " (default: %(default)s)"
        return text


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors name the full sub-command they belong to: the deepest
    parser that parsed the arguments is kept in the namespace (``_interseg_parser``), and an
    argument none of them knew is refused by it, with its usage, not by the top level's."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        ns, extras = super().parse_known_args(args, namespace)
        if getattr(ns, PARSER_ATTR, None) is None:  # the innermost sub-command returns first
            setattr(ns, PARSER_ATTR, self)
        return ns, extras

    def parse_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> argparse.Namespace:
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            getattr(ns, PARSER_ATTR, self).error(f"unrecognized arguments: {' '.join(extras)}")
        return ns


#: The namespace attribute holding the parser of the sub-command run.
PARSER_ATTR = "_interseg_parser"


def command_name(args: argparse.Namespace) -> str:
    """The full sub-command ``args`` were parsed for, as its errors name it:
    ``interseg scene random``."""
    parser = getattr(args, PARSER_ATTR, None)
    if isinstance(parser, argparse.ArgumentParser):
        return parser.prog
    return f"interseg {getattr(args, 'command', '')}".strip()


#: Every command: name → (its module in behaviours.commands, its one-line help, as the module
#: registers it — tests/behaviours/test_cli_platform.py checks the two agree).
COMMANDS: dict[str, tuple[str, str]] = {
    "ask": ("ask", "segment a recorded frame by talking with a person (typed or --voice)"),
    "capture": (
        "capture",
        "capture one frame (twin or recording) as rgb.png, depth.png, cloud.ply …",
    ),
    "eval": (
        "eval",
        "score segmentation (before/after questions, DBSCAN baseline) on labelled data",
    ),
    "eval explore": (
        "eval_explore",
        "measure the exploration run (interseg explore) over many twin scenes",
    ),
    "eval push": (
        "eval_push",
        "measure segmentation by pushing in the twin (paper Fig. 6 and Table I)",
    ),
    "explore": (
        "explore",
        "autonomous exploration run on the twin: push until every object is segmented",
    ),
    "ranker": ("ranker", "train or evaluate the segment-uncertainty ranker"),
    "scene": ("scene", "make twin scene files"),
    "segment": (
        "segment",
        "segment a .pcd or an RGB-D frame: labels.png, segments.json, overlay.png",
    ),
    "serve": ("serve", "run one node (driver, twin or service) on the bus"),
    "session": (
        "session",
        "human-in-the-loop session: the robot asks you about what it is unsure of",
    ),
    "tree": ("tree", "draw the behaviour tree (ascii, unicode, dot, svg, png)"),
    "viewer": ("viewer", "watch the tree live, or step through a recorded run, in a browser"),
}


def build_parser(command: str | None = "") -> argparse.ArgumentParser:
    """The argument parser: every command's full options when ``command`` is ``""``;
    otherwise only ``command``'s (the others listed by name and help, their modules not
    imported; ``None``: none's)."""
    parser = _Parser(
        prog="interseg",
        description="Find and segment unknown objects on a table; ask a person or push to "
        "resolve what the camera alone cannot.",
    )
    parser.add_argument(
        "--version", action=_VersionAction, nargs=0, help="show the version and exit"
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, (module_name, help_text) in COMMANDS.items():
        if command not in ("", name):
            sub.add_parser(name, help=help_text, add_help=False)
            continue
        try:
            module = importlib.import_module(f"behaviours.commands.{module_name}")
        except Exception as exc:
            print(
                f"interseg: command module {module_name!r} failed to load: {exc}", file=sys.stderr
            )
            sub.add_parser(name, help=help_text, add_help=False)
            continue
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def _command_of(argv: list[str]) -> str | None:
    """The command word of ``argv`` (the first word not an option), if it names one."""
    word = next((w for w in argv if not w.startswith("-")), None)
    return word if word in COMMANDS else None


def _one_line(exc: BaseException) -> str:
    """An error's message on one line (zenoh's and YAML's span several)."""
    return " ".join(str(exc).split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # `interseg eval push …` and `eval explore …` are commands of their own (different
    # options from `eval DATA`), named by two words.
    for i, word in enumerate(argv):
        if not word.startswith("-"):
            if word == "eval" and argv[i + 1 : i + 2] in (["push"], ["explore"]):
                argv[i : i + 2] = [f"eval {argv[i + 1]}"]
            break
    parser = build_parser(_command_of(argv))
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(int(args.verbose), 2)
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        with sigterm_interrupts():
            code = args.func(args)
    except IntersegError as exc:
        print(f"{command_name(args)}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or socket the checks before the work could not foresee
        log.debug("%s failed", args.command, exc_info=True)
        print(f"{command_name(args)}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"{command_name(args)}: interrupted ({what_interrupted(exc)})", file=sys.stderr)
        return 130
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
