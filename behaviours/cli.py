"""The ``interseg`` command line.

Each sub-command lives in a module of :mod:`behaviours.commands` that exposes
``register(subparsers)``; this module only collects them, so parts of the product can add
commands without touching each other.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys
from collections.abc import Sequence

from bus.errors import IntersegError

log = logging.getLogger(__name__)


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("interseg")
    except Exception:
        return "0.0.0+checkout"


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, every registered command included."""
    parser = argparse.ArgumentParser(
        prog="interseg",
        description="Find and segment unknown objects on a table; ask a person or push to "
        "resolve what the camera alone cannot.",
    )
    parser.add_argument("--version", action="version", version=f"interseg {_version()}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    import behaviours.commands as commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        try:
            module = importlib.import_module(f"behaviours.commands.{info.name}")
        except Exception as exc:
            print(f"interseg: command module {info.name!r} failed to load: {exc}", file=sys.stderr)
            continue
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def _one_line(exc: BaseException) -> str:
    """An error's message on one line (zenoh's and YAML's span several)."""
    return " ".join(str(exc).split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # `interseg eval push …` and `eval explore …` are commands of their own (different
    # options from `eval DATA`).
    for i, word in enumerate(argv):
        if not word.startswith("-"):
            if word == "eval" and argv[i + 1 : i + 2] in (["push"], ["explore"]):
                argv[i : i + 2] = [f"eval-{argv[i + 1]}"]
            break
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(int(args.verbose), 2)
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        code = args.func(args)
    except IntersegError as exc:
        print(f"interseg {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or socket the checks before the work could not foresee
        log.debug("%s failed", args.command, exc_info=True)
        print(f"interseg {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interseg {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
