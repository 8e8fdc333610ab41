"""The command line of ``interseg eval push``, parsed once into :class:`EvalPushConfig`, and the
push pipeline it sets up (:class:`PushSetup`)."""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from behaviours.commands._common import (
    existing_dir,
    existing_file,
    existing_path,
    path_arg,
    seed,
    whole,
)

if TYPE_CHECKING:  # the parser is built for --help without the push pipeline's libraries
    from behaviours.config import AppConfig
    from manipulation.planner import PushConfig, Workspace
    from manipulation.retry import RetryConfig
    from perception.push.session import PushTrackingConfig

HELP = (
    "Segmentation by pushing, measured in the twin (the paper's Fig. 6 and Table I). Each "
    "object of each scene is pushed, with the push pipeline and --config that 'interseg "
    "explore' uses, and each frame after a push is scored against the twin's ground truth "
    "(segmentation ratio, false-positive rate, relocalisation, and Open3D's coloured ICP from "
    "the same starts). Table I: a descriptor learned after the second push looks for the "
    "object in a similar view, a different view, occluded, and in a scene without it. The "
    "ground truth only picks each trial's object and scores the results. Objects too small to "
    "push on purpose are skipped and listed. The twin runs in lockstep unless --free-running."
)


@dataclass(frozen=True)
class EvalPushConfig:
    """The options of one evaluation run (the command line's, with its defaults).

    Attributes:
        scenes: a folder of scene YAML files, or one file; ``None``: random scenes.
        random: how many random scenes (``None`` with no ``scenes``: 5).
        seed: seed of the first random scene (scene ``i`` uses ``seed + i``).
        objects: objects per random scene.
        pushes: pushes per object (at least 1).
        trials: trials per object (at least 1; later trials turn every object a few degrees).
        max_objects: stop after this many objects (0: no limit).
        models: folder of URDF models (YCB layout); ``None``: the shared data folder.
        config: YAML file of :class:`behaviours.config.AppConfig`; ``None``: its defaults.
        json: where to write the results as JSON; ``None``: not written.
        plot: where to draw Fig. 6 as a PNG; ``None``: next to ``json``.
        scene_camera: use the scenes' own camera instead of the one opposite the arm.
        full_res: analyse every pixel instead of every second one in x and y.
        no_recognition: skip Table I (and the learning of descriptors).
        no_open3d: skip the coloured-ICP comparison.
        open3d_all: compare with Open3D on every push (else the first relocalised one of a
            trial).
        fixed_height: push at 5-8 cm above the table whatever the object's height.
        dump: a folder for overlay images and frames of every push; ``None``: none.
        free_running: the twin's physics runs in real time between moves (else lockstep).
    """

    scenes: Path | None = None
    random: int | None = None
    seed: int = 0
    objects: int = 4
    pushes: int = 3
    trials: int = 2
    max_objects: int = 0
    models: Path | None = None
    config: Path | None = None
    json: Path | None = None
    plot: Path | None = None
    scene_camera: bool = False
    full_res: bool = False
    no_recognition: bool = False
    no_open3d: bool = False
    open3d_all: bool = False
    fixed_height: bool = False
    dump: Path | None = None
    free_running: bool = False

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> EvalPushConfig:
        """The options of parsed arguments (those :func:`register` defines)."""
        names = [f.name for f in dataclasses.fields(cls)]
        return cls(**{n: getattr(args, n) for n in names if hasattr(args, n)})


def register(sub: Any, run: Any) -> None:
    """Add the ``eval push`` command, handled by ``run``."""
    p: argparse.ArgumentParser = sub.add_parser(
        "eval push",
        help="measure segmentation by pushing in the twin (paper Fig. 6 and Table I)",
        description=HELP,
    )
    _add_scene_args(p)
    _add_config_and_output_args(p)
    _add_switches(p)
    p.set_defaults(func=run)


