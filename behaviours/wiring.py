"""The one place that chooses sim or real drivers and starts the services.

* :func:`serve_perception`, :func:`serve_manipulation`, :func:`serve_dialog`: a service node
  on a session (``interseg serve …`` calls them, and so does the embedded mode).
* :class:`Embedded`: everything in one process — the twin (or a replay head), the driver node,
  the sim node and every service — each on its own zenoh session, linked on loopback
  (:func:`bus.session.open_loopback_group`); its ``tree_session`` is for the tree.
* :func:`run_tree`: builds the tree, records it, publishes its snapshots, ticks it to the end;
  Ctrl-C stops the arm and still saves the run and the report. A node the tree calls that
  leaves the bus for good fails the run; an arm whose push lost the manipulation node or its
  driver is sent home, and so is one whose push the tree gave up in flight (the time budget,
  a lost node), once the manipulation service has ended it (:mod:`behaviours.run_watch`).
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable, Mapping
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import py_trees
import zenoh
from py_trees.common import Status

from behaviours import blackboard as bbk
from behaviours.config import (
    AppConfig,
    DialogSection,
    ManipulationSection,
    PerceptionSection,
    WorkspaceConfig,
)
from behaviours.leaves import Board, BusContext, WrenchMonitor
from behaviours.recorder import Recorder, snapshot_data, tree_structure
from behaviours.report import write_report
from behaviours.run_metrics import compute_metrics
from behaviours.run_watch import (
    RunWatch,
    end_abandoned_pushes,
    release_stops_at_start,
    send_arm_home,
)
from behaviours.signals import what_interrupted
from behaviours.steps import SceneState
from behaviours.trees import PUSH_NAME, create_root
from bus.errors import IntersegError
from bus.keys import DEFAULT_ROBOT, Node, key
from bus.messages import Ack, ArmRequest, ArmState, Empty, GroundTruth, TreeSnapshot, Wrench
from bus.node import NodeHandle, wait_for
from bus.rpc import call
from bus.session import BusConfig, free_loopback_endpoint, open_loopback_group, open_session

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


def required_nodes(cfg: AppConfig, pushes: bool = True) -> list[str]:
    """The nodes the tree calls."""
    nodes = [Node.HEAD.value, Node.PERCEPTION.value, Node.ARM.value]
    if pushes and cfg.budget.may_push():
        nodes += [Node.MANIPULATION.value, Node.FT.value]
    if cfg.person:
        nodes.append(Node.DIALOG.value)
    return nodes


# ------------------------------------------------------------------------------ the run


@dataclass
class RunResult:
    """What a run produced.

    Attributes:
        verdict: why it stopped.
        metrics: the metrics written to ``metrics.json``.
        report: the report page (``None`` when no report folder was given).
        run_file: the recorded run.
        status: the root's final status.
        interrupted: Ctrl-C ended it.
        failure: why the run failed (a node it calls left the bus and is not back, or the
            tree stopped: a failure, a wrench, an ``arm/stop``); ``""`` when it did not.
    """

    verdict: str
    metrics: dict[str, Any]
    report: Path | None
    run_file: Path | None
    status: str
    interrupted: bool = False
    tick_ms: list[float] = field(default_factory=list)
    failure: str = ""


def _ground_truth_count(session: zenoh.Session, robot: str) -> int | None:
    try:
        gt = call(session, key(Node.SIM, "ground_truth", robot), Empty(), GroundTruth, 3.0)
    except IntersegError:
        return None
    return len(gt.objects)


def run_tree(
    session: zenoh.Session,
    cfg: AppConfig,
    report_dir: Path | None,
    progress: Callable[[str], None] | None = None,
    max_ticks: int | None = None,
    title: str = "interseg exploration",
    viewer: Any = None,
    run_info: Mapping[str, Any] | None = None,
) -> RunResult:
    """Build, record and tick the tree to its end (see the module docstring).

    Args:
        session: the tree's session (services must be reachable from it).
        cfg: the configuration.
        report_dir: where the run, its images and the report go (``None``: nowhere).
        progress: called with one line per finished leaf.
        max_ticks: stop after this many ticks (tests).
        title: the report's title.
        viewer: a :class:`behaviours.viewer.ViewerState` fed with every snapshot.
        run_info: what the report says the run was (scene, seed, command, version, date…).

    Raises:
        behaviours.recorder.RunFolderInUse: another run is writing ``report_dir``.
    """
    py_trees.blackboard.Blackboard.clear()
    started = time.monotonic()
    monitor = WrenchMonitor(cfg.safety.max_force_N, cfg.safety.wrench_max_age_s)
    recorder_box: list[Recorder] = []
    result: dict[str, Any] = {}
    failure = ""
    interrupted = False

    def tell(line: str) -> None:
        """A line for the person at the console: the progress lines, else the log."""
        if progress is not None:
            log.info("%s", line)
            progress(line)
        else:
            log.warning("%s", line)

    def settle_pushes() -> str:
        """End a push the tree gave up in flight; the arm home unless Ctrl-C or the guard."""
        done = end_abandoned_pushes(
            session,
            cfg,
            watch,
            monitor,
            sorted(arms) or _pushing_arms(),
            send_home=not interrupted and monitor.ok(),
        )
        if done:
            tell(done)
        return done

    def report(bb: Board) -> str:
        nonlocal failure
        settled = settle_pushes()
        lost = watch.lost_now()
        if lost and not failure:  # the tree ended while a node it calls is gone
            ended = str(bbk.get(bbk.VERDICT, "") or "")
            if ended.startswith("stopped"):  # why the tree stopped comes first
                failure = verdict = f"{ended} (and {lost})"
            else:
                failure, verdict = lost, f"failed: {lost} (the tree ended: {ended})"
            writer.set(bbk.VERDICT, verdict, overwrite=True)
        if settled:  # what became of the push the tree gave up, in the verdict too
            ended = str(bbk.get(bbk.VERDICT, "") or "")
            writer.set(bbk.VERDICT, f"{ended}; {settled}" if ended else settled, overwrite=True)
        rec = recorder_box[0]
        return _write_report(bb, rec, root, cfg, bus, report_dir, started, result, title, run_info)

    root = create_root(cfg, monitor, report)

    def publish(snap: TreeSnapshot) -> None:
        snapshots.put(snap)
        if viewer is not None:
            viewer.feed(snapshot_data(snap))

    # first: a report folder another run is writing is refused before anything is opened
    recorder = Recorder(
        root,
        report_dir,
        publish,
        cfg.snapshot_every,
        _progress_printer(progress, root) if progress else None,
        force=lambda: (
            monitor.force_N if time.monotonic() - monitor.at_s <= monitor.max_age_s else None
        ),
        ground_truth=ground_truth_objects,
    )
    recorder_box.append(recorder)
    bus = BusContext.open(session, cfg.robot)
    node = NodeHandle(session, Node.TREE, cfg.robot)
    node.subscribe(Node.FT, "wrench", Wrench, lambda w: monitor.update(w.force_magnitude_N))
    arms: set[str] = set()
    node.subscribe(Node.ARM, "state", ArmState, lambda st: arms.add(st.arm_id))
    snapshots = node.publisher("snapshot")
    watch = RunWatch(root, bus, required_nodes(cfg), cfg.timeouts.service_wait_s)
    if bus.is_alive(Node.ARM):  # a stop from before this run is released by starting it
        problem = release_stops_at_start(session, cfg)
        if problem:
            log.warning("%s", problem)
    if viewer is not None:
        viewer.feed_tree(recorder.structure)
    tree = py_trees.trees.BehaviourTree(root)
    recorder.attach(tree)
    writer = py_trees.blackboard.Client(name="run")
    for k in (bbk.CONFIG, bbk.VERDICT, bbk.METRICS):
        writer.register_key(k, access=py_trees.common.Access.WRITE)
    writer.set(bbk.CONFIG, cfg)
    tick_ms: list[float] = []

    def end_early(verdict: str, stop_arms: bool = True) -> None:
        """Stop every arm (unless ``stop_arms`` is false: done already) and the tree; write
        the report with ``verdict``."""
        if stop_arms:
            _stop_arms(session, cfg)
        root.stop(Status.INVALID)
        if "metrics" not in result:
            writer.set(bbk.VERDICT, verdict, overwrite=True)
            try:
                report(writer)
            except Exception:
                log.exception("report after %s failed", verdict)

    def bring_arm_home_if_needed() -> None:
        why = watch.after_tick()
        if why:
            done = send_arm_home(session, cfg, monitor, sorted(arms) or _pushing_arms())
            tell(f"{why}: {done}")

    try:
        tree.setup(timeout=15.0, bus=bus)
        while root.status not in (Status.SUCCESS, Status.FAILURE):
            t0 = time.perf_counter()
            # before the tick: an arm to bring home goes home before a push leaf that sees
            # the same bus can send a new push
            bring_arm_home_if_needed()
            tree.tick()
            tick_ms.append(recorder.last_tick_ms)
            lost = watch.lost_for_good()
            if lost and root.status is Status.RUNNING:
                failure = lost
                log.warning("the run failed: %s", failure)
                end_early(f"failed: {failure}")
                break
            if max_ticks is not None and tree.count >= max_ticks:
                break
            time.sleep(max(0.0, cfg.tick_period_s - (time.perf_counter() - t0)))
        else:
            bring_arm_home_if_needed()  # after the last tick too
            if report_dir is not None and "report" in result:
                from behaviours.report import redraw_final_tree

                redraw_final_tree(root, report_dir, title)
    except KeyboardInterrupt as exc:
        interrupted = True
        problem = _stop_arms(session, cfg)  # first: the arm stops before anything else
        stopped = f"{problem}: the arm may still move" if problem else "every arm stopped"
        how = what_interrupted(exc)
        tell(f"interrupted ({how}): {stopped}")
        end_early(f"interrupted ({how}): {stopped}", stop_arms=False)
    finally:
        verdict = str(bbk.get(bbk.VERDICT, "") or "")
        recorder.close(verdict, result.get("metrics"))
        node.close()
        bus.close()
    return RunResult(
        verdict=verdict,
        metrics=dict(result.get("metrics") or {}),
        report=result.get("report"),
        run_file=recorder.path,
        status=root.status.value,
        interrupted=interrupted,
        tick_ms=tick_ms,
        failure=failure or (verdict if verdict.startswith("stopped") else ""),
    )


def _pushing_arms() -> list[str]:
    """The arms the run's pushes used (``arm0`` when none is known)."""
    events = bbk.get(bbk.PUSH_EVENTS, [])
    if not isinstance(events, list):
        return ["arm0"]
    return sorted({str(e["arm"]) for e in events if e.get("arm")}) or ["arm0"]


