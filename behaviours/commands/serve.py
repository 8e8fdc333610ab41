"""``interseg serve NODE``: run one node of the system in this process."""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
from pathlib import Path
from typing import Any

from behaviours.commands._common import (
    add_bus_args,
    bus_config,
    existing_file,
    intrinsics_text,
    number,
    path_arg,
    port,
    positive_seconds,
    wait_for_interrupt,
    whole,
)
from bus.errors import ConfigError, InputError
from bus.session import open_session

log = logging.getLogger(__name__)


def register(sub: Any) -> None:
    """Add the ``serve`` command: one sub-command per node, each with only its own flags."""
    p: argparse.ArgumentParser = sub.add_parser(
        "serve",
        help="run one node (driver, twin or service) on the bus",
        description="Run one node of interseg until Ctrl-C: the twin (sim), a replay head, a "
        "real head/arm/force-torque driver, or the perception, manipulation or dialog "
        "service. Nodes find each other on the bus (see --connect/--listen).",
    )
    nodes = p.add_subparsers(dest="node", metavar="NODE")
    nodes.required = True

    def node(name: str, help_text: str) -> argparse.ArgumentParser:
        q: argparse.ArgumentParser = nodes.add_parser(name, help=help_text, description=help_text)
        q.add_argument(
            "--config",
            type=existing_file,
            help="the application's YAML configuration (docs/config.md): sim, perception, "
            "manipulation and dialog take their section of it (default: the built-in defaults)",
        )
        q.set_defaults(func=run)
        return q

    q = node("sim", "the pybullet twin: head, arm, force-torque sensor and sim/reset")
    q.add_argument(
        "--scene", type=existing_file, help="scene YAML (default: sim/scenes/default.yaml)"
    )
    q.add_argument("--gui", action="store_true", help="show the pybullet GUI")
    add_bus_args(q)

    q = node("replay", "a head that replays recorded frames (.pcd files or RGB-D folders)")
    _add_replay_args(q)
    add_bus_args(q)

    _add_head_args(node("head", "a camera head driver: stereo, realsense or replay"))
    _add_arm_args(node("arm", "an arm driver (Franka Panda)"))
    _add_ft_args(node("ft", "a force-torque sensor driver (ATI Net F/T)"))

    for name, what in (
        ("perception", "the perception service: segment, rank, analyse, push tracking"),
        ("manipulation", "the manipulation service: pushes with retries"),
    ):
        q = node(name, what)
        add_bus_args(q)

    q = node("dialog", "the dialog service: asks the person about segments")
    add_bus_args(q)


def _add_head_args(q: argparse.ArgumentParser) -> None:
    """``serve head``'s flags: the driver, replay's, stereo's and realsense's."""
    q.add_argument(
        "--driver", choices=("stereo", "realsense", "replay"), required=True, help="the driver"
    )
    _add_replay_args(q)
    g = q.add_argument_group("stereo")
    g.add_argument(
        "--calibration",
        type=existing_file,
        help="stereo calibration file (needed with --driver stereo; no default)",
    )
    g.add_argument(
        "--left",
        help="left camera: device index, video file or image pattern (needed with --driver "
        "stereo; no default)",
    )
    g.add_argument("--right", help="right camera (omit with --side-by-side; default: none)")
    g.add_argument("--side-by-side", action="store_true", help="one stream holding both views")
    g.add_argument("--loop", action="store_true", help="recordings: start over at the end")
    g.add_argument(
        "--num-disparities",
        type=whole(1, 32),
        help="SGBM disparity range, in multiples of 16 (default: the stereo config's)",
    )
    g = q.add_argument_group("realsense")
    g.add_argument("--serial", default="", help="camera serial number (default: the first)")
    g.add_argument("--width", type=whole(1, 4096), default=640, help="image width (default: 640)")
    g.add_argument("--height", type=whole(1, 4096), default=480, help="image height (default: 480)")
    g.add_argument("--fps", type=whole(1, 300), default=30, help="frame rate (default: 30)")
    q.add_argument(
        "--timeout",
        type=positive_seconds,
        help="seconds before a silent camera is an error (default: the driver's)",
    )
    add_bus_args(q)


def _add_arm_args(q: argparse.ArgumentParser) -> None:
    """``serve arm``'s flags: the Panda, its pose and its wrist sensor."""
    q.add_argument("--driver", choices=("panda",), required=True, help="the driver")
    q.add_argument("--host", required=True, help="the arm's address")
    q.add_argument("--arm-id", default="arm0", help="the arm's name on the bus (default: arm0)")
    q.add_argument(
        "--base-pose",
        help="T_world_base as 16 comma-separated numbers (row-major) or a .json/.npy file "
        "(default: identity)",
    )
    q.add_argument("--ft-host", help="a Net F/T wrist sensor for guarded moves (default: none)")
    add_bus_args(q)


def _add_ft_args(q: argparse.ArgumentParser) -> None:
    """``serve ft``'s flags: the Net F/T's address, scale and timeout."""
    q.add_argument("--driver", choices=("netft",), required=True, help="the driver")
    q.add_argument("--host", required=True, help="the sensor's address")
    q.add_argument("--port", type=port, help="the sensor's UDP port (default: 49152)")
    q.add_argument(
        "--counts-per-force",
        type=number(0, 1e9, low_open=True),
        help="counts per newton (default: the driver's)",
    )
    q.add_argument(
        "--counts-per-torque",
        type=number(0, 1e9, low_open=True),
        help="counts per newton-metre (default: the driver's)",
    )
    q.add_argument(
        "--timeout",
        type=positive_seconds,
        help="seconds before a silent sensor is an error (default: the driver's)",
    )
    q.add_argument("--device-bias", action="store_true", help="bias on the box")
    add_bus_args(q)


