"""Benchmark the Net F/T driver against the loopback responder: rate and latency.

Run: ``.venv/bin/python bench/bench_netft.py [--rate-hz 1000] [--seconds 3]``.
Prints the measured receive rate, lost records, and the median / 95th-percentile latency from
the responder's send to the driver's receive (same machine, same clock).
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import threading
import time

import numpy as np

from hw.netft import NetFT, NetFTConfig, RdtRecord, Responder


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate-hz", type=float, default=1000.0, help="responder rate, Hz")
    parser.add_argument("--seconds", type=float, default=3.0, help="how long to stream")
    args = parser.parse_args()

    received: dict[int, float] = {}
    lock = threading.Lock()

    def on_record(rec: RdtRecord, recv_s: float) -> None:
        with lock:
            received[rec.rdt_sequence] = recv_s

    with Responder(rate_hz=args.rate_hz, keep_send_times=True) as box:
        sensor = NetFT(NetFTConfig(box.host, box.port))
        sensor.add_listener(on_record)
        with sensor:
            sensor.read()  # wait for the stream
            time.sleep(args.seconds)
            stats = sensor.stats()
            reads = []
            for _ in range(1000):
                t0 = time.perf_counter()
                sensor.read()
                reads.append(time.perf_counter() - t0)
        with lock:
            lat = [received[s] - box.sent_times[s] for s in received if s in box.sent_times]
    lat_ms = np.array(lat) * 1e3
    print(f"responder rate   {args.rate_hz:.0f} Hz for {args.seconds:g} s")
    print(f"measured rate    {stats.rate_hz:.1f} Hz ({stats.received} records, {stats.lost} lost)")
    print(f"latency median   {np.median(lat_ms):.3f} ms (p95 {np.percentile(lat_ms, 95):.3f} ms)")
    print(f"read() median    {np.median(reads) * 1e6:.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
