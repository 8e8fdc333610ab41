"""The run recorder: one JSON line per tick that changed something, images beside it.

File layout of a run folder::

    run.jsonl               the records (below)
    images/step_03_02.png   the segmentation after step 3 (overlay: tint = the segment's
                            colour name, see behaviours.images)
    images/frame_004.png    a new look at the world before it is segmented (after a push)
    images/push_02_before.png, push_02_after.png
                            the frames before and after push 2 (what moved outlined)
    .lock                   held by the run writing the folder (:class:`RunFolderLock`)

One run at a time writes a folder: a second run given a folder in use is refused
(:class:`RunFolderInUse`) before it writes anything there.

Records (one JSON object a line, ``"kind"`` says which):

* ``{"kind": "tree", "nodes": [{"id", "name", "type", "parent", "depth"}…], "keys": […]}``
  first: the tree's structure (ids are positions in ``root.iterate()`` order, stable);
* ``{"kind": "tick", "tick": n, "t": unix s, "elapsed_s", "tick_ms", "status": {id: [S|F|R|I,
  feedback]}, "tip": id, "bb": {key: summary} (changed keys only), "links": {"image",
  "question", "answer", "push", "push_images", "turns"} (what happened at this tick:
  ``image`` the picture of the world now, ``push_images`` {"push", "before", "after",
  "target", "moved", "motion_m"} when a push was analysed, ``turns`` the dialog turns added
  — each {"t", "speaker", "text", "act", "args"} as the dialog wrote it)}``;
* ``{"kind": "end", "verdict", "metrics"}`` last.

The same tick dictionaries are published as :class:`bus.messages.TreeSnapshot` on
``tree/snapshot`` (changed ticks, and every ``snapshot_every``-th tick) — serialised once, as
JSON text in ``data["json"]`` (read it with :func:`snapshot_data`) — with the current
images saved at that tick inlined as data URLs (``images_data``: {name: URL}) and the tree's
structure (``nodes``) in the first and every ``snapshot_every``-th one, so a live viewer needs
no files.

Over 500 lines because it is one concept, the run file: its format (above), the folder lock,
the blackboard summaries its records hold, the recorder that writes them (with the pictures
and the report's timings it keeps on the way) and the readers (:func:`load_run`,
:func:`snapshot_data`), so the format is written and read in one module. The metrics are in
:mod:`behaviours.run_metrics`, the pictures in :mod:`behaviours.images`.
"""

from __future__ import annotations

import base64
import dataclasses
import errno
import fcntl
import json
import logging
import os
import threading
import time
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import py_trees
from py_trees.common import Status

from behaviours import blackboard as bbk
from behaviours.feedback_words import feedback_words
from behaviours.segment_links import Tracks
from bus.acts import DialogAct
from bus.errors import InputError
from bus.messages import RgbdFrame, TreeSnapshot

log = logging.getLogger(__name__)

STATUS_LETTER = {Status.SUCCESS: "S", Status.FAILURE: "F", Status.RUNNING: "R", Status.INVALID: "I"}


class RunFolderInUse(InputError):
    """Another run is writing the run folder."""


