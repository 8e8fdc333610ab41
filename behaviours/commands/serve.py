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
    intrinsics_text,
    port,
    positive_seconds,
    wait_for_interrupt,
)
from bus.errors import ConfigError, InputError
from bus.session import open_session

log = logging.getLogger(__name__)

NODES = ("sim", "replay", "head", "arm", "ft", "perception", "manipulation", "dialog")


def register(sub: Any) -> None:
    """Add the ``serve`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "serve",
        help="run one node (driver, twin or service) on the bus",
        description="Run one node of interseg until Ctrl-C: the twin (sim), a replay head, a "
        "real head/arm/force-torque driver, or the perception, manipulation or dialog "
        "service. Nodes find each other on the bus (see --connect/--listen).",
    )
    p.add_argument("node", choices=NODES, help="which node to run")
    p.add_argument("paths", nargs="*", type=Path, help="recordings for `serve replay`")
    p.add_argument("--scene", type=Path, help="scene YAML for `serve sim`")
    p.add_argument("--gui", action="store_true", help="show the pybullet GUI (`serve sim`)")
    p.add_argument(
        "--intrinsics",
        type=intrinsics_text,
        help="fx,fy,cx,cy for RGB-D recordings (`serve replay`)",
    )
    p.add_argument(
        "--driver", help="device driver: head: stereo|realsense|replay, ft: netft, arm: panda"
    )
    p.add_argument("--calibration", type=Path, help="stereo calibration file (head stereo)")
    p.add_argument("--left", help="left camera: device index, video file or image pattern")
    p.add_argument("--right", help="right camera (omit with --side-by-side)")
    p.add_argument("--side-by-side", action="store_true", help="one stream holding both views")
    p.add_argument("--host", help="device address (netft, panda)")
    p.add_argument("--port", type=port, help="device port (netft; default 49152)")
    p.add_argument("--counts-per-force", type=float, help="Net F/T counts per newton")
    p.add_argument("--counts-per-torque", type=float, help="Net F/T counts per newton-metre")
    p.add_argument(
        "--timeout", type=positive_seconds, help="seconds before a silent device is an error"
    )
    p.add_argument("--device-bias", action="store_true", help="Net F/T: bias on the box")
    p.add_argument("--loop", action="store_true", help="stereo recordings: start over at the end")
    p.add_argument("--num-disparities", type=int, help="stereo: SGBM disparity range (x16)")
    p.add_argument("--serial", default="", help="realsense: camera serial number")
    p.add_argument("--width", type=int, default=640, help="realsense: image width")
    p.add_argument("--height", type=int, default=480, help="realsense: image height")
    p.add_argument("--fps", type=int, default=30, help="realsense: frame rate")
    p.add_argument("--arm-id", default="arm0", help="panda: the arm's name on the bus")
    p.add_argument(
        "--base-pose",
        help="panda: T_world_base as 16 comma-separated numbers (row-major) or a .json/.npy file",
    )
    p.add_argument("--ft-host", help="panda: a Net F/T wrist sensor for guarded moves")
    p.add_argument(
        "--config",
        type=Path,
        help="the application's YAML configuration (behaviours.config.AppConfig, docs/config.md): "
        "sim, perception, manipulation and dialog take their section of it (default: the "
        "built-in defaults)",
    )
    add_bus_args(p)
    p.set_defaults(func=run)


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
        if args.driver != "netft":
            raise ConfigError("serve ft needs --driver netft")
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
        if not args.host:
            raise ConfigError("serve ft --driver netft needs --host")
        return DriverNode(session, ft=netft.open_netft(args.host, **kwargs), robot=args.robot)
    if args.node == "arm":
        if args.driver != "panda":
            raise ConfigError("serve arm needs --driver panda")
        if not args.host:
            raise ConfigError("serve arm --driver panda needs --host")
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
