"""What ends a run that the tree alone does not notice, and what brings the arm back from a
push that did not end by itself: a node the tree calls that left the bus and did not come
back, a push left under way by a manipulation node that left, a push the driver node's
death ended above the table, and a push the tree gave up in flight.

The tree carries on around a service that is gone — a push that fails is given up, the time
budget still ends the run with a verdict — so :func:`behaviours.tree_run.run_tree` checks a
:class:`RunWatch` after every tick:

* a node the tree calls that has been off the bus for longer than a leaf waits for it
  (``timeouts.service_wait_s``) fails the run, and so does one still gone when the run ends;
* when the manipulation node leaves while a ``manipulation/push`` request of the tree is in
  flight, or after one ended without an outcome, nothing will bring the arm back from above
  the table: :func:`send_arm_home` does, from the tree's session;
* when the arm's driver node left the bus during a push that then ended without pushing
  (its moves failed: the arm halted wherever it was), :func:`send_arm_home` brings the arm
  home once the driver is back and no other push is under way.

When the tree itself gives up a push in flight — the time budget ends it, a lost node ends
the run, the wrench guard trips, Ctrl-C — the push leaf's cancel sends ``arm/stop`` (which
latches in the driver node) and keeps the request (:attr:`ServiceCall.abandoned`).
:func:`end_abandoned_pushes` then waits for the manipulation service to end it (its stopped
move ends the push at once; a push still being planned ends at its first move, refused by
the latch), and only then — so that nothing the service had under way can move the arm after
it — releases the tree's stop and sends the arm home, watching the wrench guard; after a
guard trip or Ctrl-C it only waits a moment for the push to end and leaves the arm stopped.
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
from bus.manipulation_msgs import PushOutcome, PushStatus
from bus.messages import Ack, ArmRequest, MoveOutcome, MoveStatus
from bus.rpc import Client, Pending, call
from bus.wording import prefixed

log = logging.getLogger(__name__)

PUSH_SERVICE = f"{Node.MANIPULATION.value}/push"

#: why :meth:`RunWatch.after_tick` asks for the arm to be brought home
MANIPULATION_LEFT = "the manipulation node left the bus during a push"
DRIVER_BACK = "the arm's driver node is back after it left the bus during a push"


class RunWatch:
    """Which of the tree's nodes left the bus, and whether a push lost its service or its
    arm.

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
        # pushes (leaf, request count) that ended without an outcome
        self._unanswered: set[tuple[int, int]] = set()
        # pushes during which the arm node was off the bus, and those of them that ended
        # without pushing (the arm halted where the driver's death left it)
        self._arm_gone_in: set[tuple[int, int]] = set()
        self._stranded: set[tuple[int, int]] = set()
        # pushes whose arm has been dealt with (sent home, or left stopped)
        self._handled: set[tuple[int, int]] = set()

    def is_alive(self, node: Node | str) -> bool:
        """Whether ``node`` is on the bus now."""
        return self._bus.is_alive(node)

    def _missed(self, node: Node) -> bool:
        return node.value in self._gone_at

    def after_tick(self) -> str:
        """Take note of the tree and the bus now; why the arm must be brought home now
        (:data:`MANIPULATION_LEFT`, :data:`DRIVER_BACK`; once per push), or ``""``.

        * :data:`MANIPULATION_LEFT`: the manipulation node is gone while a push of the tree
          is in flight or ended without an outcome — the arm may be anywhere along the push;
        * :data:`DRIVER_BACK`: the arm node left the bus during a push that then ended
          without pushing, is back, and no push is in flight.
        """
        now = time.monotonic()
        for n in self._nodes:
            if self._bus.is_alive(n):
                self._seen.add(n)
                self._gone_at.pop(n, None)
            elif n in self._seen:
                self._gone_at.setdefault(n, now)
        arm_gone = self._missed(Node.ARM)
        for leaf in self._pushes:
            k = id(leaf)
            if leaf.status is Status.RUNNING:
                if leaf.calls > self._idle_calls.get(k, 0) and k not in self._open:
                    self._open[k] = (leaf.calls, leaf.last_reply)
                    # a new push plans from wherever the arm is
                    self._unanswered.clear()
                    self._stranded.clear()
                if k in self._open and arm_gone:
                    self._arm_gone_in.add((k, self._open[k][0]))
                continue
            if k in self._open:
                calls, before = self._open.pop(k)
                reply = leaf.last_reply
                if reply is before:  # no outcome: lost, timed out, cancelled
                    self._unanswered.add((k, calls))
                if arm_gone:
                    self._arm_gone_in.add((k, calls))
                pushed = reply is not before and (
                    isinstance(reply, PushOutcome) and reply.status is PushStatus.PUSHED
                )
                if (k, calls) in self._arm_gone_in and not pushed:
                    self._stranded.add((k, calls))
            self._idle_calls[k] = leaf.calls
        left = {(k, c) for k, (c, _) in self._open.items()} | self._unanswered
        left -= self._handled
        if left and not self._bus.is_alive(Node.MANIPULATION):
            self._handled |= left
            self._unanswered.clear()
            return MANIPULATION_LEFT
        stranded = self._stranded - self._handled
        if stranded and not self._open and not arm_gone and self._bus.is_alive(Node.ARM):
            self._handled |= stranded
            self._stranded.clear()
            return DRIVER_BACK
        return ""

    def take_abandoned(self) -> list[Pending[Any]]:
        """The push requests the tree gave up in flight (:attr:`ServiceCall.abandoned`) whose
        arm nobody has dealt with yet; from now on they count as dealt with."""
        out: list[Pending[Any]] = []
        for leaf in self._pushes:
            if leaf.abandoned is None:
                continue
            calls, pending = leaf.abandoned
            k = (id(leaf), calls)
            if k not in self._handled:
                self._handled.add(k)
                out.append(pending)
        return out

    def _gone(self, names: list[str]) -> str:
        at = min(self._gone_at[n] for n in names) - self._started
        order = {n: i for i, n in enumerate(self._nodes)}  # as configured, not as noticed
        names = sorted(names, key=lambda n: order.get(n, len(order)))
        if len(names) == 1:
            return f"the {names[0]} node left the bus {at:.1f} s into the run"
        listed = f"{', '.join(names[:-1])} and {names[-1]}"
        return f"the {listed} nodes left the bus {at:.1f} s into the run"

    def lost_for_good(self) -> str:
        """Why the run must fail now: a node off the bus for longer than ``grace_s`` (with
        every other node off the bus now), or ``""``."""
        now = time.monotonic()
        if not any(now - at > self.grace_s for at in self._gone_at.values()):
            return ""
        names = list(self._gone_at)
        verb = "was" if len(names) == 1 else "were"
        return f"{self._gone(names)} and {verb} not back within {self.grace_s:g} s"

    def lost_now(self) -> str:
        """Which nodes the run needed are off the bus now (``""``: none)."""
        names = list(self._gone_at)
        if not names:
            return ""
        return f"{self._gone(names)} and {'is' if len(names) == 1 else 'are'} not back"


