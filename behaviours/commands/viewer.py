"""``interseg viewer``: the tree, live or from a recorded run, in a browser on 127.0.0.1."""

from __future__ import annotations

import argparse
import sys
import webbrowser
from typing import Any

from behaviours.commands._common import (
    add_bus_args,
    bus_config,
    existing_path,
    port,
    serve_viewer,
    wait_for_interrupt,
)
from bus.keys import Node, key


def register(sub: Any) -> None:
    """Add the ``viewer`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "viewer",
        help="watch the tree live, or step through a recorded run, in a browser",
        description="Serve a page on 127.0.0.1: the tree with status colours and feedback, the "
        "blackboard, the current segmentation, the dialog and the pushes. With --run FILE "
        "(a run.jsonl of `interseg explore`/`session`): a timeline to step and scrub. "
        "Otherwise live from the tree's `tree/snapshot` publications (use --connect to reach "
        "the tree's session, e.g. one started with `interseg explore --listen …`).",
    )
    p.add_argument(
        "--run",
        type=existing_path,
        metavar="PATH",
        help="a recorded run.jsonl, or its folder (default: live, from tree/snapshot)",
    )
    p.add_argument("--port", type=port, default=8765, help="HTTP port (default: %(default)s)")
    p.add_argument("--open", action="store_true", help="open the page in a web browser")
    add_bus_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``interseg viewer``."""
    # the viewer, the recorder and the bus load numpy and zenoh: not for `viewer --help`
    from behaviours.viewer import ViewerState
    from bus.messages import TreeSnapshot
    from bus.node import Subscription
    from bus.session import open_session

    if args.run is not None:
        path = args.run / "run.jsonl" if args.run.is_dir() else args.run
        state = ViewerState.from_run(path)  # InputError: one line naming the file
        with serve_viewer(state, args.port, "--port") as server:
            n = len(state.records or [])
            print(
                f"interseg viewer: {path} ({n} ticks) at {server.url}; Ctrl-C stops",
                file=sys.stderr,
            )
            if args.open:
                webbrowser.open(server.url)
            wait_for_interrupt()
        return 0
    state = ViewerState()
    url = ""

    def on_snapshot(snap: TreeSnapshot) -> None:
        was_live = state.mode == "live"
        state.feed(snap.data)
        if was_live and state.mode == "run":
            print(
                f"interseg viewer: the run is over ({len(state.ticks())} ticks received); the "
                f"page stays at {url} as a recorded run — Ctrl-C stops it",
                file=sys.stderr,
            )

    with open_session(bus_config(args)) as session:
        sub = Subscription(
            session, key(Node.TREE, "snapshot", args.robot), TreeSnapshot, on_snapshot
        )
        try:
            with serve_viewer(state, args.port, "--port") as server:
                url = server.url
                print(
                    f"interseg viewer: live at {server.url} (tree/snapshot of robot "
                    f"{args.robot!r}); Ctrl-C stops",
                    file=sys.stderr,
                )
                if args.open:
                    webbrowser.open(server.url)
                wait_for_interrupt()
        finally:
            sub.close()
    return 0
