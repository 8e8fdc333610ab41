"""Request/reply over zenoh queryables.

A server decodes the request, calls a pure handler, encodes the reply; any exception in the
handler (or a malformed request) becomes an error reply, so the service keeps serving. A client
call returns a :class:`Pending` result that a behaviour-tree leaf can poll without blocking.

zenoh 1.10 traps handled here: the server drops each query after replying (otherwise the
caller waits for its whole timeout); the client uses a callback handler rather than a channel
(``try_recv`` on a finished query's channel raises ``ZError``); replies arriving after the
caller's timeout or cancel are ignored.

Every request carries its caller's timeout and wall-clock deadline (the query's attachment,
``"<timeout s>;<unix deadline s>"`` in ASCII); the server turns the earlier of the two into a
deadline on its own monotonic clock, which a handler reads with :func:`request_deadline` — so
work that waited (in transit, behind another query on the same key, in an arm's queue) can be
dropped once nobody waits for it any more. Across machines the wall-clock part assumes clocks
synchronised (NTP); a skewed clock makes requests expire early, never late.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, Generic, TypeVar

import zenoh

from bus.codec import decode, encode
from bus.errors import (
    CodecError,
    IntersegError,
    RemoteError,
    RequestCancelled,
    RequestTimeout,
    ServiceUnavailable,
)
from bus.messages import ErrorReply

log = logging.getLogger(__name__)

Req = TypeVar("Req")
Rep = TypeVar("Rep")

# A request that no queryable matched is re-sent for this long (a node's liveliness token
# can be seen before its queryables have propagated); an absent service fails after it.
DISCOVERY_WINDOW_S = 1.0
RESEND_DELAY_S = 0.05
# The longest timeout a request may declare: a larger (or unreadable) one counts as this.
MAX_DECLARED_TIMEOUT_S = 3600.0

_handling = threading.local()


def request_deadline() -> float | None:
    """The ``time.monotonic()`` deadline of the request this thread is handling, or ``None``
    (not in a handler, or the caller declared no timeout)."""
    deadline = getattr(_handling, "deadline", None)
    return deadline if isinstance(deadline, float) else None


@contextlib.contextmanager
def handling(timeout_s: float | None) -> Iterator[None]:
    """Run the block as the handler of a request whose caller has ``timeout_s`` seconds left
    (``None``: no deadline; 0 or less: already passed), as :func:`request_deadline` reads it.
    Every :class:`Server` runs its handler in it; a node's handlers called in process can be."""
    _handling.deadline = None if timeout_s is None else time.monotonic() + timeout_s
    try:
        yield
    finally:
        _handling.deadline = None


def _declared_timeout(query: zenoh.Query) -> float | None:
    """What is left of the caller's time from the query's attachment, seconds (the lesser
    of its timeout and its wall-clock deadline less now); ``None`` when absent."""
    try:
        att = query.attachment
        if att is None:
            return None
        raw = att.to_bytes()
        if not raw or len(raw) > 64:
            return MAX_DECLARED_TIMEOUT_S
        parts = [float(v) for v in raw.decode("ascii").split(";")]
    except (ValueError, UnicodeDecodeError):
        return MAX_DECLARED_TIMEOUT_S
    except Exception:  # no readable attachment: the request has no deadline
        log.debug("query attachment unreadable", exc_info=True)
        return None
    if len(parts) > 1:
        parts[1] -= time.time()
    value = min(parts)
    if value != value or value <= 0.0:  # NaN or not positive: already expired
        return 0.0
    return min(value, MAX_DECLARED_TIMEOUT_S)


def _attachment(remaining_s: float) -> bytes:
    """The attachment of a request with ``remaining_s`` seconds left."""
    remaining_s = max(0.0, remaining_s)
    return f"{remaining_s:.3f};{time.time() + remaining_s:.3f}".encode("ascii")


