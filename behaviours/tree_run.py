"""A run of the tree: build it, record it, publish its snapshots, tick it to its end, and
write its report.

:func:`run_tree` is one run (``interseg explore``, ``interseg session`` and the eval commands
call it, through :mod:`behaviours.wiring` or directly). Ctrl-C stops the arm and still saves
the run and the report. A node the tree calls that leaves the bus for good fails the run; an
arm whose push lost the manipulation node or its driver is sent home, and so is one whose push
the tree gave up in flight (the time budget, a lost node), once the manipulation service has
ended it (:mod:`behaviours.run_watch`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
import zenoh
from py_trees.common import Status

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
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
from behaviours.steps import SceneState, pushes_made, pushes_moved
from behaviours.trees import PUSH_NAME, create_root
from bus.errors import IntersegError
from bus.keys import Node, key
from bus.messages import Ack, ArmRequest, ArmState, Empty, GroundTruth, TreeSnapshot, Wrench
from bus.node import NodeHandle
from bus.rpc import call
from bus.wording import prefixed

__all__ = ["RunResult", "ground_truth_objects", "required_nodes", "run_tree"]

log = logging.getLogger(__name__)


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
        step_timing: each leaf that ran over ticks, its wall and CPU seconds
            (:meth:`behaviours.recorder.Recorder.step_timing`).
        report_s: wall seconds spent writing the report after the tree's last step (the
            page, its plots and pictures, the tree redrawn): the person waits them too, after
            the ``seconds`` of the metrics.
    """

    verdict: str
    metrics: dict[str, Any]
    report: Path | None
    run_file: Path | None
    status: str
    interrupted: bool = False
    tick_ms: list[float] = field(default_factory=list)
    failure: str = ""
    step_timing: list[dict[str, Any]] = field(default_factory=list)
    report_s: float = 0.0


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
    run = _TreeRun(session, cfg, report_dir, progress, title, viewer, run_info)
    run.tick_to_end(max_ticks)
    return run.outcome()


