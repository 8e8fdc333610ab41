"""The twin's own node on the bus: ground truth and reset (``interseg/<robot>/sim/...``).

The head, arm and force-torque sensor of the twin are served by the generic driver node
(:mod:`hw.node`); this module adds what only a simulation has.
"""

from __future__ import annotations

import logging
import os

from bus.errors import ConfigError
from bus.messages import Ack, Empty, GroundTruth, ResetRequest
from bus.node import NodeHandle
from bus.rpc import Server
from bus.wording import counted
from sim.scene_file import scene_from_yaml
from sim.twin import Twin

log = logging.getLogger(__name__)


def serve_sim(node: NodeHandle, twin: Twin) -> list[Server]:
    """Serve ``sim/ground_truth`` (Empty → GroundTruth) and ``sim/reset`` (ResetRequest → Ack).

    ``sim/reset`` reloads the current scene, or the scene given as YAML text in the request
    (relative model paths resolve against the node's working directory). A scene that does
    not parse, has a value out of the physical bounds of :mod:`sim.scene` (a camera larger
    than a 4K sensor, an object off the table, ...) or does not load is answered with
    ``Ack(ok=False)`` naming the field, and the old scene stays: the node keeps serving.

    Args:
        node: the ``sim`` node handle (its liveliness token is the caller's business).
        twin: the running twin.

    Returns:
        The two servers (closed with the node handle).
    """

    def ground_truth(_: Empty) -> GroundTruth:
        return twin.ground_truth()

    def reset(request: ResetRequest) -> Ack:
        try:
            scene = (
                scene_from_yaml(request.scene_yaml, source="<sim/reset>", base_dir=os.getcwd())
                if request.scene_yaml.strip()
                else None
            )
            twin.reset(scene)
        except ConfigError as exc:
            log.warning("sim/reset refused: %s", exc)
            return Ack(ok=False, message=str(exc))
        name = twin.scene.name
        log.info("sim/reset: scene %r with %d objects", name, len(twin.scene.objects))
        return Ack(
            ok=True, message=f"scene {name!r} loaded ({counted(len(twin.scene.objects), 'object')})"
        )

    return [
        node.serve("ground_truth", ground_truth, Empty),
        node.serve("reset", reset, ResetRequest),
    ]
