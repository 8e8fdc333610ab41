"""The one place that chooses sim or real drivers and starts the services.

* :func:`serve_perception`, :func:`serve_manipulation`, :func:`serve_dialog`: a service node
  on a session (``interseg serve …`` calls them, and so does the embedded mode).
* :class:`Embedded`: everything in one process — the twin (or a replay head), the driver node,
  the sim node and every service — each on its own zenoh session, linked on loopback
  (:func:`bus.session.open_loopback_group`); its ``tree_session`` is for the tree.
* :func:`wait_for_services`: the distributed mode waits for the nodes the tree calls.
* :func:`run_tree` (with :class:`RunResult`, :func:`required_nodes` and
  :func:`ground_truth_objects`) is :mod:`behaviours.tree_run`'s, exported here too: the run
  of the tree on the nodes started here.
"""

from __future__ import annotations

import logging
import sys
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import zenoh

from behaviours.config import (
    AppConfig,
    DialogSection,
    ManipulationSection,
    PerceptionSection,
    WorkspaceConfig,
)
from behaviours.tree_run import RunResult, ground_truth_objects, required_nodes, run_tree
from bus.keys import DEFAULT_ROBOT, Node
from bus.node import NodeHandle, wait_for
from bus.session import BusConfig, free_loopback_endpoint, open_loopback_group, open_session

__all__ = [
    "Embedded",
    "RunResult",
    "Services",
    "ground_truth_objects",
    "required_nodes",
    "run_tree",
    "serve_dialog",
    "serve_manipulation",
    "serve_perception",
    "wait_for_services",
]

log = logging.getLogger(__name__)


class Services:
    """Node handles (and other closeables) of running services; close them all at once."""

    def __init__(self) -> None:
        self._stack = ExitStack()
        self.nodes: list[str] = []

    def add(self, thing: Any, node: str | None = None) -> Any:
        """Close ``thing`` (a context manager or something with ``close()``) with the rest."""
        if hasattr(thing, "__exit__"):
            self._stack.enter_context(thing)
        else:
            self._stack.callback(thing.close)
        if node:
            self.nodes.append(node)
        return thing

    def close(self) -> None:
        """Close everything, newest first."""
        self._stack.close()

    def __enter__(self) -> Services:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve_perception(
    session: zenoh.Session, robot: str = DEFAULT_ROBOT, cfg: AppConfig | None = None
) -> Services:
    """Serve the perception the tree uses: ``perception/*`` (segment, rank, resegment,
    analyse, push_track), segmenting and tracking pushes as ``cfg.perception`` says."""
    from perception.service import PerceptionService, run_perception_service

    out = Services()
    node = out.add(NodeHandle(session, Node.PERCEPTION, robot), Node.PERCEPTION.value)
    section = PerceptionSection() if cfg is None else cfg.perception
    run_perception_service(
        node, PerceptionService(push=section.tracking, segment_config=section.segment)
    )
    return out


def serve_manipulation(
    session: zenoh.Session, robot: str = DEFAULT_ROBOT, cfg: AppConfig | None = None
) -> Services:
    """Serve ``manipulation/push`` (through the driver node's ``arm/*`` and ``ft/wrench``),
    planned, timed and tried again as ``cfg.manipulation`` says (a wrench older than
    ``cfg.safety.wrench_max_age_s`` is not reported)."""
    from manipulation.service import run_manipulation_service

    out = Services()
    node = out.add(NodeHandle(session, Node.MANIPULATION, robot), Node.MANIPULATION.value)
    config = (
        ManipulationSection().service_config()
        if cfg is None
        else cfg.manipulation.service_config(cfg.safety.wrench_max_age_s)
    )
    run_manipulation_service(node, config)
    return out


def serve_dialog(
    session: zenoh.Session,
    robot: str = DEFAULT_ROBOT,
    voice: bool = False,
    stdin: TextIO | None = None,
    stdout: TextIO | None = None,
    cfg: AppConfig | None = None,
) -> Services:
    """Serve ``dialog/ask`` with the dialog system: typed on ``stdin``/``stdout`` (robot lines
    printed as ``robot: …``, word by word ``cfg.dialog.word_delay_s`` apart on a terminal;
    scripted input is echoed as ``user: …`` when stdin is not a terminal), or spoken with
    ``voice`` or ``cfg.dialog.voice`` (espeak-ng and pocketsphinx)."""
    from dialog.runner import LineSource, TextChannel, VoiceChannel
    from dialog.service import DialogService
    from dialog.session import DialogSession

    inp = stdin or sys.stdin
    out = stdout or sys.stdout
    channel: Any
    section = DialogSection() if cfg is None else cfg.dialog
    if voice or section.voice:
        from dialog.recognizer import SpeechRecognizer
        from dialog.speech import Microphone, SpeechOutput, Voice

        speech = SpeechRecognizer()
        dsession = DialogSession(speech=speech)
        channel = VoiceChannel(SpeechOutput(Voice()), Microphone(), speech, out)
    else:
        tty = bool(getattr(inp, "isatty", lambda: False)())
        dsession = DialogSession()
        channel = TextChannel(
            out,
            LineSource(inp),
            word_delay_s=section.word_delay_s if tty else 0.0,
            echo_user=not tty,
        )
    services = Services()
    services.add(DialogService(channel, dsession).serve(session, robot), Node.DIALOG.value)
    return services


