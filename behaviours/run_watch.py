"""What ends a run that the tree alone does not notice: a node it calls that left the bus and
did not come back, and a push left under way by a manipulation node that left.

The tree carries on around a service that is gone — a push that fails is given up, the time
budget still ends the run with a verdict — so :func:`behaviours.wiring.run_tree` checks a
:class:`RunWatch` after every tick:

* a node the tree calls that has been off the bus for longer than a leaf waits for it
  (``timeouts.service_wait_s``) fails the run, and so does one still gone when the run ends;
* when the manipulation node leaves while a ``manipulation/push`` request of the tree is in
  flight, or after one ended without an outcome, nothing will bring the arm back from above
  the table: :func:`send_arm_home` does, from the tree's session.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable
from typing import Any

import py_trees
import zenoh
from py_trees.common import Status

from behaviours.config import AppConfig
from behaviours.leaves import BusContext, ServiceCall, WrenchMonitor
from bus.errors import IntersegError
from bus.keys import Node, key
from bus.messages import Ack, ArmRequest, MoveOutcome, MoveStatus
from bus.rpc import Client, call

log = logging.getLogger(__name__)

PUSH_SERVICE = f"{Node.MANIPULATION.value}/push"


class RunWatch:
    """Which of the tree's nodes left the bus, and whether a push lost its service.

    Args:
        root: the tree; its ``manipulation/push`` leaves are watched.
        bus: the tree's bus context (its liveliness watch).
        nodes: the nodes the tree calls; each is watched from the first time it is seen on
            the bus (a node this set-up has none of, like the arm of a replay, is never
            missed).
        grace_s: how long a node may be off the bus before the run fails, seconds; the
            default run uses ``timeouts.service_wait_s``, as long as a leaf waits for it.
    """

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        bus: BusContext,
        nodes: Iterable[str],
        grace_s: float,
    ) -> None:
        self._bus = bus
        self._nodes = list(dict.fromkeys(nodes))
        self.grace_s = grace_s
        self._started = time.monotonic()
        self._seen: set[str] = set()
        self._gone_at: dict[str, float] = {}
        self._pushes = [
            n
            for n in root.iterate()
            if isinstance(n, ServiceCall) and n.call.service == PUSH_SERVICE
        ]
        # leaf → (its request count, its last reply) while a push request is in flight
        self._open: dict[int, tuple[int, Any]] = {}
        self._idle_calls: dict[int, int] = {}
        self._unanswered: set[tuple[int, int]] = set()
        self._handled: set[tuple[int, int]] = set()

    def after_tick(self) -> bool:
        """Take note of the tree and the bus now; ``True`` (once per push) when the
        manipulation node is gone while a push of the tree is in flight or ended without an
        outcome — the arm may be anywhere along the push."""
        now = time.monotonic()
        for n in self._nodes:
            if self._bus.is_alive(n):
                self._seen.add(n)
                self._gone_at.pop(n, None)
            elif n in self._seen:
                self._gone_at.setdefault(n, now)
        for leaf in self._pushes:
            k = id(leaf)
            if leaf.status is Status.RUNNING:
                if leaf.calls > self._idle_calls.get(k, 0) and k not in self._open:
                    self._open[k] = (leaf.calls, leaf.last_reply)
                    self._unanswered.clear()  # a new push plans from wherever the arm is
                continue
            if k in self._open:
                calls, before = self._open.pop(k)
                if leaf.last_reply is before:  # no outcome: lost, timed out, cancelled
                    self._unanswered.add((k, calls))
            self._idle_calls[k] = leaf.calls
        left = {(k, c) for k, (c, _) in self._open.items()} | self._unanswered
        left -= self._handled
        if left and not self._bus.is_alive(Node.MANIPULATION):
            self._handled |= left
            self._unanswered.clear()
            return True
        return False

    def _gone(self, n: str) -> str:
        at = self._gone_at[n] - self._started
        return f"the {n} node left the bus {at:.1f} s into the run"

    def lost_for_good(self) -> str:
        """Why the run must fail now: a node off the bus for longer than ``grace_s``, or
        ``""``."""
        now = time.monotonic()
        for n, at in self._gone_at.items():
            if now - at > self.grace_s:
                return f"{self._gone(n)} and was not back within {self.grace_s:g} s"
        return ""

    def lost_now(self) -> str:
        """Which node the run needed is off the bus now (``""``: none)."""
        gone = [self._gone(n) for n in self._gone_at]
        return f"{'; '.join(gone)} and is not back" if gone else ""


def send_arm_home(
    session: zenoh.Session,
    cfg: AppConfig,
    monitor: WrenchMonitor,
    arms: Iterable[str],
) -> str:
    """Bring the arm back after its push lost the manipulation node; what was done.

    ``arm/stop`` of every arm first (a move the lost service sent may still be running; the
    stop latches in the driver node), then — unless the wrench guard has tripped, after which
    the arm stays stopped — ``arm/resume`` (this stop is the tree's own cleanup) and
    ``arm/home`` of each arm, watched like a leaf under the guard: an unexpected wrench on the
    way stops every arm again.

    Args:
        session: the tree's session.
        cfg: the run's configuration (robot, timeouts, tick period).
        monitor: the wrench guard's monitor.
        arms: the arms to send home.
    """

    def arm_call(name: str, arm: str = "*") -> str:
        try:
            ack = call(
                session, key(Node.ARM, name, cfg.robot), ArmRequest(arm), Ack, cfg.timeouts.stop_s
            )
        except IntersegError as exc:
            return f"arm/{name} failed: {exc}"
        return "" if ack.ok else f"arm/{name}: {ack.message}"

    problem = arm_call("stop")
    if problem:
        return f"{problem}; nothing more sent to the arm"
    if not monitor.ok():
        return f"every arm stopped and left stopped (unexpected wrench: {monitor.tripped})"
    problem = arm_call("resume")
    if problem:
        return f"every arm stopped; {problem}, so it stays stopped"
    client = Client(session, key(Node.ARM, "home", cfg.robot), MoveOutcome)
    done = []
    for arm in arms:
        pending = client.request(ArmRequest(arm), cfg.timeouts.push_s)
        while not pending.poll():
            if not monitor.ok():
                pending.cancel()
                arm_call("stop")
                return f"every arm stopped on the way home (unexpected wrench: {monitor.tripped})"
            time.sleep(cfg.tick_period_s)
        try:
            out = pending.result()
        except IntersegError as exc:
            arm_call("stop")
            return f"arm/home {arm} failed ({exc}): every arm stopped"
        if out.status is not MoveStatus.REACHED:
            arm_call("stop")
            return f"arm/home {arm}: {out.status.value}: {out.reason}: every arm stopped"
        done.append(arm)
    return f"the tree stopped the arm, released its own stop and sent {', '.join(done)} home"
