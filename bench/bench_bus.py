"""Benchmark: request/reply of a 640×480 RGB-D frame over zenoh on loopback.

Two sessions in this process linked over TCP on 127.0.0.1 (the embedded set-up); the server
is the real driver node serving a fake head. Prints medians; target ≤ 5 ms.

    .venv/bin/python bench/bench_bus.py [--n 200]
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import statistics
import time

import numpy as np

from bus.codec import decode, encode
from bus.keys import Node, key
from bus.messages import CaptureRequest, RgbdFrame
from bus.node import wait_for
from bus.rpc import Client
from bus.session import open_loopback_group
from hw.fakes import FakeHead
from hw.node import DriverNode


def main() -> None:
    """Run the benchmark and print medians."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=200)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    frame = RgbdFrame(
        rng.integers(0, 255, (480, 640, 3), dtype=np.uint8),
        rng.random((480, 640), dtype=np.float32),
        np.eye(3),
        np.eye(4),
        labels=rng.integers(0, 9, (480, 640)).astype(np.int32),
    )
    payload = encode(frame)
    enc = [_t(lambda: encode(frame)) for _ in range(50)]
    dec = [_t(lambda: decode(payload, RgbdFrame)) for _ in range(50)]
    a, b = open_loopback_group(2)
    try:
        with DriverNode(a, head=FakeHead([frame])):
            wait_for(b, [Node.HEAD], 5.0)
            client = Client(b, key(Node.HEAD, "capture"), RgbdFrame)
            for _ in range(10):
                client.call(CaptureRequest(), 5.0)
            rr = [_t(lambda: client.call(CaptureRequest(), 5.0)) for _ in range(args.n)]
    finally:
        b.close()
        a.close()
    print(f"payload: {len(payload) / 1e6:.2f} MB (rgb + depth + int32 labels)")
    print(f"encode median: {statistics.median(enc) * 1e3:.2f} ms")
    print(f"decode median: {statistics.median(dec) * 1e3:.2f} ms")
    print(
        f"request/reply 640x480 RGB-D over loopback, median of {args.n}: "
        f"{statistics.median(rr) * 1e3:.2f} ms (p90 {np.percentile(rr, 90) * 1e3:.2f} ms; "
        f"target <= 5 ms)"
    )


def _t(fn: object) -> float:
    t0 = time.perf_counter()
    fn()  # type: ignore[operator]
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