class _TreeRun:
    """One run of :func:`run_tree`: the tree, its recorder, its bus and what it came to.

    Made in this order: the tree, then the recorder (a report folder another run is writing
    is refused before anything is opened), then the bus, the wrench and arm subscriptions,
    the node watch and the blackboard writer.
    """

    def __init__(
        self,
        session: zenoh.Session,
        cfg: AppConfig,
        report_dir: Path | None,
        progress: Callable[[str], None] | None,
        title: str,
        viewer: Any,
        run_info: Mapping[str, Any] | None,
    ) -> None:
        self.session, self.cfg, self.report_dir = session, cfg, report_dir
        self.progress, self.title, self.viewer, self.run_info = progress, title, viewer, run_info
        self.started = time.monotonic()
        self.monitor = WrenchMonitor(cfg.safety.max_force_N, cfg.safety.wrench_max_age_s)
        self.result: dict[str, Any] = {}
        self.failure = ""
        self.interrupted = False
        self.verdict = ""
        self.tick_ms: list[float] = []
        self.arms: set[str] = set()
        self.root = create_root(cfg, self.monitor, self.report)
        monitor = self.monitor
        self.recorder = Recorder(
            self.root,
            report_dir,
            self.publish,
            cfg.snapshot_every,
            _progress_printer(progress, self.root) if progress else None,
            force=lambda: (
                monitor.force_N if time.monotonic() - monitor.at_s <= monitor.max_age_s else None
            ),
            ground_truth=ground_truth_objects,
        )
        self.bus = BusContext.open(session, cfg.robot)
        self.node = NodeHandle(session, Node.TREE, cfg.robot)
        self.node.subscribe(
            Node.FT, "wrench", Wrench, lambda w: monitor.update(w.force_magnitude_N)
        )
        self.node.subscribe(Node.ARM, "state", ArmState, lambda st: self.arms.add(st.arm_id))
        self.snapshots = self.node.publisher("snapshot")
        self.watch = RunWatch(self.root, self.bus, required_nodes(cfg), cfg.timeouts.service_wait_s)
        if self.bus.is_alive(Node.ARM):  # a stop from before this run is released by starting it
            problem = release_stops_at_start(session, cfg)
            if problem:
                log.warning("%s", problem)
        if viewer is not None:
            viewer.feed_tree(self.recorder.structure)
        self.tree = py_trees.trees.BehaviourTree(self.root)
        self.recorder.attach(self.tree)
        self.writer = py_trees.blackboard.Client(name="run")
        for k in (bbk.CONFIG, bbk.VERDICT, bbk.METRICS):
            self.writer.register_key(k, access=py_trees.common.Access.WRITE)
        self.writer.set(bbk.CONFIG, cfg)

    def tick_to_end(self, max_ticks: int | None) -> None:
        """Tick until the root succeeds or fails (or ``max_ticks``, or a node the tree calls
        is lost for good, or Ctrl-C); then close the record, the node and the bus."""
        root, tree, cfg = self.root, self.tree, self.cfg
        try:
            tree.setup(timeout=15.0, bus=self.bus)
            while root.status not in (Status.SUCCESS, Status.FAILURE):
                t0 = time.perf_counter()
                # before the tick: an arm to bring home goes home before a push leaf that sees
                # the same bus can send a new push
                self.bring_arm_home_if_needed()
                tree.tick()
                self.tick_ms.append(self.recorder.last_tick_ms)
                lost = self.watch.lost_for_good()
                if lost and root.status is Status.RUNNING:
                    self.failure = lost
                    log.warning("the run failed: %s", self.failure)
                    self.end_early(prefixed("failed", self.failure))
                    break
                if max_ticks is not None and tree.count >= max_ticks:
                    break
                time.sleep(max(0.0, cfg.tick_period_s - (time.perf_counter() - t0)))
            else:
                self.bring_arm_home_if_needed()  # after the last tick too
                if self.report_dir is not None and "report" in self.result:
                    from behaviours.report import redraw_final_tree

                    t0 = time.monotonic()
                    redraw_final_tree(root, self.report_dir, self.title)
                    self.result["report_s"] = self.result.get("report_s", 0.0) + (
                        time.monotonic() - t0
                    )
        except KeyboardInterrupt as exc:
            self.interrupted = True
            problem = _stop_arms(self.session, cfg)  # first: the arm stops before anything else
            stopped = f"{problem}: the arm may still move" if problem else "every arm stopped"
            how = what_interrupted(exc)
            self.tell(f"interrupted ({how}): {stopped}")
            self.end_early(f"interrupted ({how}): {stopped}", stop_arms=False)
        finally:
            self.verdict = str(bbk.get(bbk.VERDICT, "") or "")
            self.recorder.close(self.verdict, self.result.get("metrics"))
            self.node.close()
            self.bus.close()

    def outcome(self) -> RunResult:
        """What the run produced (after :meth:`tick_to_end`)."""
        verdict = self.verdict
        return RunResult(
            verdict=verdict,
            metrics=dict(self.result.get("metrics") or {}),
            report=self.result.get("report"),
            run_file=self.recorder.path,
            status=self.root.status.value,
            interrupted=self.interrupted,
            tick_ms=self.tick_ms,
            failure=self.failure or (verdict if verdict.startswith("stopped") else ""),
            step_timing=self.recorder.step_timing(),
            report_s=round(float(self.result.get("report_s", 0.0)), 3),
        )

    def tell(self, line: str) -> None:
        """A line for the person at the console: the progress lines, else the log."""
        if self.progress is not None:
            log.info("%s", line)
            self.progress(line)
        else:
            log.warning("%s", line)

    def publish(self, snap: TreeSnapshot) -> None:
        """Publish a tree snapshot (and feed it to the viewer)."""
        self.snapshots.put(snap)
        data = snapshot_data(snap)
        # the run's end: the command hands its viewer the run file (ViewerState.finish)
        if self.viewer is not None and data.get("kind") != "end":
            self.viewer.feed(data)

    def settle_pushes(self) -> str:
        """End a push the tree gave up in flight; the arm home unless Ctrl-C or the guard."""
        done = end_abandoned_pushes(
            self.session,
            self.cfg,
            self.watch,
            self.monitor,
            sorted(self.arms) or _pushing_arms(),
            send_home=not self.interrupted and self.monitor.ok(),
        )
        if done:
            self.tell(done)
        return done

    def report(self, bb: Board) -> str:
        """The tree's last step: settle a push given up, say a lost node in the verdict, write
        the metrics and the report."""
        settled = self.settle_pushes()
        lost = self.watch.lost_now()
        writer = self.writer
        if lost and not self.failure:  # the tree ended while a node it calls is gone
            ended = str(bbk.get(bbk.VERDICT, "") or "")
            if ended.startswith("stopped"):  # why the tree stopped comes first
                self.failure = verdict = f"{ended} (and {lost})"
            else:
                self.failure, verdict = (
                    lost,
                    f"{prefixed('failed', lost)} (the tree ended: {ended})",
                )
            writer.set(bbk.VERDICT, verdict, overwrite=True)
        if settled:  # what became of the push the tree gave up, in the verdict too
            ended = str(bbk.get(bbk.VERDICT, "") or "")
            writer.set(bbk.VERDICT, f"{ended}; {settled}" if ended else settled, overwrite=True)
        return _write_report(
            bb,
            self.recorder,
            self.root,
            self.cfg,
            self.bus,
            self.report_dir,
            self.started,
            self.result,
            self.title,
            self.run_info,
        )

    def end_early(self, verdict: str, stop_arms: bool = True) -> None:
        """Stop every arm (unless ``stop_arms`` is false: done already) and the tree; write
        the report with ``verdict``."""
        if stop_arms:
            _stop_arms(self.session, self.cfg)
        self.root.stop(Status.INVALID)
        if "metrics" not in self.result:
            self.writer.set(bbk.VERDICT, verdict, overwrite=True)
            try:
                self.report(self.writer)
            except Exception:
                log.exception("report after %s failed", verdict)

    def bring_arm_home_if_needed(self) -> None:
        """Send the arms home when the watch says a push lost its node or was given up."""
        why = self.watch.after_tick()
        if why:
            done = send_arm_home(
                self.session, self.cfg, self.monitor, sorted(self.arms) or _pushing_arms()
            )
            self.tell(f"{why}: {done}")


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
        pushes_moved(list(get(bbk.PUSH_EVENTS, []))),
        int(get(bbk.QUESTIONS, 0)),
        time.monotonic() - started,
        n_objects,
        cfg.segmented_f,
        push_attempts=int(get(bbk.PUSHES, 0)),
        pushes_made=pushes_made(list(get(bbk.PUSH_EVENTS, []))),
    )
    metrics["verdict"] = str(get(bbk.VERDICT, ""))
    try:
        bb.set(bbk.METRICS, metrics, overwrite=True)
    except (KeyError, AttributeError):
        log.debug("metrics not written to the blackboard", exc_info=True)
    result["metrics"] = metrics
    if report_dir is None:
        return "no report folder"
    t0 = time.monotonic()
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
    result["report_s"] = time.monotonic() - t0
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


def required_nodes(cfg: AppConfig, pushes: bool = True) -> list[str]:
    """The nodes the tree calls."""
    nodes = [Node.HEAD.value, Node.PERCEPTION.value, Node.ARM.value]
    if pushes and cfg.budget.may_push():
        nodes += [Node.MANIPULATION.value, Node.FT.value]
    if cfg.person:
        nodes.append(Node.DIALOG.value)
    return nodes