class Server:
    """A queryable serving one key with a handler; close it to stop serving."""

    def __init__(
        self,
        session: zenoh.Session,
        keyexpr: str,
        handler: Callable[[Any], Any],
        request_type: type[Any],
    ) -> None:
        self.keyexpr = keyexpr
        self._handler = handler
        self._request_type = request_type
        self.served = 0
        self.errors = 0
        self._queryable = session.declare_queryable(
            keyexpr, zenoh.handlers.Callback(self._on_query), complete=True
        )

    def _on_query(self, query: zenoh.Query) -> None:
        # Nothing may escape a zenoh callback: every path replies, then drops the query.
        try:
            try:
                payload = query.payload
                if payload is None:
                    raise CodecError("request has no payload")
                request = decode(payload.to_bytes(), self._request_type)
                with handling(_declared_timeout(query)):
                    reply = self._handler(request)
                body = encode(reply)
            except CodecError as exc:
                self.errors += 1
                log.warning("%s: malformed request: %s", self.keyexpr, exc)
                query.reply_err(encode(ErrorReply("malformed", str(exc))))
            except IntersegError as exc:
                self.errors += 1
                log.info("%s: request failed: %s", self.keyexpr, exc)
                query.reply_err(encode(ErrorReply(type(exc).__name__, str(exc))))
            except Exception as exc:
                self.errors += 1
                log.exception("%s: handler raised", self.keyexpr)
                query.reply_err(encode(ErrorReply(type(exc).__name__, f"{exc}")))
            else:
                self.served += 1
                query.reply(query.key_expr, body)
        except Exception:
            log.exception("%s: could not reply", self.keyexpr)
        finally:
            try:
                query.drop()
            except Exception:
                log.debug("%s: drop failed", self.keyexpr, exc_info=True)

    def close(self) -> None:
        """Stop serving."""
        try:
            self._queryable.undeclare()
        except Exception:
            log.debug("undeclare %s failed", self.keyexpr, exc_info=True)

    def __enter__(self) -> Server:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(
    session: zenoh.Session,
    keyexpr: str,
    handler: Callable[[Any], Any],
    request_type: type[Any],
) -> Server:
    """Serve ``handler`` on ``keyexpr``; see :class:`Server`."""
    return Server(session, keyexpr, handler, request_type)


class Pending(Generic[Rep]):
    """The result of a request that is under way.

    ``poll()`` never blocks; ``result()`` returns the reply or raises ``RemoteError``,
    ``RequestTimeout``, ``RequestCancelled``, ``ServiceUnavailable`` or ``CodecError``.
    """

    def __init__(self, keyexpr: str, reply_type: type[Rep], timeout_s: float) -> None:
        self.keyexpr = keyexpr
        self._reply_type = reply_type
        self._deadline = time.monotonic() + timeout_s
        self._timeout_s = timeout_s
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._value: Rep | None = None
        self._error: IntersegError | None = None
        self.token = zenoh.CancellationToken()
        self.started_s = time.monotonic()
        self._resend: Callable[[], None] | None = None

    # zenoh callbacks ---------------------------------------------------------------------
    def _on_reply(self, reply: zenoh.Reply) -> None:
        try:
            with self._lock:
                if self._done.is_set():
                    log.debug("%s: late reply ignored", self.keyexpr)
                    return
                if reply.ok is not None:
                    try:
                        self._value = decode(reply.ok.payload.to_bytes(), self._reply_type)
                    except CodecError as exc:
                        self._error = CodecError(f"{self.keyexpr}: malformed reply: {exc}")
                else:
                    assert reply.err is not None
                    raw = reply.err.payload.to_bytes()
                    if raw == b"Timeout":  # zenoh's own query timeout, not the service's
                        self._error = RequestTimeout(
                            f"{self.keyexpr}: no reply within {self._timeout_s:.1f} s"
                        )
                    else:
                        self._error = _remote_error(self.keyexpr, raw)
                self._done.set()
        except Exception:
            log.exception("%s: reply handling failed", self.keyexpr)

    def _on_finished(self) -> None:
        with self._lock:
            if self._done.is_set():
                return
            now = time.monotonic()
            if (
                self._resend is not None
                and now - self.started_s < DISCOVERY_WINDOW_S
                and now < self._deadline - RESEND_DELAY_S
            ):
                # No queryable matched yet: a service whose liveliness token is visible may
                # not have its queryable propagated. Ask again shortly, until the window ends.
                timer = threading.Timer(RESEND_DELAY_S, self._resend)
                timer.daemon = True
                timer.start()
                return
            if now >= self._deadline - 1e-3:  # zenoh's backstop timeout
                self._error = RequestTimeout(
                    f"{self.keyexpr}: no reply within {self._timeout_s:.1f} s"
                )
            else:
                self._error = ServiceUnavailable(f"{self.keyexpr}: no service answered")
            self._done.set()

    # caller side ----------------------------------------------------------------------
    def poll(self) -> bool:
        """Whether the request has finished (reply, error, timeout or cancel)."""
        if self._done.is_set():
            return True
        if time.monotonic() >= self._deadline:
            with self._lock:
                if not self._done.is_set():
                    self._error = RequestTimeout(
                        f"{self.keyexpr}: no reply within {self._timeout_s:.1f} s"
                    )
                    self._done.set()
            return True
        return False

    def wait(self, timeout_s: float | None = None) -> Rep:
        """Block until the request finishes (at most ``timeout_s`` more) and return the reply."""
        limit = self._deadline - time.monotonic()
        if timeout_s is not None:
            limit = min(limit, timeout_s)
        self._done.wait(max(0.0, limit))
        self.poll()
        if not self._done.is_set():
            raise RequestTimeout(f"{self.keyexpr}: still waiting after {timeout_s} s")
        return self.result()

    def result(self) -> Rep:
        """The reply; raises the request's error. Only valid once :meth:`poll` is true."""
        if not self.poll():
            raise RuntimeError(f"{self.keyexpr}: result() before the request finished")
        if self._error is not None:
            raise self._error
        assert self._value is not None
        return self._value

    def stop_resending(self) -> None:
        """Send the request no more: a re-send the discovery window would still make is not
        made. Unlike :meth:`cancel`, the reply to what was sent is still taken (a caller that
        gave up on a command can still learn when its service finished with it)."""
        with self._lock:
            self._resend = None

    def cancel(self) -> None:
        """Give up on the request; a reply arriving later is ignored."""
        with self._lock:
            if not self._done.is_set():
                self._error = RequestCancelled(f"{self.keyexpr}: cancelled")
                self._done.set()
        try:
            self.token.cancel()
        except Exception:
            log.debug("cancel token failed", exc_info=True)

    @property
    def elapsed_s(self) -> float:
        """Seconds since the request was sent."""
        return time.monotonic() - self.started_s