def _stop_arms(session: zenoh.Session, cfg: AppConfig) -> str:
    """``arm/stop`` of every arm; what went wrong (``""``: every arm stopped)."""
    try:
        ack = call(
            session, key(Node.ARM, "stop", cfg.robot), ArmRequest("*"), Ack, cfg.timeouts.stop_s
        )
    except IntersegError as exc:
        log.warning("arm/stop failed: %s", exc)
        return f"arm/stop failed: {exc}"
    return "" if ack.ok else f"arm/stop: {ack.message}"


def _write_report(
    bb: Board,
    rec: Recorder,
    root: py_trees.behaviour.Behaviour,
    cfg: AppConfig,
    bus: BusContext,
    report_dir: Path | None,
    started: float,
    result: dict[str, Any],
    title: str,
    run_info: Mapping[str, Any] | None,
) -> str:
    def get(k: str, default: Any = None) -> Any:
        v = bbk.get(k, default)
        return default if v is None else v

    st = get(bbk.SEGMENTATION)
    labels = st.labels if isinstance(st, SceneState) else None
    gt = ground_truth_objects(st.frame) if isinstance(st, SceneState) else None
    n_objects = None
    if gt is not None and bus.is_alive(Node.SIM):
        n_objects = _ground_truth_count(bus.session, cfg.robot)
    metrics = compute_metrics(
        labels,
        gt,
        int(get(bbk.PUSHES, 0)),
        int(get(bbk.QUESTIONS, 0)),
        time.monotonic() - started,
        n_objects,
        cfg.segmented_f,
    )
    metrics["verdict"] = str(get(bbk.VERDICT, ""))
    try:
        bb.set(bbk.METRICS, metrics, overwrite=True)
    except (KeyError, AttributeError):
        log.debug("metrics not written to the blackboard", exc_info=True)
    result["metrics"] = metrics
    if report_dir is None:
        return "no report folder"
    path = write_report(
        report_dir,
        root,
        metrics,
        rec.images,
        list(get(bbk.PUSH_EVENTS, [])),
        list(get(bbk.TRANSCRIPT, [])),
        str(get(bbk.VERDICT, "")),
        title,
        push_pictures=rec.pushes,
        frames=rec.frames,
        run_info=dict(run_info or {}),
        step_timing=rec.step_timing(),
        forces=rec.forces,
        push_spans=[(a, b) for name, a, b in rec.step_spans if name == PUSH_NAME],
        force_limit_N=cfg.safety.max_force_N,
        final=None if not isinstance(st, SceneState) else {"rgb": st.frame.rgb, "gt": gt},
        last_status=rec.last_status(),  # a tree stopped early is drawn as it stood
    )
    result["report"] = path
    return f"report written to {path}"


