"""``interseg tree``: draw the behaviour tree's structure (no service needed)."""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from behaviours.commands._common import existing_file, output_file, path_arg
from behaviours.config import load_config
from behaviours.tree_drawing import dot_tree, text_legend, text_tree
from behaviours.trees import draw_root
from bus.errors import ConfigError, InputError

FORMATS = ("ascii", "unicode", "dot", "svg", "png")


def register(sub: Any) -> None:
    """Add the ``tree`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "tree",
        help="draw the behaviour tree (ascii, unicode, dot, svg, png)",
        description="Print or draw the tree that `interseg explore` and `interseg session` run. "
        "svg and png need graphviz's `dot`.",
    )
    p.add_argument(
        "--format", choices=FORMATS, default="ascii", help="output format (default: %(default)s)"
    )
    p.add_argument(
        "--out",
        type=path_arg,
        metavar="FILE",
        help="write to this file (default: stdout; png needs it)",
    )
    p.add_argument(
        "--config",
        type=existing_file,
        metavar="FILE",
        help="the YAML configuration `explore` and `session` take (docs/config.md); its "
        "timeouts.retries changes the tree (default: the built-in defaults)",
    )
    p.add_argument(
        "--person",
        action="store_true",
        help="the tree of `interseg session`, with a person to ask (default: `explore`'s)",
    )
    p.set_defaults(func=run)


def tree_title(person: bool) -> str:
    """The drawing's title."""
    run = "interseg session (with a person)" if person else "interseg explore (no person)"
    return f"interseg: the behaviour tree of {run}"


def render(fmt: str, person: bool = False, config: Path | None = None) -> bytes:
    """The tree in ``fmt``.

    Raises:
        ConfigError: an unknown format, or graphviz is missing for svg/png.
    """
    cfg = dataclasses.replace(load_config(config), person=person)
    root = draw_root(cfg)  # the run's tree, as plain nodes: py_trees is not imported
    if fmt in ("ascii", "unicode"):
        uni = fmt == "unicode"
        return (text_tree(root, uni) + "\n\n" + text_legend(uni) + "\n").encode()
    if fmt not in FORMATS:
        raise ConfigError(f"unknown format {fmt!r}; use one of {', '.join(FORMATS)}")
    dot = dot_tree(root, tree_title(person))
    if fmt == "dot":
        return dot.encode()
    exe = shutil.which("dot")
    if exe is None:
        raise ConfigError(
            f"--format {fmt} needs graphviz's `dot` (Debian: apt-get install graphviz); "
            "--format dot writes the source"
        )
    try:
        done = subprocess.run(
            [exe, f"-T{fmt}"], input=dot.encode(), capture_output=True, check=True, timeout=60
        )
    except subprocess.CalledProcessError as exc:
        raise ConfigError(f"graphviz failed: {exc.stderr.decode(errors='replace')}") from exc
    return bytes(done.stdout)


def run(args: argparse.Namespace) -> int:
    """Handler of ``interseg tree``."""
    if args.out is not None:
        output_file(args.out, "--out", make_folder=False)
    data = render(args.format, args.person, args.config)
    if args.out is not None:
        try:
            args.out.write_bytes(data)
        except OSError as exc:
            raise InputError(f"--out {args.out}: cannot write: {exc.strerror or exc}") from exc
        print(f"wrote {args.out} ({len(data)} bytes)", file=sys.stderr)
        return 0
    if args.format == "png":
        raise ConfigError("--format png needs --out FILE")
    sys.stdout.buffer.write(data)
    sys.stdout.flush()
    return 0
