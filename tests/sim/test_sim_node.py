"""sim/ground_truth and sim/reset over zenoh loopback."""

from __future__ import annotations

import time

import numpy as np
import pytest
import zenoh

from bus.errors import ServiceUnavailable
from bus.keys import Node, key
from bus.messages import Ack, Empty, GroundTruth, ResetRequest
from bus.node import NodeHandle, wait_for
from bus.rpc import call
from sim.node import serve_sim
from sim.scene import default_scene_path
from sim.scene_file import load_scene
from sim.twin import Twin

pytestmark = pytest.mark.sim


def _first_ground_truth(session: zenoh.Session, timeout_s: float = 10.0) -> GroundTruth:
    """The first answer: the queryable may reach the peer a moment after the node's token."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return call(session, key(Node.SIM, "ground_truth"), Empty(), GroundTruth, 10.0)
        except ServiceUnavailable:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


ONE_BOX = """
name: one-box
objects:
  - {urdf: "pybullet_data:cube_small.urdf", position: [0.6, 0.05], scale: 1.4}
"""


@pytest.mark.slow
def test_ground_truth_and_reset_over_the_bus(sessions: list[zenoh.Session]) -> None:
    server, client = sessions
    with Twin(load_scene(default_scene_path())) as twin, NodeHandle(server, Node.SIM) as node:
        serve_sim(node, twin)
        wait_for(client, [Node.SIM], timeout_s=10.0)
        gt = _first_ground_truth(client)
        assert [o.label for o in gt.objects] == [1, 2, 3, 4]
        assert gt.labels is not None and set(np.unique(gt.labels)) == {0, 1, 2, 3, 4}
        np.testing.assert_allclose(gt.objects[0].T_world_obj[:2, 3], [0.5, 0.0], atol=0.01)

        ack = call(client, key(Node.SIM, "reset"), ResetRequest(ONE_BOX), Ack, timeout_s=10.0)
        assert ack.ok, ack.message
        gt = call(client, key(Node.SIM, "ground_truth"), Empty(), GroundTruth, timeout_s=10.0)
        assert len(gt.objects) == 1
        np.testing.assert_allclose(gt.objects[0].T_world_obj[:2, 3], [0.6, 0.05], atol=0.01)

        bad = ResetRequest("objects: [{urdf: x.urdf}]")
        ack = call(client, key(Node.SIM, "reset"), bad, Ack, timeout_s=10.0)
        assert not ack.ok and "objects[0].position" in ack.message
        ack = call(client, key(Node.SIM, "reset"), ResetRequest(), Ack, timeout_s=10.0)
        assert ack.ok and "one-box" in ack.message  # an empty request reloads the scene


HUGE_CAMERA = """
name: huge-camera
camera: {width: 100000, height: 100000}
objects:
  - {urdf: "pybullet_data:cube_small.urdf", position: [0.6, 0.05]}
"""


@pytest.mark.slow
def test_a_reset_out_of_bounds_is_refused_and_the_node_keeps_serving(
    sessions: list[zenoh.Session],
) -> None:
    server, client = sessions
    with Twin(load_scene(default_scene_path())) as twin, NodeHandle(server, Node.SIM) as node:
        serve_sim(node, twin)
        wait_for(client, [Node.SIM], timeout_s=10.0)
        _first_ground_truth(client)
        reset = key(Node.SIM, "reset")
        ack = call(client, reset, ResetRequest(HUGE_CAMERA), Ack, timeout_s=10.0)
        assert not ack.ok
        assert "<sim/reset>: camera.width:" in ack.message and "100000" in ack.message
        assert (twin.head.spec.width, twin.head.spec.height) == (640, 480)
        assert twin.scene.name == "default"
        gt = call(client, key(Node.SIM, "ground_truth"), Empty(), GroundTruth, timeout_s=10.0)
        assert gt.labels is not None and gt.labels.shape == (480, 640)
        ack = call(client, reset, ResetRequest(ONE_BOX), Ack, timeout_s=10.0)
        assert ack.ok and "one-box" in ack.message
