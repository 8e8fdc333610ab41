"""The tree's leaves: one generic, non-blocking service call, plus checks and pure steps.

:class:`ServiceCall` is the only leaf that talks to the bus. It is configured with a
:class:`Call` — which service, how to build the request from the blackboard, what to do with
the reply — so one class serves every key (capture, segment, rank, push, ask, …):

* ``setup(bus=BusContext)`` makes the client (nothing connects in ``__init__``, so a tree can
  be built and drawn with nothing running);
* ``initialise()`` sends the request (or, when the service's node has left the bus, waits
  for it to come back, up to ``service_wait_s``);
* ``update()`` only polls: RUNNING until the reply, FAILURE with a readable
  ``feedback_message`` naming the service on an error reply, timeout, malformed reply or a
  reply the step cannot use;
* ``terminate()`` cancels a request still in flight (one whose call has an ``on_cancel``,
  a push, is kept in ``abandoned`` instead: its service may still be acting on it).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import py_trees
from py_trees.common import Status

from behaviours import blackboard as bbk
from bus.errors import (
    CodecError,
    IntersegError,
    RemoteError,
    RequestCancelled,
    RequestTimeout,
    ServiceUnavailable,
)
from bus.keys import DEFAULT_ROBOT, Node, key

if TYPE_CHECKING:
    # the bus's transport (zenoh, and the message classes through bus.rpc) is imported when
    # the tree is set up to run, not when it is built or drawn
    import zenoh

    from bus.node import LivelinessWatch
    from bus.rpc import Client, Pending

log = logging.getLogger(__name__)

Board = py_trees.blackboard.Client


class StepFailed(IntersegError):
    """A step cannot go on (a domain failure): the leaf fails with this message."""


@dataclass
class BusContext:
    """What the leaves need from the bus: a session, the robot name, who is alive.

    Attributes:
        session: an open zenoh session (the tree's own).
        robot: the ``<robot>`` key segment.
        watch: liveliness of every node (``None``: assume every node is alive).
    """

    session: zenoh.Session
    robot: str = DEFAULT_ROBOT
    watch: LivelinessWatch | None = None

    @classmethod
    def open(cls, session: zenoh.Session, robot: str = DEFAULT_ROBOT) -> BusContext:
        """A context that watches liveliness on ``session``."""
        from bus.node import LivelinessWatch

        return cls(session, robot, LivelinessWatch(session, robot))

    def is_alive(self, node: Node | str) -> bool:
        """Whether ``node`` has a liveliness token on the bus."""
        return True if self.watch is None else self.watch.is_alive(node)

    def client(self, node: Node | str, name: str, reply_type: type[Any]) -> Client[Any]:
        """A request client for ``<node>/<name>``."""
        from bus.rpc import Client

        return Client(self.session, key(node, name, self.robot), reply_type)

    def close(self) -> None:
        """Stop watching liveliness."""
        if self.watch is not None:
            self.watch.close()


@dataclass(frozen=True)
class Call:
    """One service a :class:`ServiceCall` leaf calls.

    Attributes:
        node: the node serving it.
        name: the service's name on that node (``capture``, ``segment``, …).
        reply_type: the reply message class.
        request: blackboard → request message; raise :class:`StepFailed` when the step
            cannot start (e.g. nothing to push).
        on_reply: (blackboard, reply) → a feedback message; raise :class:`StepFailed` when
            the reply says the step failed (e.g. a push that did not reach the object).
        timeout_s: how long the service may take, seconds.
        reads: blackboard keys ``request``/``on_reply`` read.
        writes: blackboard keys ``on_reply`` writes.
        on_cancel: called with the bus context when a request in flight is cancelled (e.g.
            stop the arm when a push is abandoned); must not block. A call that has one is a
            command the service may still be carrying out: its request is not dropped but
            kept in :attr:`ServiceCall.abandoned` (no longer re-sent), so the run can learn
            when the service has finished with it (:mod:`behaviours.run_watch`).
        waits_for: other nodes the service needs (a push needs the arm's driver): like its
            own node, the leaf waits for them to be on the bus before sending.
    """

    node: Node | str
    name: str
    reply_type: type[Any]
    request: Callable[[Board], Any]
    on_reply: Callable[[Board, Any], str]
    timeout_s: float = 10.0
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()
    on_cancel: Callable[[BusContext], None] | None = None
    waits_for: tuple[Node | str, ...] = ()

    @property
    def nodes(self) -> tuple[str, ...]:
        """The node serving the call, then the others it needs (``waits_for``)."""
        return tuple(n.value if isinstance(n, Node) else n for n in (self.node, *self.waits_for))

    @property
    def node_name(self) -> str:
        """The node as a string."""
        return self.node.value if isinstance(self.node, Node) else self.node

    @property
    def service(self) -> str:
        """``<node>/<name>``, for messages."""
        return f"{self.node_name}/{self.name}"


class ServiceCall(py_trees.behaviour.Behaviour):  # type: ignore[misc]
    """Call one service without blocking the tick (see the module docstring).

    Args:
        name: the node's human name.
        call: what to call and how, or a function that makes it, called when the leaf is set
            up or :attr:`call` is first read (a tree built only to be drawn then loads no
            message class).
        service_wait_s: how long to wait for the service's node to come back on the bus.
    """

    def __init__(
        self, name: str, call: Call | Callable[[], Call], service_wait_s: float = 60.0
    ) -> None:
        super().__init__(name=name)
        self._call: Call | None = None
        self._make_call = call
        self.service_wait_s = service_wait_s
        self.bb = self.attach_blackboard_client(name=name)
        if isinstance(call, Call):
            self._take(call)
        self._bus: BusContext | None = None
        self._client: Client[Any] | None = None
        self._pending: Pending[Any] | None = None
        self._error: str | None = None
        self._waiting_since = 0.0
        self.calls = 0
        self.last_reply: Any = None
        #: (the request's number, its pending reply) of the last request given up in flight
        #: whose call has an ``on_cancel``; its reply is still taken, never handled here
        self.abandoned: tuple[int, Pending[Any]] | None = None

    @property
    def call(self) -> Call:
        """What the leaf calls (made, and its blackboard keys registered, when first read)."""
        if self._call is None:
            made = self._make_call
            self._take(made if isinstance(made, Call) else made())
        assert self._call is not None
        return self._call

    @property
    def in_flight(self) -> Pending[Any] | None:
        """The request sent and not yet answered, cancelled or given up (``None``: none)."""
        return self._pending

    def _take(self, call: Call) -> None:
        self._call = call
        bbk.register(self.bb, reads=call.reads, writes=call.writes)

    # ------------------------------------------------------------------ lifecycle
    def setup(self, **kwargs: Any) -> None:
        """Make the client; ``kwargs['bus']`` is the :class:`BusContext`.

        Raises:
            KeyError: no bus context was given to ``tree.setup``.
        """
        bus = kwargs.get("bus")
        if not isinstance(bus, BusContext):
            raise KeyError(f"{self.name}: setup needs bus=BusContext(...), got {bus!r}")
        self._bus = bus
        self._client = bus.client(self.call.node, self.call.name, self.call.reply_type)

    def initialise(self) -> None:
        """Send the request (or start waiting for the service's node)."""
        self._pending = None
        self._error = None
        self._waiting_since = time.monotonic()
        if self._client is None or self._bus is None:
            self._error = f"{self.call.service}: not set up (tree.setup(bus=...) was not called)"
            return
        missing = self._missing()
        if not missing:
            self._send()
        else:
            self.feedback_message = f"waiting for the {missing} node to come back"

    def _missing(self) -> str:
        """The first node the call needs that is off the bus (``""``: none)."""
        assert self._bus is not None
        return next((n for n in self.call.nodes if not self._bus.is_alive(n)), "")

    def _send(self) -> None:
        assert self._client is not None
        try:
            msg = self.call.request(self.bb)
        except StepFailed as exc:
            self._error = str(exc)
            return
        except Exception as exc:
            log.exception("%s: building the %s request failed", self.name, self.call.service)
            self._error = f"{self.call.service}: cannot build the request: {exc}"
            return
        self._pending = self._client.request(msg, timeout_s=self.call.timeout_s)
        self.calls += 1
        self.feedback_message = f"asked {self.call.service}"

    def update(self) -> Status:
        """Poll the request; never blocks."""
        if self._error is not None:
            self.feedback_message = self._error
            return Status.FAILURE
        if self._pending is None:
            assert self._bus is not None
            waited = time.monotonic() - self._waiting_since
            missing = self._missing()
            if not missing:
                self._send()
                if self._error is not None:
                    self.feedback_message = self._error
                    return Status.FAILURE
                return Status.RUNNING
            if waited > self.service_wait_s:
                self.feedback_message = (
                    f"{self.call.service}: the {missing} node is not on the bus "
                    f"(waited {waited:.0f} s)"
                )
                return Status.FAILURE
            self.feedback_message = (
                f"{self.call.service}: waiting for the {missing} node to come back ({waited:.0f} s)"
            )
            return Status.RUNNING
        if not self._pending.poll():
            self.feedback_message = (
                f"waiting for {self.call.service} ({self._pending.elapsed_s:.0f} s)"
            )
            return Status.RUNNING
        pending, self._pending = self._pending, None
        try:
            reply = pending.result()
        except RemoteError as exc:
            self.feedback_message = f"{self.call.service} failed: {exc.message}"
            return Status.FAILURE
        except RequestTimeout:
            self.feedback_message = (
                f"{self.call.service}: no reply within {self.call.timeout_s:.0f} s"
            )
            return Status.FAILURE
        except ServiceUnavailable:
            self.feedback_message = (
                f"{self.call.service}: no service answered (is the {self.call.node_name} "
                "node running?)"
            )
            return Status.FAILURE
        except CodecError as exc:
            self.feedback_message = f"{self.call.service}: malformed reply: {exc}"
            return Status.FAILURE
        except RequestCancelled:
            self.feedback_message = f"{self.call.service}: cancelled"
            return Status.FAILURE
        self.last_reply = reply
        try:
            self.feedback_message = self.call.on_reply(self.bb, reply)
        except StepFailed as exc:
            self.feedback_message = str(exc)
            return Status.FAILURE
        except Exception as exc:
            log.exception("%s: handling the %s reply failed", self.name, self.call.service)
            self.feedback_message = f"{self.call.service}: unusable reply: {exc}"
            return Status.FAILURE
        return Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        """Cancel a request still in flight (one with an ``on_cancel`` is kept in
        :attr:`abandoned`: the reply it may still get says when the service was done)."""
        if self._pending is not None and not self._pending.poll():
            self.feedback_message = f"{self.call.service}: cancelled"
            if self.call.on_cancel is not None and self._bus is not None:
                self._pending.stop_resending()
                self.abandoned = (self.calls, self._pending)
                try:
                    self.call.on_cancel(self._bus)
                except Exception:
                    log.exception("%s: on_cancel failed", self.name)
            else:
                self._pending.cancel()
        self._pending = None


class Check(py_trees.behaviour.Behaviour):  # type: ignore[misc]
    """A condition on the blackboard: SUCCESS when it holds, else FAILURE.

    Args:
        name: a question a person can read ("Pushes left?").
        predicate: blackboard → (holds, why).
        reads: keys the predicate reads.
    """

    def __init__(
        self,
        name: str,
        predicate: Callable[[Board], tuple[bool, str]],
        reads: Iterable[str] = (),
    ) -> None:
        super().__init__(name=name)
        self.predicate = predicate
        self.bb = self.attach_blackboard_client(name=name)
        bbk.register(self.bb, reads=tuple(reads))

    def update(self) -> Status:
        """Evaluate the predicate."""
        try:
            ok, why = self.predicate(self.bb)
        except Exception as exc:
            log.exception("%s: check raised", self.name)
            ok, why = False, f"check failed: {exc}"
        self.feedback_message = why
        return Status.SUCCESS if ok else Status.FAILURE


class Compute(py_trees.behaviour.Behaviour):  # type: ignore[misc]
    """A short pure step on the blackboard (choose a target, fuse results, take stock).

    Args:
        name: what it does.
        fn: blackboard → feedback message; raise :class:`StepFailed` to fail.
        reads, writes: keys it reads and writes.
    """

    def __init__(
        self,
        name: str,
        fn: Callable[[Board], str],
        reads: Iterable[str] = (),
        writes: Iterable[str] = (),
    ) -> None:
        super().__init__(name=name)
        self.fn = fn
        self.bb = self.attach_blackboard_client(name=name)
        bbk.register(self.bb, reads=tuple(reads), writes=tuple(writes))

    def update(self) -> Status:
        """Run the step."""
        try:
            self.feedback_message = self.fn(self.bb)
        except StepFailed as exc:
            self.feedback_message = str(exc)
            return Status.FAILURE
        except Exception as exc:
            log.exception("%s: step raised", self.name)
            self.feedback_message = f"{self.name} failed: {exc}"
            return Status.FAILURE
        return Status.SUCCESS


@dataclass
class WrenchMonitor:
    """The latest force-torque reading, updated from the ``ft/wrench`` subscription.

    Attributes:
        max_force_N: a reading above this trips the guard.
        max_age_s: older readings are ignored.
    """

    max_force_N: float = 40.0
    max_age_s: float = 1.0
    force_N: float = 0.0
    at_s: float = field(default=0.0)
    tripped: str = ""

    def update(self, force_N: float) -> None:
        """Take a reading (|force|, newtons)."""
        self.force_N = float(force_N)
        self.at_s = time.monotonic()
        # not (|F| <= limit): a NaN reading trips the guard too
        if not self.force_N <= self.max_force_N and not self.tripped:
            self.tripped = f"|F| = {self.force_N:.1f} N > {self.max_force_N:.0f} N"

    def ok(self) -> bool:
        """Whether no unexpected wrench was seen."""
        return not self.tripped


class SafetyGuard(py_trees.decorators.EternalGuard):  # type: ignore[misc]
    """Runs its child only while no unexpected wrench was seen (checked before every tick).

    Once tripped it stays tripped: the run does not go on after an unexpected contact.
    """

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, monitor: WrenchMonitor):
        self.monitor = monitor
        super().__init__(name=name, child=child, condition=self._condition)

    def _condition(self) -> bool:
        ok = self.monitor.ok()
        if ok:
            age = time.monotonic() - self.monitor.at_s
            self.feedback_message = (
                f"|F| = {self.monitor.force_N:.1f} N"
                if age <= self.monitor.max_age_s
                else "no recent wrench"
            )
        else:
            self.feedback_message = f"unexpected wrench: {self.monitor.tripped}"
        return ok
