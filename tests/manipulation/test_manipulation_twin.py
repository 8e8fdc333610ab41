"""A planned push executed on the pybullet twin, over the bus: the object moves 10+ cm upright."""

from __future__ import annotations

import numpy as np
import pytest

from bus.keys import Node, key
from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus
from bus.node import NodeHandle, wait_for
from bus.rpc import Client
from bus.session import open_loopback_group
from manipulation.retry import RetryConfig
from manipulation.service import ManipulationServiceConfig, run_manipulation_service

pytestmark = pytest.mark.sim


def _push_on_twin(
    objects: tuple[object, ...], cfg: ManipulationServiceConfig | None = None
) -> tuple[PushOutcome, np.ndarray, np.ndarray]:
    """Push object 1 of a scene through the whole stack; its pose before and after."""
    from hw.node import DriverNode
    from sim.scene import TABLE_TOP_Z_M, Scene
    from sim.twin import Twin

    scene = Scene(objects, seed=3)  # type: ignore[arg-type]
    sessions = open_loopback_group(3)
    drv, man, cli = sessions
    try:
        with Twin(scene) as twin:
            twin.run_for(0.3)
            T0 = twin.ground_truth().objects[0].T_world_obj
            with (
                DriverNode(drv, head=twin.head, arms=[twin.arm], ft=twin.ft, wrench_rate_hz=100.0),
                NodeHandle(man, Node.MANIPULATION) as node,
            ):
                # base pose not configured: the service derives it from arm/state
                run_manipulation_service(node, cfg or ManipulationServiceConfig())
                wait_for(cli, [Node.ARM, Node.FT, Node.MANIPULATION], 10.0)
                z = TABLE_TOP_Z_M
                req = PushRequest(
                    workspace_min_world=np.array([0.2, -0.5, z]),
                    workspace_max_world=np.array([0.9, 0.5, z + 0.5]),
                    target_centroid_world=T0[:3, 3].copy(),
                    target_extent_m=np.array([0.08, 0.08, 0.08]),
                    K=twin.head.K.copy(),
                    T_world_cam=twin.head.T_world_cam.copy(),
                    image_width=640,
                    image_height=480,
                )
                out = Client(cli, key(Node.MANIPULATION, "push"), PushOutcome).call(req, 120.0)
            twin.run_for(0.3)
            T1 = twin.ground_truth().objects[0].T_world_obj
    finally:
        for s in sessions:
            s.close()
    return out, T0, T1


@pytest.mark.slow
def test_push_on_the_twin_moves_the_object_without_toppling_it() -> None:
    from sim.scene import ObjectSpec

    out, T0, T1 = _push_on_twin(
        (ObjectSpec("pybullet_data:cube_small.urdf", (0.5, 0.2), scale=1.6, mass_kg=0.25),)
    )
    assert out.status is PushStatus.PUSHED, out.reason
    moved = T1[:2, 3] - T0[:2, 3]
    assert np.linalg.norm(moved) > 0.10
    # it went the planned way, and stayed upright on the table
    planned = out.push_vector_world[:2] / np.linalg.norm(out.push_vector_world[:2])
    assert float(moved @ planned) / np.linalg.norm(moved) > 0.9
    assert T1[2, 2] > 0.98 and abs(T1[2, 3] - T0[2, 3]) < 0.01


@pytest.mark.slow
def test_lowering_onto_an_unseen_object_stops_on_contact_on_the_twin() -> None:
    from sim.scene import ObjectSpec

    # a second block stands just where the hand is lowered behind the target
    scene = (
        ObjectSpec("pybullet_data:cube_small.urdf", (0.5, 0.2), scale=1.6, mass_kg=0.25),
        ObjectSpec("pybullet_data:cube_small.urdf", (0.475, 0.31), scale=1.6, mass_kg=2.0),
    )
    out, T0, T1 = _push_on_twin(scene, ManipulationServiceConfig(retry=RetryConfig(tries=1)))
    assert out.status is PushStatus.CONTACT, out.reason
    assert out.stage == "lower"
    assert out.wrench is not None
    assert np.linalg.norm(T1[:2, 3] - T0[:2, 3]) < 0.01  # the target was never pushed
    # by default the push is planned again from another side, and moves the target
    out, T0, T1 = _push_on_twin(scene)
    assert out.status is PushStatus.PUSHED, out.reason
    assert out.reason.startswith("pushed (try") and out.tries >= 2
    assert np.linalg.norm(T1[:2, 3] - T0[:2, 3]) > 0.05
    assert T1[2, 2] > 0.98