# ------------------------------------------------------------------------------ embedded


@dataclass
class Embedded:
    """The whole system in this process over loopback zenoh sessions.

    Args:
        scene_path: a twin scene file (default ``sim/scenes/default.yaml``).
        replay: recorded frames (a ``.pcd``, an RGB-D folder…) instead of the twin: no arm,
            no pushes, no ground-truth node.
        person: start the dialog service (a person is in the loop).
        voice: the dialog speaks and listens.
        robot: the ``<robot>`` key segment.
        stdin, stdout: the person's terminal (default: this process's).
        listen: extra endpoints the in-process bus listens on (so `interseg viewer
            --connect …` or other nodes can join it).
        config: the application's configuration; the twin and the services take their
            sections of it (``sim``, ``perception``, ``manipulation``, ``dialog``). None: the
            defaults.
    """

    scene_path: str | None = None
    replay: str | None = None
    person: bool = False
    voice: bool = False
    robot: str = DEFAULT_ROBOT
    stdin: TextIO | None = None
    stdout: TextIO | None = None
    listen: tuple[str, ...] = ()
    config: AppConfig | None = None

    def __post_init__(self) -> None:
        self._stack = ExitStack()
        self.twin: Any = None
        self.tree_session: zenoh.Session | None = None
        self.nodes: list[str] = []

    def __enter__(self) -> Embedded:
        try:
            self._start()
        except BaseException:
            self._stack.close()
            raise
        return self

    def _start(self) -> None:
        from hw.node import DriverNode

        sessions = _loopback_group(6, self.robot, self.listen)
        for s in sessions:
            self._stack.callback(_close_session, s)
        s_driver, s_sim, s_perc, s_manip, s_dialog, s_tree = sessions
        if self.replay:
            from hw.replay import ReplayHead, list_frames

            head = ReplayHead(list_frames(self.replay))
            self._stack.enter_context(DriverNode(s_driver, head=head, robot=self.robot))
            self.nodes = [Node.HEAD.value]
        else:
            from sim.node import serve_sim
            from sim.scene_file import load_scene
            from sim.twin import Twin

            path = self.scene_path or str(
                Path(__file__).resolve().parent.parent / "sim" / "scenes" / "default.yaml"
            )
            twin = Twin(load_scene(path), config=None if self.config is None else self.config.sim)
            self._stack.callback(twin.close)
            twin.start()
            self.twin = twin
            self._stack.enter_context(
                DriverNode(s_driver, head=twin.head, arms=[twin.arm], ft=twin.ft, robot=self.robot)
            )
            sim = self._stack.enter_context(NodeHandle(s_sim, Node.SIM, self.robot))
            serve_sim(sim, twin)
            self._stack.enter_context(serve_manipulation(s_manip, self.robot, self.config))
            self.nodes = [
                Node.HEAD.value,
                Node.ARM.value,
                Node.FT.value,
                Node.SIM.value,
                Node.MANIPULATION.value,
            ]
        perc = self._stack.enter_context(serve_perception(s_perc, self.robot, self.config))
        self.nodes += perc.nodes
        if self.person:
            self._stack.enter_context(
                serve_dialog(s_dialog, self.robot, self.voice, self.stdin, self.stdout, self.config)
            )
            self.nodes.append(Node.DIALOG.value)
        self.tree_session = s_tree

    def workspace(self, d: WorkspaceConfig | None = None) -> WorkspaceConfig:
        """The push workspace ``d`` moved onto the twin's table top."""
        d = d or WorkspaceConfig()
        if self.twin is None:
            return d
        return d.on_table(float(self.twin.config.table_top_z_m))

    def __exit__(self, *exc: object) -> None:
        self._stack.close()


def _loopback_group(n: int, robot: str, listen: tuple[str, ...]) -> list[zenoh.Session]:
    """``n`` sessions linked on loopback; the first also listens on ``listen``."""
    if not listen:
        return open_loopback_group(n, robot)
    hub_ep = free_loopback_endpoint()
    hub = open_session(BusConfig(listen=(hub_ep, *listen), robot=robot))
    others = [
        open_session(BusConfig(connect=(hub_ep,), listen=("tcp/127.0.0.1:0",), robot=robot))
        for _ in range(n - 1)
    ]
    return [hub, *others]


def _close_session(s: zenoh.Session) -> None:
    try:
        s.close()  # type: ignore[no-untyped-call]
    except Exception:
        log.debug("session close failed", exc_info=True)


def wait_for_services(session: zenoh.Session, cfg: AppConfig, timeout_s: float) -> None:
    """Wait until every node the tree needs is on the bus (distributed mode).

    Raises:
        ServiceUnavailable: naming the missing nodes.
    """
    wait_for(session, required_nodes(cfg), timeout_s, cfg.robot)
