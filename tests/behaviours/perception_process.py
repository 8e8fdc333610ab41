"""A fake perception node in a process of its own, for the test that kills perception in the
middle of a request: ``python perception_process.py ENDPOINT`` serves the fake world's
perception services on a zenoh peer connected to ENDPOINT, prints ``ready`` once serving, and
``serving segment`` when the first segment request arrives; that request is never answered
(the test kills the process while it is being served, as a crash would)."""

from __future__ import annotations

import sys
import threading

from bh_fakes import FakeWorld

from bus.keys import Node
from bus.node import NodeHandle
from bus.perception_msgs import (
    PushTrackRequest,
    RankRequest,
    ResegmentCommand,
    SegmentationMsg,
    SegmentRequest,
)
from bus.session import BusConfig, open_session


def main(endpoint: str) -> None:
    session = open_session(BusConfig(connect=(endpoint,), listen=("tcp/127.0.0.1:0",)))
    world = FakeWorld()
    forever = threading.Event()

    def segment(req: SegmentRequest) -> SegmentationMsg:
        print("serving segment", flush=True)
        forever.wait()  # the test kills the process here
        raise AssertionError("unreachable")

    perc = NodeHandle(session, Node.PERCEPTION)
    perc.serve("segment", segment, SegmentRequest)
    perc.serve("rank", world.rank, RankRequest)
    perc.serve("resegment", world.resegment, ResegmentCommand)
    perc.serve("push_track", world.track, PushTrackRequest)
    print("ready", flush=True)
    forever.wait()


if __name__ == "__main__":
    main(sys.argv[1])
