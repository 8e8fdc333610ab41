"""A node on the bus: its liveliness token, its services, publishers and subscriptions."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import zenoh

from bus.codec import decode, encode
from bus.errors import CodecError, ServiceUnavailable
from bus.keys import DEFAULT_ROBOT, Node, key, liveliness_key, liveliness_pattern, node_of
from bus.rpc import Client, Server, serve

log = logging.getLogger(__name__)

M = TypeVar("M")


class Publisher:
    """Publishes encoded messages on one key."""

    def __init__(self, session: zenoh.Session, keyexpr: str) -> None:
        self.keyexpr = keyexpr
        self._pub = session.declare_publisher(keyexpr)

    def put(self, msg: Any) -> None:
        """Encode and publish ``msg``."""
        self._pub.put(encode(msg))

    def close(self) -> None:
        """Undeclare the publisher."""
        try:
            self._pub.undeclare()
        except Exception:
            log.debug("undeclare %s failed", self.keyexpr, exc_info=True)


class Subscription:
    """Decodes messages on one key and hands them to a callback; malformed ones are counted."""

    def __init__(
        self,
        session: zenoh.Session,
        keyexpr: str,
        msg_type: type[M],
        callback: Callable[[M], None],
    ) -> None:
        self.keyexpr = keyexpr
        self.malformed = 0
        self._type = msg_type
        self._callback = callback
        self._sub = session.declare_subscriber(keyexpr, zenoh.handlers.Callback(self._on_sample))

    def _on_sample(self, sample: zenoh.Sample) -> None:
        # Nothing may escape a zenoh callback: a sample that does not decode is counted.
        try:
            msg = decode(sample.payload.to_bytes(), self._type)
        except CodecError as exc:
            self.malformed += 1
            log.warning("%s: malformed sample ignored: %s", self.keyexpr, exc)
            return
        except Exception:  # decode promises CodecError only; a lapse is still a bad sample
            self.malformed += 1
            log.exception("%s: malformed sample ignored (not a CodecError)", self.keyexpr)
            return
        try:
            self._callback(msg)
        except Exception:
            log.exception("%s: subscriber callback raised", self.keyexpr)

    def close(self) -> None:
        """Undeclare the subscriber."""
        try:
            self._sub.undeclare()
        except Exception:
            log.debug("undeclare %s failed", self.keyexpr, exc_info=True)


class NodeHandle:
    """One node of the system: declares its liveliness token and owns its entities.

    Use as a context manager; closing undeclares everything (the token last goes away when
    the session closes, so the others see the node leave).
    """

    def __init__(
        self, session: zenoh.Session, node: Node | str, robot: str = DEFAULT_ROBOT
    ) -> None:
        self.session = session
        self.node = node.value if isinstance(node, Node) else node
        self.robot = robot
        self._entities: list[Server | Publisher | Subscription] = []
        self._token = session.liveliness().declare_token(liveliness_key(self.node, robot))

    def key(self, name: str) -> str:
        """The key expression of ``name`` on this node."""
        return key(self.node, name, self.robot)

    def serve(self, name: str, handler: Callable[[Any], Any], request_type: type[Any]) -> Server:
        """Serve ``handler`` at ``<this node>/<name>``."""
        server = serve(self.session, self.key(name), handler, request_type)
        self._entities.append(server)
        return server

    def publisher(self, name: str) -> Publisher:
        """A publisher at ``<this node>/<name>``."""
        pub = Publisher(self.session, self.key(name))
        self._entities.append(pub)
        return pub

    def subscribe(
        self,
        node: Node | str,
        name: str,
        msg_type: type[M],
        callback: Callable[[M], None],
    ) -> Subscription:
        """Subscribe to ``<node>/<name>`` of this robot."""
        sub = Subscription(self.session, key(node, name, self.robot), msg_type, callback)
        self._entities.append(sub)
        return sub

    def client(self, node: Node | str, name: str, reply_type: type[M]) -> Client[M]:
        """A request client for ``<node>/<name>`` of this robot."""
        return Client(self.session, key(node, name, self.robot), reply_type)

    def close(self) -> None:
        """Undeclare every entity and the liveliness token."""
        for entity in reversed(self._entities):
            entity.close()
        self._entities.clear()
        try:
            self._token.undeclare()
        except Exception:
            log.debug("token undeclare failed", exc_info=True)

    def __enter__(self) -> NodeHandle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def alive_nodes(
    session: zenoh.Session, robot: str = DEFAULT_ROBOT, timeout_s: float = 1.0
) -> set[str]:
    """The nodes of ``robot`` whose liveliness tokens are visible now."""
    found: set[str] = set()
    try:
        replies = session.liveliness().get(liveliness_pattern(robot), timeout=timeout_s)
        for reply in replies:
            if reply.ok is not None:
                found.add(node_of(str(reply.ok.key_expr)))
    except Exception:
        log.debug("liveliness query failed", exc_info=True)
    return found


def wait_for(
    session: zenoh.Session,
    nodes: Iterable[Node | str],
    timeout_s: float = 10.0,
    robot: str = DEFAULT_ROBOT,
    poll_s: float = 0.1,
) -> None:
    """Wait until every node in ``nodes`` has declared its liveliness token.

    Raises:
        ServiceUnavailable: naming the nodes still missing after ``timeout_s``.
    """
    want = {n.value if isinstance(n, Node) else n for n in nodes}
    deadline = time.monotonic() + timeout_s
    missing = want
    while True:
        missing = want - alive_nodes(session, robot, timeout_s=min(1.0, timeout_s))
        if not missing or time.monotonic() >= deadline:
            break
        time.sleep(poll_s)
    if missing:
        raise ServiceUnavailable(
            f"nodes not on the bus after {timeout_s:.1f} s: {', '.join(sorted(missing))}"
        )


class LivelinessWatch:
    """Which nodes are on the bus: liveliness put/delete events (tokens declared before the
    watch included, ``history=True``), plus a liveliness query every ``refresh_s`` on a
    background thread in case an event was missed (a busy peer, a slow start).

    Args:
        session: the session to watch from.
        robot: the ``<robot>`` key segment.
        refresh_s: seconds between the background queries (2: a missed event is mended
            well within a service's wait for its node).
    """

    def __init__(
        self, session: zenoh.Session, robot: str = DEFAULT_ROBOT, refresh_s: float = 2.0
    ) -> None:
        self._session = session
        self._robot = robot
        self._lock = threading.Lock()
        self._alive: set[str] = set()
        self._gone_at: dict[str, float] = {}
        self._stop = threading.Event()
        self._sub = session.liveliness().declare_subscriber(
            liveliness_pattern(robot), zenoh.handlers.Callback(self._on_sample), history=True
        )
        self._thread = threading.Thread(
            target=self._refresh, args=(refresh_s,), name="liveliness-watch", daemon=True
        )
        self._thread.start()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            name = node_of(str(sample.key_expr))
            with self._lock:
                if sample.kind == zenoh.SampleKind.PUT:
                    self._alive.add(name)
                else:
                    self._alive.discard(name)
                    self._gone_at[name] = time.monotonic()
        except Exception:
            log.debug("liveliness sample ignored", exc_info=True)

    def _refresh(self, period_s: float) -> None:
        while not self._stop.wait(period_s):
            t0 = time.monotonic()
            found = alive_nodes(self._session, self._robot, timeout_s=1.0)
            with self._lock:
                # a node that left while the query ran is not brought back by it
                self._alive |= {n for n in found if self._gone_at.get(n, 0.0) < t0}

    def is_alive(self, node: Node | str) -> bool:
        """Whether ``node`` is on the bus now."""
        name = node.value if isinstance(node, Node) else node
        with self._lock:
            return name in self._alive

    def close(self) -> None:
        """Stop watching (waits for the background query to finish)."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=3.0)
        try:
            self._sub.undeclare()
        except Exception:
            log.debug("undeclare failed", exc_info=True)