def _add_scene_args(p: argparse.ArgumentParser) -> None:
    """Which scenes, objects, pushes and trials (defaults: :class:`EvalPushConfig`'s)."""
    d = EvalPushConfig()
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--scenes",
        type=existing_path,
        help="folder of scene YAML files, or one file (default: random)",
    )
    src.add_argument(
        "--random", type=whole(1), metavar="N", help="N random scenes (default: 5 without --scenes)"
    )
    p.add_argument(
        "--seed", type=seed, default=d.seed, help="seed of the first random scene (default: 0)"
    )
    p.add_argument(
        "--objects",
        type=whole(1, 12),
        default=d.objects,
        help="objects per random scene (default: 4)",
    )
    p.add_argument(
        "--pushes", type=whole(1), default=d.pushes, help="pushes per object (default: 3)"
    )
    p.add_argument(
        "--trials", type=whole(1), default=d.trials, help="trials per object (default: 2)"
    )
    p.add_argument(
        "--max-objects",
        type=whole(0),
        default=d.max_objects,
        help="stop after this many objects (default: 0, no limit)",
    )
    p.add_argument(
        "--models",
        type=existing_dir,
        help="folder of URDF models, YCB layout (default: ycb/ in $INTERSEG_DATA, else in "
        "../shared/data beside the repository, when it exists)",
    )


def _add_config_and_output_args(p: argparse.ArgumentParser) -> None:
    """The configuration file and where the results and the plot go."""
    p.add_argument(
        "--config",
        type=existing_file,
        help="the application's YAML configuration (docs/config.md): its workspace, "
        "perception.tracking, manipulation.planner and .retry and sim sections, the ones "
        "'interseg explore' uses (default: the built-in defaults)",
    )
    p.add_argument("--json", type=path_arg, help="write the results as JSON here (default: not)")
    p.add_argument(
        "--plot", type=path_arg, help="draw Fig. 6 as a PNG here (default: next to --json)"
    )


def _add_switches(p: argparse.ArgumentParser) -> None:
    """What is measured and how the twin runs (each off by default)."""
    flags = (
        ("--scene-camera", "use the scenes' own camera (default: the camera opposite the arm)"),
        ("--full-res", "analyse every pixel (default: every second one in x and y)"),
        ("--no-recognition", "skip Table I (default: measured)"),
        ("--no-open3d", "skip the coloured-ICP comparison (default: compared)"),
        (
            "--open3d-all",
            "compare with Open3D on every push (default: the first relocalised push of a trial)",
        ),
        (
            "--fixed-height",
            "push 5-8 cm above the table whatever the object's height (default: lower for a "
            "low object, its middle)",
        ),
    )
    for flag, text in flags:
        p.add_argument(flag, action="store_true", help=text)
    p.add_argument(
        "--dump",
        type=path_arg,
        help="write overlay images and frames of every push here (default: not)",
    )
    p.add_argument(
        "--free-running",
        action="store_true",
        help="let the twin's physics run in real time between moves, as on the robot (default: "
        "lockstep, simulated time passes only during moves and settling, so a run replays "
        "exactly whatever the machine's load)",
    )


@dataclass(frozen=True)
class PushSetup:
    """The push pipeline of an evaluation: the application's configuration (``--config``)
    with the options that change it.

    Attributes:
        tracking: the tracking sessions' settings (no learning with ``no_recognition``,
            every pixel with ``full_res``).
        retry: the push retry policy.
        workspace: where the hand may go, its floor on the twin's table top.
        planner: the planner's settings (the configured push distance; ``fixed_height``:
            the TCP at 5-8 cm whatever the object's height).
    """

    tracking: PushTrackingConfig
    retry: RetryConfig
    workspace: Workspace
    planner: PushConfig

    @classmethod
    def of(cls, cfg: AppConfig, options: EvalPushConfig, table_top_z_m: float) -> PushSetup:
        """The setup of ``cfg`` as ``options`` change it, on a table at ``table_top_z_m``."""
        from manipulation.planner import Workspace

        tracking = cfg.perception.tracking
        if options.no_recognition:
            tracking = dataclasses.replace(tracking, learn=False)
        if options.full_res:
            tracking = dataclasses.replace(tracking, pixel_stride=1)
        lo, hi = cfg.workspace.on_table(table_top_z_m).arrays()
        planner = dataclasses.replace(
            cfg.manipulation.planner, push_distance_m=cfg.workspace.push_distance_m
        )
        if options.fixed_height:
            planner = dataclasses.replace(planner, tip_height_fraction=None)
        return cls(tracking, cfg.manipulation.retry, Workspace(lo, hi), planner)
