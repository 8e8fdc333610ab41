from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from bus.codec import encode
from bus.errors import RemoteError, RequestCancelled, RequestTimeout, ServiceUnavailable
from bus.keys import Node, key
from bus.messages import Ack, CaptureRequest, Empty, RgbdFrame, Wrench
from bus.node import LivelinessWatch, NodeHandle, alive_nodes, wait_for
from bus.rpc import Client, serve


def _frame() -> RgbdFrame:
    return RgbdFrame(
        np.zeros((4, 5, 3), np.uint8), np.ones((4, 5), np.float32), np.eye(3), np.eye(4)
    )


def _wait(pred, timeout_s: float = 3.0) -> bool:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return False


def test_request_reply(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    with serve(a, "interseg/twin/head/capture", lambda req: _frame(), CaptureRequest):
        time.sleep(0.2)
        pending = Client(b, "interseg/twin/head/capture", RgbdFrame).request(CaptureRequest(), 3.0)
        frame = pending.wait()
        assert frame.depth.shape == (4, 5)
        assert pending.poll()


def test_malformed_payload_gets_error_reply_and_service_keeps_serving(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    server = serve(a, "interseg/twin/x/echo", lambda req: Ack(True, "fine"), Empty)
    time.sleep(0.2)
    replies = list(b.get("interseg/twin/x/echo", payload=b"garbage", timeout=3.0))
    assert len(replies) == 1 and replies[0].err is not None
    # wrong message type is malformed too
    with pytest.raises(RemoteError, match="malformed"):
        Client(b, "interseg/twin/x/echo", Ack).call(Wrench.zero(), 3.0)
    assert Client(b, "interseg/twin/x/echo", Ack).call(Empty(), 3.0).message == "fine"
    assert server.errors == 2 and server.served == 1
    server.close()


def test_handler_exception_becomes_error_reply(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions

    def boom(req: Empty) -> Ack:
        raise ValueError("kaputt")

    with serve(a, "interseg/twin/x/boom", boom, Empty):
        time.sleep(0.2)
        with pytest.raises(RemoteError, match="kaputt"):
            Client(b, "interseg/twin/x/boom", Ack).call(Empty(), 3.0)
        with pytest.raises(RemoteError, match="kaputt"):
            Client(b, "interseg/twin/x/boom", Ack).call(Empty(), 3.0)


def test_absent_service_fails_within_timeout(sessions) -> None:  # type: ignore[no-untyped-def]
    _, b = sessions
    start = time.monotonic()
    pending = Client(b, "interseg/twin/nobody/here", Ack).request(Empty(), timeout_s=1.0)
    with pytest.raises((ServiceUnavailable, RequestTimeout)):
        pending.wait()
    assert time.monotonic() - start <= 1.5


def test_timeout_then_late_reply_is_ignored(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    release = threading.Event()

    def slow(req: Empty) -> Ack:
        release.wait(3.0)
        return Ack(True, "late")

    with serve(a, "interseg/twin/x/slow", slow, Empty):
        time.sleep(0.2)
        pending = Client(b, "interseg/twin/x/slow", Ack).request(Empty(), timeout_s=0.3)
        assert not pending.poll()
        assert _wait(pending.poll, 2.0)
        with pytest.raises(RequestTimeout):
            pending.result()
        release.set()
        time.sleep(0.3)
        with pytest.raises(RequestTimeout):
            pending.result()


def test_cancel(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    release = threading.Event()
    with serve(a, "interseg/twin/x/slow2", lambda r: (release.wait(2.0), Ack())[1], Empty):
        time.sleep(0.2)
        pending = Client(b, "interseg/twin/x/slow2", Ack).request(Empty(), timeout_s=5.0)
        pending.cancel()
        assert pending.poll()
        with pytest.raises(RequestCancelled):
            pending.result()
        release.set()


def test_liveliness_and_wait_for(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    watch = LivelinessWatch(b)
    with pytest.raises(ServiceUnavailable, match="perception"):
        wait_for(b, [Node.PERCEPTION], timeout_s=0.3)
    handle = NodeHandle(a, Node.PERCEPTION)
    wait_for(b, [Node.PERCEPTION], timeout_s=3.0)
    assert "perception" in alive_nodes(b)
    assert _wait(lambda: watch.is_alive(Node.PERCEPTION))
    handle.close()
    assert _wait(lambda: not watch.is_alive(Node.PERCEPTION))
    watch.close()


def test_publish_subscribe_ignores_malformed(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    got: list[Wrench] = []
    with NodeHandle(a, Node.FT) as ft, NodeHandle(b, Node.TREE) as tree:
        sub = tree.subscribe(Node.FT, "wrench", Wrench, got.append)
        pub = ft.publisher("wrench")
        time.sleep(0.3)
        a.put(key(Node.FT, "wrench"), b"junk")
        pub.put(Wrench(np.ones(3), np.zeros(3), 1.0))
        assert _wait(lambda: len(got) == 1)
        assert _wait(lambda: sub.malformed == 1)
        a.put(key(Node.FT, "wrench"), encode(Ack()))
        assert _wait(lambda: sub.malformed == 2)


def test_request_sent_just_before_the_queryable_appears_is_answered(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    pending = Client(b, "interseg/twin/x/late", Ack).request(Empty(), timeout_s=3.0)
    time.sleep(0.3)
    with serve(a, "interseg/twin/x/late", lambda req: Ack(True, "here"), Empty):
        assert pending.wait().message == "here"
