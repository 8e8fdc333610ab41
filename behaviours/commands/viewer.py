"""``interseg viewer``: the tree, live or from a recorded run, in a browser on 127.0.0.1."""

from __future__ import annotations

import argparse
import sys
import threading
import time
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
from bus.wording import counted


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
                f"interseg viewer: {path} ({counted(n, 'tick')}) at {server.url}; Ctrl-C stops",
                file=sys.stderr,
            )
            if args.open:
                webbrowser.open(server.url)
            wait_for_interrupt()
        return 0
    state = ViewerState()
    url = ""
    where = ", ".join(args.connect) or args.rendezvous
    waiting = f"waiting for a tree at {where} (nothing received yet)"
    state.set_waiting(waiting)

    def on_snapshot(snap: TreeSnapshot) -> None:
        first = state.waiting != ""
        was_live = state.mode == "live"
        state.feed(snap.data)
        if first:
            print(f"interseg viewer: receiving the tree from {where}", file=sys.stderr)
        if was_live and state.mode == "run":
            print(
                f"interseg viewer: the run is over ({counted(len(state.ticks()), 'tick')} "
                f"received); the page stays at {url} as a recorded run — Ctrl-C stops it",
                file=sys.stderr,
            )

    with open_session(bus_config(args)) as session:
        sub = Subscription(
            session, key(Node.TREE, "snapshot", args.robot), TreeSnapshot, on_snapshot
        )
        stop = threading.Event()
        watch = threading.Thread(
            target=_watch_link,
            args=(session, state, args.connect, waiting, stop),
            name="viewer-link",
            daemon=True,
        )
        try:
            with serve_viewer(state, args.port, "--port") as server:
                url = server.url
                print(
                    f"interseg viewer: live at {server.url} (tree/snapshot of robot "
                    f"{args.robot!r}); {waiting}; Ctrl-C stops",
                    file=sys.stderr,
                )
                watch.start()
                if args.open:
                    webbrowser.open(server.url)
                wait_for_interrupt()
        finally:
            stop.set()
            sub.close()
    return 0


#: How long a --connect endpoint may take to answer before the viewer says it cannot reach
#: it (a loopback or LAN link comes up in well under a second).
REACH_S = 2.0


def _watch_link(
    session: Any, state: Any, connect: list[str], waiting: str, stop: threading.Event
) -> None:
    """Until a tick comes: say (terminal and page) when the ``connect`` endpoints have not
    answered after :data:`REACH_S`, and again when they do."""
    from bus.session import linked

    if not connect:  # at the rendezvous (or listening): nobody may have come yet, no fault
        return
    t0, unreachable = time.monotonic(), False
    while not stop.wait(0.25) and state.waiting:
        up = linked(session)
        if not up and not unreachable and time.monotonic() - t0 >= REACH_S:
            unreachable = True
            text = (
                f"cannot reach {', '.join(connect)}: zenoh has no link to a peer or router "
                f"there (nothing listening?); still trying — {waiting}"
            )
            state.set_waiting(text)  # the page first: who reads the line finds it there
            print(f"interseg viewer: {text}", file=sys.stderr)
        elif up and unreachable:
            unreachable = False
            state.set_waiting(waiting)
            print(f"interseg viewer: reached {', '.join(connect)}; {waiting}", file=sys.stderr)
