"""interseg: bus package — the contract between the nodes: zenoh sessions, key expressions, the
binary codec and every message type. It imports no other interseg package.

- :mod:`bus.keys` — key expressions ``interseg/<robot>/<node>/<name>``, built in one place.
- :mod:`bus.session` — opening zenoh sessions (peer mode on loopback by default).
- :mod:`bus.node` — a node on the bus: liveliness token, services, publishers, subscriptions,
  and the one watcher of which nodes are on the bus (``LivelinessWatch``).
- :mod:`bus.rpc` — request/reply over zenoh queryables.
- :mod:`bus.codec` — the versioned binary codec of dataclass messages with numpy arrays.
- :mod:`bus.messages` — platform messages: frames, arm, wrench, moves, ground truth, replies.
- :mod:`bus.perception_msgs`, :mod:`bus.manipulation_msgs`, :mod:`bus.dialog_msgs` — the
  services' requests and replies; :mod:`bus.acts` — dialog acts.
- :mod:`bus.limits` — the physical bounds messages and the configuration share.
- :mod:`bus.errors` — the one error hierarchy (``IntersegError``: ``ConfigError``,
  ``InputError``, ``DeviceError``, …).
- :mod:`bus.wording` — words every node's messages share: counts in the right number, a
  reason's prefix said once.

The modules are imported by their own names; the package exports them, nothing else.
"""

__all__ = [
    "acts",
    "codec",
    "dialog_msgs",
    "errors",
    "keys",
    "limits",
    "manipulation_msgs",
    "messages",
    "node",
    "perception_msgs",
    "rpc",
    "session",
    "wording",
]
