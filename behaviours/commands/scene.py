"""``interseg scene``: make twin scene files."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from behaviours.commands._common import existing_dir, number, output_file, path_arg, seed, whole
from bus.errors import InputError
from sim.random_scenes import DEFAULT_GAP_M


def register(sub: Any) -> None:
    """Add the ``scene`` command and its ``random`` sub-command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "scene",
        help="make twin scene files",
        description="Make scene files (YAML) for the pybullet twin.",
    )
    scene_sub = p.add_subparsers(dest="scene_command", metavar="SUBCOMMAND")
    scene_sub.required = True
    r = scene_sub.add_parser(
        "random",
        help="a random scene of touching or nearly touching objects in the camera's view",
        description="Write a random scene: objects side by side, touching or a few mm apart "
        "(the hard cases of the papers; --gap-cm for wider gaps), all in the default camera's "
        "view. With --models DIR every URDF in DIR is used, as modelled: sizes from its own "
        "bounds, a colour for a model without one, a mass from its volume for a model without "
        "a real one. Without --models: pybullet_data cubes and, when $INTERSEG_DATA/ycb exists, "
        "some of its boxes and cans.",
    )
    add_random_args(r)
    r.add_argument(
        "--out",
        type=path_arg,
        metavar="FILE",
        help="write here instead of stdout (default: stdout)",
    )
    r.set_defaults(func=run_random)


def add_random_args(p: argparse.ArgumentParser | argparse._ArgumentGroup, objects: int = 3) -> None:
    """Add the options of a random scene: ``--objects``, ``--seed``, ``--models``,
    ``--gap-cm``."""
    p.add_argument(
        "--objects",
        type=whole(1, 12),
        default=objects,
        metavar="N",
        help=f"how many (default: {objects})",
    )
    p.add_argument("--seed", type=seed, default=0, metavar="K", help="random seed (default: 0)")
    p.add_argument(
        "--models",
        type=existing_dir,
        metavar="DIR",
        help="folder of URDFs: every *.urdf directly in it (default: pybullet_data cubes and, "
        "when $INTERSEG_DATA/ycb exists, YCB models)",
    )
    p.add_argument(
        "--gap-cm",
        type=number(0, 10, unit="centimetres"),
        nargs=2,
        default=[100 * g for g in DEFAULT_GAP_M],
        metavar=("MIN", "MAX"),
        help="gap between an object and the one it is put against, centimetres, drawn "
        "uniformly (default: %(default)s)",
    )


def gap_m(args: argparse.Namespace) -> tuple[float, float]:
    """``--gap-cm`` in metres.

    Raises:
        InputError: MIN is above MAX (naming the flag).
    """
    lo, hi = args.gap_cm
    if lo > hi:
        raise InputError(f"--gap-cm {lo:g} {hi:g}: MIN must not be above MAX")
    return (float(lo) / 100.0, float(hi) / 100.0)


def run_random(args: argparse.Namespace) -> int:
    """Write (or print) a random scene."""
    from sim.random_scenes import random_scene
    from sim.scene_file import scene_to_yaml

    gap = gap_m(args)
    if args.out is not None:
        output_file(args.out, "--out")  # before the work, naming the flag
    scene = random_scene(args.objects, args.seed, models_dir=args.models, gap_m=gap)
    text = scene_to_yaml(scene)
    if args.out is None:
        sys.stdout.write(text)
        return 0
    try:
        args.out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"--out {args.out}: cannot be written: {exc.strerror or exc}") from exc
    print(args.out)
    return 0