def _add_replay_args(q: argparse.ArgumentParser) -> None:
    q.add_argument("paths", nargs="*", type=path_arg, help="recordings (.pcd or RGB-D folders)")
    q.add_argument(
        "--intrinsics",
        type=intrinsics_text,
        help="fx,fy,cx,cy for RGB-D recordings without intrinsics.json (default: the "
        "recording's intrinsics.json)",
    )


def _device_node(args: argparse.Namespace, session: Any) -> Any:
    from hw.node import DriverNode

    if args.node == "replay" or (args.node == "head" and args.driver == "replay"):
        from hw.replay import Intrinsics, ReplayHead

        if not args.paths:
            raise InputError("serve replay needs at least one PATH (.pcd or RGB-D folder)")
        intr = Intrinsics.parse(args.intrinsics) if args.intrinsics else None
        return DriverNode(session, head=ReplayHead(args.paths, intr), robot=args.robot)
    if args.node == "head":
        return DriverNode(session, head=_open_head(args), robot=args.robot)
    if args.node == "ft":
        from hw import netft

        kwargs: dict[str, Any] = {}
        if args.port:
            kwargs["port"] = args.port
        if args.counts_per_force:
            kwargs["counts_per_force"] = args.counts_per_force
        if args.counts_per_torque:
            kwargs["counts_per_torque"] = args.counts_per_torque
        if args.timeout:
            kwargs["timeout_s"] = args.timeout
        kwargs["device_bias"] = bool(args.device_bias)
        return DriverNode(session, ft=netft.open_netft(args.host, **kwargs), robot=args.robot)
    if args.node == "arm":
        from hw import netft, panda

        ft = netft.open_netft(args.ft_host) if args.ft_host else None
        arm = panda.open_panda(
            args.host, arm_id=args.arm_id, T_world_base=_base_pose(args.base_pose), force_torque=ft
        )
        return DriverNode(session, arms=[arm], ft=ft, robot=args.robot)
    raise ConfigError(f"unknown device node {args.node!r}")


def _base_pose(text: str | None) -> Any:
    import json

    import numpy as np

    if not text:
        return None
    path = Path(text)
    try:
        if path.suffix == ".npy":
            T = np.load(path)
        elif path.suffix == ".json":
            T = np.asarray(json.loads(path.read_text()), dtype=np.float64)
        else:
            T = np.array([float(v) for v in text.split(",")], dtype=np.float64)
        T = np.asarray(T, dtype=np.float64).reshape(4, 4)
    except (OSError, ValueError) as exc:
        raise ConfigError(
            f"--base-pose {text!r}: need 16 numbers or a .json/.npy 4x4 matrix ({exc})"
        ) from exc
    return T


def _open_head(args: argparse.Namespace) -> Any:
    if args.driver == "stereo":
        import dataclasses

        from hw import stereo

        if args.calibration is None or args.left is None:
            raise ConfigError("serve head --driver stereo needs --calibration and --left")
        changes: dict[str, Any] = {"loop": bool(args.loop)}
        if args.num_disparities:
            changes["num_disparities"] = args.num_disparities
        if args.timeout:
            changes["read_timeout_s"] = args.timeout
        cfg = dataclasses.replace(stereo.StereoConfig(), **changes)
        return stereo.open_stereo_head(
            args.calibration, args.left, args.right, side_by_side=args.side_by_side, config=cfg
        )
    if args.driver == "realsense":
        from hw import realsense

        return realsense.open_realsense(
            args.serial,
            width=args.width,
            height=args.height,
            fps=args.fps,
            timeout_s=args.timeout or 5.0,
        )
    raise ConfigError("serve head needs --driver stereo|realsense|replay")


def run(args: argparse.Namespace) -> int:
    """Run the node until interrupted."""
    from behaviours.config import load_config

    # checked first: a bad file starts nothing (without one, each node its own defaults)
    app = None if args.config is None else load_config(args.config)
    cfg = bus_config(args)
    with contextlib.ExitStack() as stack:
        session = open_session(cfg)
        stack.callback(session.close)
        if args.node == "sim":
            from bus.keys import Node
            from bus.node import NodeHandle
            from hw.node import DriverNode
            from sim.node import serve_sim
            from sim.scene import default_scene_path
            from sim.scene_file import load_scene
            from sim.twin import Twin

            scene = load_scene(args.scene if args.scene is not None else default_scene_path())
            twin = stack.enter_context(
                Twin(scene, gui=args.gui, config=None if app is None else app.sim)
            )
            stack.enter_context(
                DriverNode(session, twin.head, [twin.arm], twin.ft, robot=args.robot)
            )
            handle = stack.enter_context(NodeHandle(session, Node.SIM, args.robot))
            serve_sim(handle, twin)
        elif args.node in ("perception", "manipulation", "dialog"):
            from behaviours import wiring

            served = getattr(wiring, f"serve_{args.node}")(session, robot=args.robot, cfg=app)
            if hasattr(served, "close"):
                stack.callback(served.close)
        else:
            node = _device_node(args, session)
            for device in (node.head, node.ft, *node.arms.values()):
                if device is not None and hasattr(device, "close"):
                    stack.callback(device.close)
            stack.callback(node.close)  # runs first: stop serving, then release devices
        print(
            f"interseg serve {args.node}: running on robot {args.robot!r}; Ctrl-C stops",
            file=sys.stderr,
        )
        wait_for_interrupt()
    return 0
