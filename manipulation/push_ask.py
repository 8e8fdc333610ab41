"""What a push asks the retry policy (:mod:`manipulation.retry`) for: its configuration, one
push's request and the memory of an object's earlier pushes.

Kept apart from the policy, which plans and imports scipy, so that the behaviour tree can hold
a :class:`PushMemory` (and a configuration be read) without importing the planner.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bus.errors import InputError

#: An (x, y) push direction, world frame.
Direction = tuple[float, float]


@dataclass(frozen=True)
class RetryConfig:
    """How a push that is refused or meets something is tried again.

    Attributes:
        central_points_xy: points (x, y) pushes head for, world frame, metres: in front of the
            robot and inside the camera's view of the table, so a pushed object stays where it
            can be seen and pushed again (the paper's central point, one per try).
        tries: plans per push (refused or executed); 3 lets a push meet something once and
            still come from two other sides.
        repeat_tip_height_fraction: on a repeat, the finger tips at most this fraction of the
            object's height (:attr:`PushConfig.tip_height_fraction`; 0.3: well below the
            middle a push that moved nothing may have passed over) …
        repeat_tip_engagement_m: … or this far below its top, whichever is higher, metres; and
            the hand is never raised over neighbours on a repeat.
    """

    central_points_xy: tuple[tuple[float, float], ...] = (
        (0.6, 0.0),
        (0.6, 0.15),
        (0.6, -0.15),
        (0.5, 0.0),
    )
    tries: int = 3
    repeat_tip_height_fraction: float = 0.3
    repeat_tip_engagement_m: float = 0.035

    def __post_init__(self) -> None:
        if not self.central_points_xy:
            raise InputError("central_points_xy must hold at least one point")
        if self.tries < 1:
            raise InputError(f"tries must be at least 1, got {self.tries}")


@dataclass(frozen=True)
class PushAsk:
    """What the caller knows about the push it asks for.

    Attributes:
        push_index: pushes of this object before this one (which central point comes first).
        keep_pushable: keep the object where it can be pushed again (False: its last push).
        repeat: the last push of the same points moved nothing the tracker saw.
        avoid_directions_world: (x, y) directions tried then, ranked last on a repeat.
        central_point_world: (3,) the caller's own central point, tried first (None: the
            configured ones only).
        turn_from_world: (x, y) directions to turn from (``PushConfig.turn_from_world``).
    """

    push_index: int = 0
    keep_pushable: bool = True
    repeat: bool = False
    avoid_directions_world: tuple[Direction, ...] = ()
    central_point_world: np.ndarray | None = None
    turn_from_world: tuple[Direction, ...] = ()


@dataclass
class PushMemory:
    """What the earlier pushes of one object tell the next: how many were asked for, the
    points pushed by the last one that ran a plan, and the directions it tried."""

    pushes: int = 0
    points_key: bytes | None = None
    tried: tuple[Direction, ...] = field(default_factory=tuple)

    def ask(
        self,
        points_world: np.ndarray,
        push_index: int | None = None,
        keep_pushable: bool = True,
        central_point_world: np.ndarray | None = None,
    ) -> PushAsk:
        """The :class:`PushAsk` of pushing ``points_world`` (N, 3) as push ``push_index``
        (default: the pushes asked for so far): a repeat when the last push that ran pushed
        the very same points (the tracker did not update the object)."""
        k = self.pushes if push_index is None else push_index
        repeat = k > 0 and self.points_key == _key(points_world)
        return PushAsk(k, keep_pushable, repeat, self.tried if repeat else (), central_point_world)

    def record(
        self,
        points_world: np.ndarray,
        planned: tuple[Direction, ...],
        tried: tuple[Direction, ...],
    ) -> None:
        """Remember a push of ``points_world``: the directions of the plans it ran
        (``planned``) and those it avoided, then those (``tried``)."""
        self.pushes += 1
        if planned:
            self.points_key = _key(points_world)
            self.tried = tuple(tried)


def _key(points_world: np.ndarray) -> bytes:
    return np.ascontiguousarray(points_world, dtype=np.float64).tobytes()