def ground_truth_objects(frame: Any) -> np.ndarray | None:
    """Object ids (0 = none) from a frame's labels: the twin's as they are, raw mOSD (``.pcd``)
    and OCID (``.png``) labels converted with :mod:`perception.metrics`."""
    from perception.metrics import mosd_objects, ocid_objects

    labels = getattr(frame, "labels", None)
    if labels is None:
        return None
    fid = str(getattr(frame, "frame_id", "")).lower()
    if fid.endswith(".pcd"):
        return mosd_objects(labels)
    if fid.endswith(".png"):
        return ocid_objects(labels)
    return np.asarray(labels)


def _progress_printer(
    progress: Callable[[str], None], root: py_trees.behaviour.Behaviour
) -> Callable[[dict[str, Any]], None]:
    """One line per leaf that finished, with its feedback: ``ok``/``FAIL`` for steps,
    ``yes``/``no`` for conditions (the leaves whose names are questions)."""
    structure = tree_structure(root)
    parents = {n["parent"] for n in structure}
    names = {str(n["id"]): str(n["name"]) for n in structure}
    leaves = {str(n["id"]) for n in structure if n["id"] not in parents}
    last: dict[str, list[str]] = {}

    questions = {str(n["id"]) for n in structure if str(n["name"]).endswith("?")}

    def on_change(rec: dict[str, Any]) -> None:
        for i, (s, fb) in rec["status"].items():
            if i in leaves and s in ("S", "F") and last.get(i) != [s, fb]:
                if i in questions:  # a condition: its failure is an answer, not an error
                    mark = "yes " if s == "S" else "no  "
                else:
                    mark = "ok  " if s == "S" else "FAIL"
                progress(f"[{rec['elapsed_s']:6.1f} s] {mark} {names[i]}: {fb}")
        last.clear()
        last.update(rec["status"])

    return on_change


def wait_for_services(session: zenoh.Session, cfg: AppConfig, timeout_s: float) -> None:
    """Wait until every node the tree needs is on the bus (distributed mode).

    Raises:
        ServiceUnavailable: naming the missing nodes.
    """
    wait_for(session, required_nodes(cfg), timeout_s, cfg.robot)