def _arm_call(session: zenoh.Session, cfg: AppConfig, name: str, arm: str = "*") -> str:
    """``arm/<name>`` (stop, resume) of ``arm``; what went wrong, or ``""``."""
    try:
        ack = call(
            session, key(Node.ARM, name, cfg.robot), ArmRequest(arm), Ack, cfg.timeouts.stop_s
        )
    except IntersegError as exc:
        return f"arm/{name} failed: {exc}"
    return "" if ack.ok else f"arm/{name}: {ack.message}"


def release_stops_at_start(session: zenoh.Session, cfg: AppConfig) -> str:
    """A run begins: the operator's new command releases a stop that held the arms from
    before it (the manipulation node never releases a stop it did not send); what went
    wrong, or ``""``."""
    return _arm_call(session, cfg, "resume")


def send_arm_home(
    session: zenoh.Session,
    cfg: AppConfig,
    monitor: WrenchMonitor,
    arms: Iterable[str],
) -> str:
    """Bring the arm back after its push lost the manipulation node, its driver or the tree;
    what was done.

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
    problem = _arm_call(session, cfg, "stop")
    if problem:
        return f"{problem}; nothing more sent to the arm"
    if not monitor.ok():
        return f"every arm stopped and left stopped (unexpected wrench: {monitor.tripped})"
    problem = _arm_call(session, cfg, "resume")
    if problem:
        return f"every arm stopped; {problem}, so it stays stopped"
    client = Client(session, key(Node.ARM, "home", cfg.robot), MoveOutcome)
    done = []
    for arm in arms:
        pending = client.request(ArmRequest(arm), cfg.timeouts.push_s)
        while not pending.poll():
            if not monitor.ok():
                pending.cancel()
                _arm_call(session, cfg, "stop")
                return f"every arm stopped on the way home (unexpected wrench: {monitor.tripped})"
            time.sleep(cfg.tick_period_s)
        try:
            out = pending.result()
        except IntersegError as exc:
            _arm_call(session, cfg, "stop")
            return f"arm/home {arm} failed ({exc}): every arm stopped"
        if out.status is not MoveStatus.REACHED:
            _arm_call(session, cfg, "stop")
            return f"arm/home {arm}: {prefixed(out.status.value, out.reason)}: every arm stopped"
        done.append(arm)
    return f"the tree stopped the arm, released its own stop and sent {', '.join(done)} home"


def _ending(pending: Pending[Any]) -> str:
    """How a push the tree gave up ended, as far as its reply says."""
    if not pending.poll():
        return "had not ended"
    try:
        out = pending.result()
    except IntersegError as exc:
        return f"got no outcome ({exc})"
    if not isinstance(out, PushOutcome):
        return f"ended with an unexpected reply ({type(out).__name__})"
    if out.status is PushStatus.STOPPED:
        return f"was stopped during its {out.stage}" if out.stage else "was stopped before it moved"
    if out.status is PushStatus.PUSHED:
        return "was completed before the stop reached it"
    return f"ended {out.status.value}" + (f": {out.reason}" if out.reason else "")


def end_abandoned_pushes(
    session: zenoh.Session,
    cfg: AppConfig,
    watch: RunWatch,
    monitor: WrenchMonitor,
    arms: Iterable[str],
    send_home: bool = True,
) -> str:
    """End the pushes the tree gave up in flight (see the module docstring); what was done,
    ``""`` when there was none.

    Waits for each push's reply — as long as the push itself was given (its request's
    timeout), or until the manipulation node leaves the bus — then, with ``send_home``,
    :func:`send_arm_home`; a push that does not end leaves every arm stopped (the latch holds
    whatever the service still sends). Without ``send_home`` (Ctrl-C, a guard trip: the arm
    is only stopped) it waits at most ``timeouts.stop_s``, so the service ends the push while
    the bus is still up, and sends nothing more.

    Args:
        session: the tree's session.
        cfg: the run's configuration.
        watch: the run's watch (which pushes were given up, who is on the bus).
        monitor: the wrench guard's monitor (a trip while waiting: the arm stays stopped).
        arms: the arms to send home.
        send_home: release the tree's stop and send the arm home once the push has ended.
    """
    pendings = watch.take_abandoned()
    if not pendings:
        return ""
    t0 = time.monotonic()
    limit = None if send_home else t0 + cfg.timeouts.stop_s
    left = ""
    while not all(p.poll() for p in pendings):
        if not watch.is_alive(Node.MANIPULATION):
            left = " (the manipulation node left the bus)"
            break
        if (send_home and not monitor.ok()) or (limit is not None and time.monotonic() >= limit):
            break
        time.sleep(cfg.tick_period_s)
    ended = "; ".join(dict.fromkeys(_ending(p) for p in pendings))
    if not left and not all(p.poll() for p in pendings):
        # the stop latched in the driver refuses whatever the service still sends
        ended += f" within {time.monotonic() - t0:.0f} s: the stop holds what it still sends"
    what = f"the push under way {ended}{left}"
    if not send_home:  # the arm stays stopped, as the caller's verdict says
        return what
    if not left and not all(p.poll() for p in pendings):
        if not monitor.ok():
            return f"{what}; every arm left stopped (unexpected wrench: {monitor.tripped})"
        return f"{what}; every arm left stopped"
    return f"{what}; {send_arm_home(session, cfg, monitor, arms)}"