def _remote_error(keyexpr: str, payload: bytes) -> IntersegError:
    try:
        err = decode(payload, ErrorReply)
        return RemoteError(keyexpr, f"{err.kind}: {err.message}")
    except CodecError:
        return RemoteError(keyexpr, payload[:200].decode("utf-8", "replace"))


class Client(Generic[Rep]):
    """Sends requests to one key and decodes replies of one type."""

    def __init__(self, session: zenoh.Session, keyexpr: str, reply_type: type[Rep]) -> None:
        self.session = session
        self.keyexpr = keyexpr
        self.reply_type = reply_type

    def request(self, msg: Any, timeout_s: float = 5.0) -> Pending[Rep]:
        """Send ``msg``; returns at once with a :class:`Pending` result."""
        pending: Pending[Rep] = Pending(self.keyexpr, self.reply_type, timeout_s)
        payload = encode(msg)

        def send() -> None:
            if pending._done.is_set() or pending._resend is None:  # finished, or not re-sent
                return
            try:
                self.session.get(
                    self.keyexpr,
                    # direct: no Python thread per request (a tick stays cheap)
                    zenoh.handlers.Callback(
                        pending._on_reply, pending._on_finished, indirect=False
                    ),
                    payload=payload,
                    # what is left of the caller's timeout (a resend has less)
                    attachment=_attachment(pending._deadline - time.monotonic()),
                    # our own deadline fires first; zenoh's is a backstop
                    timeout=max(0.05, pending._deadline - time.monotonic()) + 0.5,
                    cancellation_token=pending.token,
                )
            except Exception as exc:
                with pending._lock:
                    if not pending._done.is_set():
                        pending._error = ServiceUnavailable(
                            f"{self.keyexpr}: request not sent: {exc}"
                        )
                        pending._done.set()

        pending._resend = send
        send()
        return pending

    def call(self, msg: Any, timeout_s: float = 5.0) -> Rep:
        """Send ``msg`` and wait for the reply."""
        return self.request(msg, timeout_s).wait()


def call(
    session: zenoh.Session,
    keyexpr: str,
    msg: Any,
    reply_type: type[Rep],
    timeout_s: float = 5.0,
) -> Rep:
    """Blocking request/reply in one line."""
    return Client(session, keyexpr, reply_type).call(msg, timeout_s)
