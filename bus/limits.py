"""Physical bounds that messages and the configuration share (no numpy: the configuration and
the tree's drawing read them without loading the message classes)."""

from __future__ import annotations

__all__ = ["MAX_FORCE_LIMIT_N", "MAX_WORLD_COORD_M"]

#: Largest |coordinate| of a world point in a request, metres: a robot cell spans a few metres
#: around its world origin, so a larger value is garbage (1e308, millimetres sent as metres).
MAX_WORLD_COORD_M = 10.0
#: Largest CartesianMove.force_limit_N, newtons: five times the hardest push here (30 N), about
#: the contact force ISO/TS 15066 allows on a hand; a guard set higher protects nothing.
MAX_FORCE_LIMIT_N = 150.0