class RunFolderLock:
    """An exclusive lock on a run folder, held from before its first file is written until
    the run's end record: ``fcntl.flock`` on ``FOLDER/.lock``, which holds the holder's pid.

    The kernel releases the lock when its holder exits, however it ends, so a crashed run
    leaves no stale lock; the file itself stays.

    Args:
        folder: the run folder (made when missing).

    Raises:
        RunFolderInUse: another run (another process, or another recorder in this one) holds
            the folder; the message gives its pid.
        bus.errors.InputError: the folder cannot be made or written.
    """

    NAME = ".lock"

    def __init__(self, folder: Path) -> None:
        self.path = folder / self.NAME
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise InputError(f"{folder}: cannot write a run there: {exc.strerror}") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = os.read(fd, 32).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise InputError(f"{self.path}: cannot lock: {exc.strerror}") from exc
            raise RunFolderInUse(
                f"{folder}: another run (pid {holder}) is writing this folder; wait for it to "
                "end or give another folder"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd: int | None = fd

    def release(self) -> None:
        """Let another run have the folder (again: nothing)."""
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def tree_structure(root: py_trees.behaviour.Behaviour) -> list[dict[str, Any]]:
    """Every node of the tree: id (depth-first order), name, type (its class), kind
    (:func:`behaviours.tree_drawing.kind_of`), memory, parent id, depth."""
    from behaviours.tree_drawing import kind_of

    nodes = list(root.iterate())
    # iterate() is post-order; sort into a pre-order by building it ourselves
    order: list[py_trees.behaviour.Behaviour] = []

    def walk(n: py_trees.behaviour.Behaviour) -> None:
        order.append(n)
        for c in n.children:
            walk(c)

    walk(root)
    del nodes
    index = {id(n): i for i, n in enumerate(order)}
    out = []
    for i, n in enumerate(order):
        depth, p = 0, n.parent
        while p is not None:
            depth, p = depth + 1, p.parent
        out.append(
            {
                "id": i,
                "name": n.name,
                "type": type(n).__name__,
                "kind": kind_of(n),
                "memory": bool(getattr(n, "memory", False)),
                "parent": index.get(id(n.parent)) if n.parent is not None else None,
                "depth": depth,
            }
        )
    return out


def summarise(value: Any) -> Any:
    """A small JSON-friendly view of a blackboard value."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, RgbdFrame):
        h, w = value.shape
        return {"frame": value.frame_id, "size": [w, h], "stamp_s": round(value.stamp_s, 3)}
    if isinstance(value, DialogAct):
        return {
            "act": value.kind.value,
            "speaker": value.speaker,
            "text": value.text,
            "args": value.args(),
        }
    if hasattr(value, "summary") and callable(value.summary):
        return value.summary()
    if isinstance(value, np.ndarray):
        return {"array": list(value.shape), "dtype": str(value.dtype)}
    if isinstance(value, dict):
        return {str(k): summarise(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [summarise(v) for v in value[:200]]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out: dict[str, Any] = {"type": type(value).__name__}
        for f in dataclasses.fields(value):
            v = getattr(value, f.name)
            if isinstance(v, np.ndarray) and v.size > 16:
                out[f.name] = {"array": list(v.shape)}
            elif isinstance(v, (bool, int, float, str, Enum)) or v is None:
                out[f.name] = summarise(v)
            elif dataclasses.is_dataclass(v) or isinstance(v, (list, dict, np.ndarray)):
                out[f.name] = summarise(v.tolist() if isinstance(v, np.ndarray) else v)
        return out
    return repr(value)[:200]


def _clock_time(monotonic_s: float) -> str:
    """A ``time.monotonic()`` instant as the UTC time of day it was (a person cannot read
    the raw clock)."""
    at = time.time() - (time.monotonic() - monotonic_s)
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(at))


class Recorder:
    """Records a running tree (use :meth:`attach` on a ``BehaviourTree``).

    Args:
        root: the tree's root.
        run_dir: the folder for ``run.jsonl`` and ``images/`` (``None``: record nothing,
            publish only), locked (:class:`RunFolderLock`) until :meth:`close`.
        publish: called with each :class:`TreeSnapshot` (e.g. a publisher's ``put``).
        snapshot_every: publish at least every n-th tick.
        on_change: called with each recorded tick dictionary (the progress display).
        force: the wrist's |force| now (N), None without a fresh reading.
        ground_truth: a frame's (H, W) object labels, None without (each segmentation is
            then measured as Fig. 6 measures it).

    Raises:
        RunFolderInUse: another run is writing ``run_dir``.
    """

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        run_dir: Path | None = None,
        publish: Callable[[TreeSnapshot], None] | None = None,
        snapshot_every: int = 10,
        on_change: Callable[[dict[str, Any]], None] | None = None,
        force: Callable[[], float | None] | None = None,
        ground_truth: Callable[[Any], np.ndarray | None] | None = None,
    ) -> None:
        self.root = root
        self.force = force
        self.ground_truth = ground_truth
        self.run_dir = run_dir
        self.publish = publish
        self.snapshot_every = max(1, snapshot_every)
        self.on_change = on_change
        self.structure = tree_structure(root)
        self._order: list[py_trees.behaviour.Behaviour] = []
        self._walk(root)
        self._last_status: dict[int, list[str]] = {}
        self._last_ids: dict[str, int] = {}
        self._last_summary: dict[str, Any] = {}
        self._file: TextIO | None = None
        self._lock = threading.Lock()
        self.ticks = 0
        self.records = 0
        self.images: list[dict[str, Any]] = []
        #: the before/after pictures of each push: {"push", "before", "after", "target",
        #: "moved", "motion_m"}
        self.pushes: list[dict[str, Any]] = []
        #: the camera frames shown as they came, before they were segmented
        self.frames: list[str] = []
        self._saved: list[str] = []
        self._new_images: dict[str, str] = {}
        self._turns = 0
        self._pushes_logged = 0  # push events already linked: an update is not a new push
        self._published = 0
        #: the wrist's |force| in newtons as it changed: ``(seconds since the start, N)``
        self.forces: list[tuple[float, float]] = []
        #: each leaf that ran over ticks: node index → how long each run took, seconds
        self.step_seconds: dict[int, list[float]] = {}
        #: the same runs' CPU seconds of this process (every thread: the services and the twin
        #: embedded in it work while the leaf waits for them)
        self.step_cpu_s: dict[int, list[float]] = {}
        self._running_since: dict[int, tuple[float, float]] = {}
        #: every run of such a leaf: ``(its name, start, end)``, seconds since the start
        self.step_spans: list[tuple[str, float, float]] = []
        self._tracks = Tracks()
        self._vocalizer: Any = None
        self._started = time.monotonic()
        self._tick_started = 0.0
        self.last_tick_ms = 0.0
        self._folder_lock: RunFolderLock | None = None
        self._closed = False
        if run_dir is not None:
            self._folder_lock = RunFolderLock(run_dir)
            try:
                (run_dir / "images").mkdir(exist_ok=True)
                self._file = (run_dir / "run.jsonl").open("w", encoding="utf-8")
            except OSError as exc:
                self._folder_lock.release()
                raise InputError(f"{run_dir}: cannot write a run there: {exc}") from exc
        self._write(
            {"kind": "tree", "nodes": self.structure, "keys": list(bbk.ALL_KEYS), "t": time.time()}
        )

    def _walk(self, n: py_trees.behaviour.Behaviour) -> None:
        self._order.append(n)
        for c in n.children:
            self._walk(c)

    def last_status(self) -> dict[int, Status]:
        """Each node's status at the last recorded tick, by its id (its position in
        :func:`behaviours.tree_drawing.walk`): how a tree stopped early (every node then
        reset to INVALID) stood when it was stopped."""
        status_of = {letter: st for st, letter in STATUS_LETTER.items()}
        return {i: status_of[entry[0]] for i, entry in self._last_status.items()}

    @property
    def path(self) -> Path | None:
        """``run.jsonl``, when recording to a folder."""
        return None if self.run_dir is None else self.run_dir / "run.jsonl"

    def attach(self, tree: py_trees.trees.BehaviourTree) -> None:
        """Record every tick of ``tree``."""
        tree.add_pre_tick_handler(self._pre_tick)
        tree.add_post_tick_handler(self._post_tick)

    def _pre_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        self._tick_started = time.perf_counter()

    def _post_tick(self, tree: py_trees.trees.BehaviourTree) -> None:
        self.last_tick_ms = (time.perf_counter() - self._tick_started) * 1e3
        self.record_tick(tree.count)

    # ------------------------------------------------------------------ recording
    def record_tick(self, tick: int) -> dict[str, Any] | None:
        """Record the tree's state now; returns the record when something changed."""
        self.ticks += 1
        status: dict[int, list[str]] = {}
        changed_nodes = False
        tip = self.root.tip()
        tip_id = -1
        now_s = time.monotonic() - self._started
        for i, n in enumerate(self._order):
            entry = [
                STATUS_LETTER.get(n.status, "I"),
                feedback_words(str(n.feedback_message or "")),
            ]
            status[i] = entry
            if self._last_status.get(i) != entry:
                changed_nodes = True
            if n is tip:
                tip_id = i
            self._time_step(i, n, entry[0], now_s)
        self._last_status = status
        bb_changes = self._blackboard_changes()
        links = self._links(bb_changes)
        rec: dict[str, Any] = {
            "kind": "tick",
            "tick": int(tick),
            "t": time.time(),
            "elapsed_s": round(time.monotonic() - self._started, 3),
            "tick_ms": round(self.last_tick_ms, 3),
            "status": {str(k): v for k, v in status.items()},
            "tip": tip_id,
            "bb": bb_changes,
            "links": links,
        }
        force = self._force(now_s)
        if force is not None:  # a new reading is a change: the file holds every one kept
            rec["force_N"] = force
        changed = changed_nodes or bool(bb_changes) or force is not None
        line = ""
        if changed:
            line = self._write(rec)
            if self.on_change is not None:
                self.on_change(rec)
        if self.publish is not None and (changed or tick % self.snapshot_every == 0):
            extra: dict[str, Any] = {}
            if self._new_images:
                extra["images_data"] = self._new_images
            if self._published == 0 or tick % self.snapshot_every == 0:
                extra["nodes"] = self.structure
            if not changed:  # a heartbeat for a viewer that joins late: not in the run file
                extra["unchanged"] = True
            self._published += 1
            if extra or not line:
                line = _dumps({**rec, **extra})
            try:
                self.publish(TreeSnapshot(int(tick), {"json": line}, time.time()))
            except Exception:
                log.debug("snapshot publication failed", exc_info=True)
        self._new_images = {}
        return rec if changed else None

    def _time_step(
        self, i: int, n: py_trees.behaviour.Behaviour, letter: str, now_s: float
    ) -> None:
        """Time the runs of leaf ``i``: from the tick it was first seen running to the tick
        it finished."""
        if n.children:
            return
        if letter == "R":
            if i not in self._running_since:
                self._running_since[i] = (now_s, time.process_time())
        elif i in self._running_since:
            since, cpu_since = self._running_since.pop(i)
            self.step_seconds.setdefault(i, []).append(now_s - since)
            self.step_cpu_s.setdefault(i, []).append(time.process_time() - cpu_since)
            self.step_spans.append((str(n.name), round(since, 3), round(now_s, 3)))

    def step_timing(self) -> list[dict[str, Any]]:
        """Each leaf that ran over ticks, in tree order: ``{"step", "runs", "total_s",
        "mean_s", "max_s", "cpu_s"}`` (wall seconds from the tick it was first seen running
        to the tick it finished; ``cpu_s``: this process's CPU seconds over those runs)."""
        out = []
        for i, n in enumerate(self._order):
            runs = self.step_seconds.get(i)
            if runs:
                out.append(
                    {
                        "step": n.name,
                        "runs": len(runs),
                        "total_s": round(sum(runs), 2),
                        "mean_s": round(sum(runs) / len(runs), 2),
                        "max_s": round(max(runs), 2),
                        "cpu_s": round(sum(self.step_cpu_s.get(i, [])), 2),
                    }
                )
        return out

    def _force(self, now_s: float) -> float | None:
        """The wrist's |force| now (N) when it changed by 0.05 N or more since the last one
        kept (then also kept in :attr:`forces`), else ``None``: the report's wrench plot and
        the viewer's (the ticks carrying ``force_N``) count the same readings."""
        if self.force is None:
            return None
        try:
            f = self.force()
        except Exception:
            log.debug("no force reading", exc_info=True)
            return None
        if f is None or not np.isfinite(f):
            return None
        f = round(float(f), 2)
        if self.forces and abs(self.forces[-1][1] - f) < 0.05:
            return None
        self.forces.append((round(now_s, 3), f))
        return f

    def _blackboard_changes(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        storage = py_trees.blackboard.Blackboard.storage
        for k in bbk.ALL_KEYS:
            if k not in storage:
                continue
            v = storage[k]
            simple = v is None or isinstance(v, (bool, int, float, str))
            if not simple and self._last_ids.get(k) == id(v):
                continue
            self._last_ids[k] = id(v)
            s = summarise(v)
            if k == bbk.STARTED_S and isinstance(v, (int, float)) and not isinstance(v, bool):
                s = _clock_time(float(v))
            if self._last_summary.get(k, object()) != s:
                self._last_summary[k] = s
                out[k] = s
        return out

    def _links(self, changes: dict[str, Any]) -> dict[str, Any]:
        links: dict[str, Any] = {}
        bb = py_trees.blackboard.Blackboard.storage
        state = bb.get(bbk.SEGMENTATION)
        frame = bb.get(bbk.FRAME)
        if bbk.SEGMENTATION in changes or (bbk.CONFIDENT in changes and bbk.SEGMENTATION in bb):
            links["image"] = self._save_image(
                state, bb.get(bbk.CONFIDENT) or {}, bb.get(bbk.PUSH_ANALYSIS)
            )
            if links["image"] and self.images:
                links["tracks"] = self.images[-1]["tracks"]
                links["names"] = self.images[-1]["names"]
        elif (
            bbk.FRAME in changes
            and isinstance(frame, RgbdFrame)
            and getattr(state, "frame", None) is not frame
        ):
            # a new look (after a push): show the world as it is now, not the segmentation
            # of the frame before it, until the new view is segmented
            links["image"] = self._save_frame(frame, None, f"frame_{len(self._saved):03d}")
            if links["image"]:
                self.frames.append(links["image"])
        if bbk.PUSH_ANALYSIS in changes:
            pair = self._save_push_pair(bb.get(bbk.FRAME_BEFORE_PUSH), frame, bb)
            if pair:
                links["push_images"] = pair
                links.setdefault("image", pair["after"])
        if changes.get(bbk.QUESTION):
            changes[bbk.QUESTION] = self._worded(changes[bbk.QUESTION], bb.get(bbk.QUESTION))
            links["question"] = changes[bbk.QUESTION]
        if changes.get(bbk.ANSWER):
            links["answer"] = changes[bbk.ANSWER]
        events = changes.get(bbk.PUSH_EVENTS)
        if isinstance(events, list) and len(events) > self._pushes_logged:
            # a push made; its analysis later updates the same event (not a second push)
            links["push"] = events[-1]
            self._pushes_logged = len(events)
        if changes.get(bbk.TRANSCRIPT):
            said = changes[bbk.TRANSCRIPT]
            new = said[self._turns :] if isinstance(said, list) else []
            self._turns = len(said) if isinstance(said, list) else self._turns
            if new:
                links["turns"] = new
        return {k: v for k, v in links.items() if v}

    def _worded(self, summary: Any, act: Any) -> Any:
        """The question's summary with the words the robot says for it (the dialog node
        words it only as it asks, and they come back with the answer), so the viewer shows
        the question when it is asked."""
        if not isinstance(summary, dict) or summary.get("text") or not isinstance(act, DialogAct):
            return summary
        try:
            if self._vocalizer is None:
                from dialog.vocalizer import Vocalizer

                self._vocalizer = Vocalizer()
            return {**summary, "text": self._vocalizer.say(act).text}
        except Exception:
            log.warning("could not word the question", exc_info=True)
            return summary

    def _save_image(self, state: Any, confident: dict[int, str], analysis: Any) -> str:
        try:
            moved = None
            if state.source == "push" and analysis is not None:
                mm = getattr(analysis, "mask", None)
                if isinstance(mm, np.ndarray) and mm.shape == state.labels.shape:
                    moved = mm.astype(bool)
            names = {int(s.id): str(s.color) for s in state.segments}
            from behaviours.images import overlay, png_bytes  # OpenCV: not for `viewer --help`

            img = overlay(state.frame.rgb, state.labels, confident, moved, names, said=_said(state))
            data = png_bytes(img)
        except Exception:
            log.warning("could not draw the segmentation", exc_info=True)
            return ""
        name = self._store(data, f"step_{int(state.step):02d}_{len(self.images):02d}")
        if not name:
            return ""
        try:
            tracks = self._tracks.add(state.labels, names)
        except Exception:
            log.warning("could not link the segments to the step before", exc_info=True)
            tracks = {}
        self.images.append(
            {
                "at_s": round(time.monotonic() - self._started, 2),
                "pushes": int(py_trees.blackboard.Blackboard.storage.get(bbk.PUSHES) or 0),
                "fig6": self._fig6(state),
                "tracks": {str(k): list(v) for k, v in sorted(tracks.items())},
                "path": name,
                "step": int(state.step),
                "source": state.source,
                "segments": len(state.segments),
                "confident": sorted(int(i) for i in confident),
                "names": {str(k): v for k, v in sorted(names.items())},
            }
        )
        return name

    def _fig6(self, state: Any) -> dict[str, Any] | None:
        """The Fig. 6 measures of ``state``'s segmentation, when its frame has ground truth."""
        if self.ground_truth is None:
            return None
        try:
            gt = self.ground_truth(state.frame)
            if gt is None or np.shape(gt) != np.shape(state.labels):
                return None
            from behaviours.run_metrics import fig6_point

            return fig6_point(np.asarray(state.labels), np.asarray(gt))
        except Exception:
            log.warning("could not measure the segmentation", exc_info=True)
            return None

    def _save_frame(self, frame: RgbdFrame, moved: np.ndarray | None, stem: str) -> str:
        """The camera frame as seen (what moved outlined), as ``images/STEM.png``."""
        try:
            if moved is not None and moved.shape != frame.shape:
                moved = None
            from behaviours.images import frame_picture, png_bytes

            data = png_bytes(frame_picture(frame.rgb, moved))
        except Exception:
            log.warning("could not draw the frame", exc_info=True)
            return ""
        return self._store(data, stem)

    def _save_push_pair(self, before: Any, after: Any, bb: Any) -> dict[str, Any]:
        """The frames before and after the push just analysed (what moved outlined in the
        second); ``{}`` when either is missing."""
        if not isinstance(before, RgbdFrame) or not isinstance(after, RgbdFrame):
            return {}
        n = int(bb.get(bbk.PUSHES) or len(self.pushes) + 1)
        analysis = bb.get(bbk.PUSH_ANALYSIS)
        mm = getattr(analysis, "mask", None)
        moved = mm.astype(bool) if isinstance(mm, np.ndarray) else None
        b = self._save_frame(before, None, f"push_{n:02d}_before")
        a = self._save_frame(after, moved, f"push_{n:02d}_after")
        if not (a and b):
            return {}
        events = bb.get(bbk.PUSH_EVENTS) or []
        last = events[-1] if isinstance(events, list) and events else {}
        pair = {
            "at_s": round(time.monotonic() - self._started, 2),
            "push": n,
            "before": b,
            "after": a,
            "target": str(last.get("target_name", "")) if isinstance(last, dict) else "",
            "moved": bool(getattr(analysis, "moved", False)),
            "motion_m": _number_or_none(getattr(analysis, "motion_m", None)),
        }
        self.pushes.append(pair)
        return pair

    def _store(self, data: bytes, stem: str) -> str:
        """Keep ``data`` as ``images/STEM.png``: in the run folder and, for the live
        snapshot, as a data URL; returns the name ("" when it could not be written)."""
        name = f"images/{stem}.png"
        if self.run_dir is not None:
            try:
                (self.run_dir / name).write_bytes(data)
            except OSError:  # a full disk or a removed folder must not stop the run
                log.warning("could not write %s", self.run_dir / name, exc_info=True)
                return ""
        self._saved.append(name)
        self._new_images[name] = "data:image/png;base64," + base64.b64encode(data).decode()
        return name

    def _write(self, rec: dict[str, Any]) -> str:
        line = _dumps(rec)
        with self._lock:
            self.records += 1
            if self._file is not None:
                self._file.write(line + "\n")
                self._file.flush()
        return line

    def close(self, verdict: str = "", metrics: dict[str, Any] | None = None) -> None:
        """Write the end record, close the file and release the folder (once: a second call
        does nothing)."""
        if self._closed:
            return
        self._closed = True
        line = self._write(
            {"kind": "end", "verdict": verdict, "metrics": metrics or {}, "t": time.time()}
        )
        if self.publish is not None:  # a viewer on the bus learns the run is over
            try:
                self.publish(TreeSnapshot(max(0, self.ticks), {"json": line}, time.time()))
            except Exception:
                log.debug("end snapshot publication failed", exc_info=True)
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None
        if self._folder_lock is not None:
            self._folder_lock.release()


def _number_or_none(v: Any) -> float | None:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
    return round(float(v), 4) if ok else None


def _dumps(rec: dict[str, Any]) -> str:
    return json.dumps(rec, default=str, ensure_ascii=False, separators=(",", ":"))


def snapshot_data(snap: TreeSnapshot) -> dict[str, Any]:
    """The tick dictionary a :class:`TreeSnapshot` carries (see the module docstring).

    Raises:
        ValueError: the snapshot holds no readable tick dictionary.
    """
    raw = snap.data.get("json")
    if isinstance(raw, str):
        try:
            data = json.loads(raw)
        except RecursionError:
            raise ValueError("snapshot json is nested too deeply") from None
        if not isinstance(data, dict):
            raise ValueError("snapshot json is not an object")
        return data
    return dict(snap.data)


def load_run(path: Path) -> list[dict[str, Any]]:
    """Every record of a ``run.jsonl`` (unreadable lines after the tree record — a truncated
    last line — are skipped, with one warning saying how many).

    Raises:
        bus.errors.InputError: the file is missing, unreadable, or does not start with a tree
            record (it is not a run file).
    """
    if not path.is_file():
        raise InputError(f"{path}: no such run file")
    out: list[dict[str, Any]] = []
    skipped: list[int] = []
    try:
        with path.open(encoding="utf-8") as f:
            for n, line in enumerate(f, start=1):
                line = line.strip()
                if not line:
                    continue
                try:
                    rec = json.loads(line)
                except (json.JSONDecodeError, RecursionError):  # broken, or nested too deeply
                    rec = None
                if not out and not (isinstance(rec, dict) and rec.get("kind") == "tree"):
                    raise InputError(
                        f"{path}: not a run file (line {n} is not the tree record a run of "
                        "`interseg explore` or `session` starts with)"
                    )
                if isinstance(rec, dict):
                    out.append(rec)
                else:
                    skipped.append(n)
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a run file (not UTF-8 text)") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if not out:
        raise InputError(f"{path}: not a run file (empty)")
    if skipped:
        log.warning("%s: %d unreadable records skipped (line %d…)", path, len(skipped), skipped[0])
    return out


def _said(state: Any) -> dict[int, str]:
    """Each segment's label words as the robot names it ("front yellow"); ``{}`` (the colour
    names) when the state cannot be placed on the table."""
    try:
        from behaviours.steps.dialog import scene_refs_of
        from perception.attributes import short_names

        return short_names(scene_refs_of(state))
    except Exception:
        log.warning("segment names not drawn (colour names instead)", exc_info=True)
        return {}
