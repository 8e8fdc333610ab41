"""interseg: pushing an object (paper §III-B): which hypothesis, how to push it, running the push.

- :mod:`manipulation.choice` — which object hypothesis to push.
- :mod:`manipulation.planner` — :func:`~manipulation.planner.plan_push`, the entry point of the
  push planner (it re-exports the names below that callers use); the plan's stages and
  waypoints, each checked by the arms' IK. The planner's parts, in the order it uses them:

  - :mod:`manipulation.push_types` — the target box, workspace, camera, settings
    (``PushConfig``) and the plan;
  - :mod:`manipulation.hand` — the pushing hand's shape and the push height;
  - :mod:`manipulation.candidates` — every push that keeps the object on the table and in view,
    checked against the obstacles;
  - :mod:`manipulation.footprint` — where a pushed object may end up, and the longest push
    that keeps it on the table and in view;
  - :mod:`manipulation.visibility` — whether a push would leave the object hidden;
  - :mod:`manipulation.ranking` — the order the candidates are tried in (``PushRank``);
  - :mod:`manipulation.guarded` — how much of the lowering and the lift must be slow (near
    what the hand could meet);
  - :mod:`manipulation.rotations` — the hand's orientation and the one quaternion convention
    (x, y, z, w, w >= 0, through scipy's ``Rotation``).
- :mod:`manipulation.clearance` — the other objects as a height map (``ObstacleMap``).
- :mod:`manipulation.kinematics` — Panda kinematics and IK (``ArmModel``).
- :mod:`manipulation.executor` — running a plan on an arm through callables.
- :mod:`manipulation.retry` — the push retry policy, the service's and ``eval push``'s.
- :mod:`manipulation.push_ask` — what a push asks that policy for (``RetryConfig``, ``PushMemory``).
- :mod:`manipulation.service` — ``manipulation/push`` and ``manipulation/choose`` on the bus.

The modules are imported by their own names; the package exports them, nothing else.
"""

__all__ = [
    "candidates",
    "choice",
    "clearance",
    "executor",
    "footprint",
    "guarded",
    "hand",
    "kinematics",
    "planner",
    "push_ask",
    "push_types",
    "ranking",
    "retry",
    "rotations",
    "service",
    "visibility",
]
