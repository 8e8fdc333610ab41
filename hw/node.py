"""The driver node: serves any Head, Arm(s) and ForceTorque on the bus.

Keys (``interseg/<robot>/<node>/<name>``):

* ``head/capture`` (CaptureRequest → RgbdFrame; each frame is also published on
  ``head/frame``), ``head/look_at`` (LookAtRequest → Ack);
* ``arm/state`` (ArmRequest → ArmState; also published at ``state_rate_hz``),
  ``arm/move`` (CartesianMove → MoveOutcome), ``arm/stop``, ``arm/resume`` and ``arm/home``
  (ArmRequest);
* ``ft/wrench`` (Wrench publication at ``wrench_rate_hz`` ≥ 100 Hz), ``ft/bias`` (Empty → Ack).

A move runs in its own worker so ``arm/stop`` is answered while the arm moves.

A stop latches: ``arm/stop`` stops the move under way (planning included) and every move or
home that arrives, or waits in the arm's queue, is answered ``STOPPED`` without moving, until
``arm/resume``. A move or home whose caller's deadline (:func:`bus.rpc.request_deadline`) has
passed before it starts is dropped, and one still running at its deadline is stopped; both
are answered ``FAILED`` (``STOPPED`` is for a stop someone sent).
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout

import numpy as np
import zenoh

from bus.errors import DeviceError
from bus.keys import DEFAULT_ROBOT, Node
from bus.messages import (
    Ack,
    ArmRequest,
    ArmState,
    CaptureRequest,
    CartesianMove,
    Empty,
    LookAtRequest,
    MoveOutcome,
    MoveStatus,
    RgbdFrame,
)
from bus.node import NodeHandle, Publisher
from bus.rpc import request_deadline
from hw.interfaces import Arm, ForceTorque, Head

log = logging.getLogger(__name__)

#: How far (s) an ``arm/resume``'s ``stops_before_unix_s`` may lie ahead of this node's clock: two
#: machines' clocks on one robot agree to well under that; a later time would release stops sent
#: after the command.
RESUME_CLOCK_SLACK_S = 5.0


class DriverNode:
    """Serves devices on the bus until closed.

    Args:
        session: an open zenoh session.
        head, arms, ft: the devices (any may be missing).
        robot: the ``<robot>`` key segment.
        wrench_rate_hz: rate of ``ft/wrench`` publications.
        state_rate_hz: rate of ``arm/state`` publications.
    """

    def __init__(
        self,
        session: zenoh.Session,
        head: Head | None = None,
        arms: Sequence[Arm] = (),
        ft: ForceTorque | None = None,
        robot: str = DEFAULT_ROBOT,
        wrench_rate_hz: float = 200.0,
        state_rate_hz: float = 20.0,
    ) -> None:
        self.head = head
        self.arms = {a.arm_id: a for a in arms}
        self.ft = ft
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        #: arm_id → monotonic time of the stop that holds it (absent: free to move)
        self._latched: dict[str, float] = {}
        #: arm_id → wall-clock time of the latest stop that holds it
        self._last_stop_unix: dict[str, float] = {}
        self._latch_lock = threading.Lock()
        self._nodes: list[NodeHandle] = []
        # one worker per arm: its moves run one after another, in the order they came
        self._pools = {
            a: ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"arm-{a}") for a in self.arms
        }
        self.wrench_rate_hz = wrench_rate_hz
        self.published_wrenches = 0
        if head is not None:
            n = NodeHandle(session, Node.HEAD, robot)
            self._frames = n.publisher("frame")
            n.serve("capture", self._capture, CaptureRequest)
            n.serve("look_at", self._look_at, LookAtRequest)
            self._nodes.append(n)
        if self.arms:
            n = NodeHandle(session, Node.ARM, robot)
            n.serve("state", self.arm_state, ArmRequest)
            n.serve("move", self.arm_move, CartesianMove)
            n.serve("stop", self.arm_stop, ArmRequest)
            n.serve("resume", self.arm_resume, ArmRequest)
            n.serve("home", self.arm_home, ArmRequest)
            self._start(self._publish_states, n.publisher("state"), state_rate_hz, "arm-state")
            self._nodes.append(n)
        if ft is not None:
            n = NodeHandle(session, Node.FT, robot)
            n.serve("bias", self._bias, Empty)
            self._start(self._publish_wrench, n.publisher("wrench"), wrench_rate_hz, "ft-wrench")
            self._nodes.append(n)

    # ---------------------------------------------------------------------------- head
    def _capture(self, req: CaptureRequest) -> RgbdFrame:
        assert self.head is not None
        frame = self.head.capture()
        if not req.with_labels and frame.labels is not None:
            frame = RgbdFrame(
                frame.rgb,
                frame.depth,
                frame.K,
                frame.T_world_cam,
                frame.stamp_s,
                None,
                frame.frame_id,
            )
        try:
            self._frames.put(frame)
        except Exception:
            log.warning("could not publish head/frame", exc_info=True)
        return frame

    def _look_at(self, req: LookAtRequest) -> Ack:
        assert self.head is not None
        self.head.look_at(req.target_world)
        return Ack(True, "")

    # ----------------------------------------------------------------------------- arm
    def _arm(self, arm_id: str) -> Arm:
        try:
            return self.arms[arm_id]
        except KeyError:
            raise DeviceError(f"no arm {arm_id!r}; this node has {sorted(self.arms)}") from None

    def arm_state(self, req: ArmRequest) -> ArmState:
        """``arm/state``: the named arm's state."""
        return self._arm(req.arm_id).state()

    def arm_move(self, req: CartesianMove) -> MoveOutcome:
        """``arm/move``: run the move on its arm's worker unless a stop holds the arm or its
        caller's deadline (:func:`bus.rpc.request_deadline`) passed; stopped at that deadline."""
        arm = self._arm(req.arm_id)
        return self._run(arm, lambda: arm.move(req), "move")

    def arm_home(self, req: ArmRequest) -> MoveOutcome:
        """``arm/home``: as :meth:`arm_move`, to the arm's home pose."""
        arm = self._arm(req.arm_id)
        return self._run(arm, arm.home, "home")

    def _refusal(self, arm: Arm, deadline: float | None) -> MoveOutcome | None:
        """Why a move may not start now (latched stop, passed deadline), or ``None``."""
        with self._latch_lock:
            since = self._latched.get(arm.arm_id)
        if since is not None:
            ago = time.monotonic() - since
            return self._not_moved(
                arm, f"the arm is stopped (arm/stop {ago:.1f} s ago); arm/resume releases it"
            )
        if deadline is not None and time.monotonic() >= deadline:
            return self._not_moved(
                arm,
                "dropped: its caller's deadline passed before it started",
                MoveStatus.FAILED,
            )
        return None

    def _not_moved(
        self, arm: Arm, reason: str, status: MoveStatus = MoveStatus.STOPPED
    ) -> MoveOutcome:
        """A move refused without moving: ``STOPPED`` (a stop holds the arm) or ``FAILED``
        (its caller's deadline passed: no one stopped it)."""
        try:
            T = arm.state().T_world_ee
        except Exception:  # the refusal still goes out; the pose is only informative
            log.debug("arm %s: no state for the refusal", arm.arm_id, exc_info=True)
            T = np.eye(4)
        return MoveOutcome(status, reason, None, np.asarray(T, dtype=np.float64))

    def _run(self, arm: Arm, fn: Callable[[], MoveOutcome], what: str) -> MoveOutcome:
        """Run ``fn`` in the arm's worker unless refused; stop it at the caller's deadline."""
        deadline = request_deadline()
        refused = self._refusal(arm, deadline)
        if refused is not None:
            log.info("arm %s: %s refused: %s", arm.arm_id, what, refused.reason)
            return refused

        started = threading.Event()

        def job() -> MoveOutcome:
            # checked again in the worker: the move may have waited behind another
            late = self._refusal(arm, deadline)
            if late is not None:
                return late
            started.set()
            return fn()

        future = self._pools[arm.arm_id].submit(job)
        if deadline is None:
            return future.result()
        try:
            return future.result(timeout=max(0.0, deadline - time.monotonic()))
        except FutureTimeout:
            if future.cancel():  # still queued behind another move: it never starts
                return self._not_moved(
                    arm, "dropped: its caller's deadline passed in the queue", MoveStatus.FAILED
                )
            if not started.wait(0.0):  # refused in the worker just now
                return future.result()
            log.warning(
                "arm %s: %s still running at its caller's deadline: stopping", arm.arm_id, what
            )
            arm.stop()
            out = future.result()
            if out.status is MoveStatus.STOPPED and not self.stopped(arm.arm_id):
                # the arm's own time-out, not an operator's stop (which latches)
                out = dataclasses.replace(
                    out, status=MoveStatus.FAILED, reason="stopped at its caller's deadline"
                )
            return out

    def arm_stop(self, req: ArmRequest) -> Ack:
        """``arm/stop``: stop the named arm (``"*"``: every arm) and hold it until
        :meth:`arm_resume`."""
        arms = list(self.arms.values()) if req.arm_id == "*" else [self._arm(req.arm_id)]
        now, wall = time.monotonic(), time.time()
        with self._latch_lock:
            for arm in arms:
                self._latched.setdefault(arm.arm_id, now)
                self._last_stop_unix[arm.arm_id] = wall
        for arm in arms:
            arm.stop()
        return Ack(True, "stopped")

    def arm_resume(self, req: ArmRequest) -> Ack:
        """Release the stop holding each arm named, unless it came after
        ``req.stops_before_unix_s`` (a stop sent after the command that asks to resume)."""
        arms = list(self.arms.values()) if req.arm_id == "*" else [self._arm(req.arm_id)]
        before = float(req.stops_before_unix_s)
        ahead = before - time.time()
        if ahead > RESUME_CLOCK_SLACK_S:  # from a future command: a stop sent after it would go
            log.warning("arm/resume refused: stops_before_unix_s %.1f s ahead of this clock", ahead)
            return Ack(
                False,
                f"stops_before_unix_s is {ahead:.1f} s ahead of this node's clock "
                f"(at most {RESUME_CLOCK_SLACK_S:.0f} s): resume refused, the arm stays stopped",
            )
        kept: list[str] = []
        with self._latch_lock:
            for arm in arms:
                last = self._last_stop_unix.get(arm.arm_id)
                if before > 0.0 and last is not None and last >= before:
                    kept.append(arm.arm_id)
                    continue
                self._latched.pop(arm.arm_id, None)
                self._last_stop_unix.pop(arm.arm_id, None)
        if kept:
            log.warning("arm/resume: %s stay stopped (a stop came after the command)", kept)
            return Ack(False, f"{', '.join(kept)} stay stopped: a stop came after the command")
        return Ack(True, "resumed")

    def stopped(self, arm_id: str) -> bool:
        """Whether ``arm_id`` is held by a stop (until ``arm/resume``)."""
        with self._latch_lock:
            return arm_id in self._latched

    def _publish_states(self, pub: Publisher) -> None:
        for arm in self.arms.values():
            pub.put(arm.state())

    # ------------------------------------------------------------------------------ ft
    def _bias(self, req: Empty) -> Ack:
        assert self.ft is not None
        self.ft.bias()
        return Ack(True, "biased")

    def _publish_wrench(self, pub: Publisher) -> None:
        assert self.ft is not None
        pub.put(self.ft.read())
        self.published_wrenches += 1

    # ------------------------------------------------------------------------ plumbing
    def _start(self, fn: object, pub: Publisher, rate_hz: float, name: str) -> None:
        period = 1.0 / rate_hz

        def loop() -> None:
            next_t = time.monotonic()
            while not self._stop.is_set():
                try:
                    fn(pub)  # type: ignore[operator]
                except Exception:
                    log.warning("%s: publication failed", name, exc_info=True)
                    self._stop.wait(0.5)
                next_t += period
                delay = next_t - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                else:
                    next_t = time.monotonic()

        t = threading.Thread(target=loop, name=name, daemon=True)
        t.start()
        self._threads.append(t)

    def close(self) -> None:
        """Stop publishing and serving; stop every arm."""
        self._stop.set()
        for arm in self.arms.values():
            try:
                arm.stop()
            except Exception:
                log.warning("arm stop failed on close", exc_info=True)
        for t in self._threads:
            t.join(timeout=2.0)
        for n in self._nodes:
            n.close()
        for pool in self._pools.values():
            pool.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> DriverNode:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
