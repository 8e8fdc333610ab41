"""The order in which candidate pushes are tried (:func:`ranked`).

A candidate is ranked by :class:`PushRank`, whose fields are compared in order, smaller first
(``False`` before ``True``): the first field that differs decides. In words:

1. a direction that did not move the object before comes after every other;
2. then one that would leave the object hidden behind another object (an object out of sight
   is lost to the analysis of the push);
3. then one within ``PushConfig.turn_from_rad`` of a direction under which the object moved
   with another segment (only a push in another direction settles whether that was a piece
   of it or a neighbour pushed along);
4. then one that pushes the object into another object (the other moves or tips with it, and
   what moved is no longer one object's motion);
5. then one that would tip the object over rather than slide it (``PushConfig.tip_friction``:
   pushed this high above its base, it is too shallow along the push);
6. then one that leaves the object farther out of every arm's reach (in steps), so that it
   can be pushed again;
7. then one whose hand, lowered beside the object, lands deeper on another object (in 2 cm
   steps; 0 where it lands on free table);
8. the upright hand before the turned one;
9. the preferred tilt first (a tall object pushed upright topples);
10. a free sweep of the hand before one that runs into another object;
11. the full push distance before the short one;
12. the smallest turn from the direction towards the central point;
13. the lowest push height.

Without an obstacle map every clearance field is clear, so the order is that of tipping, tilt,
distance, turn and height.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from manipulation.candidates import Candidate
from manipulation.kinematics import ArmModel
from manipulation.push_types import PushConfig, PushTarget
from manipulation.rotations import unit_xy

#: the step, metres, in which the depth a hand would be lowered onto another object counts
LOWERING_STEP_M = 0.02


@dataclass(frozen=True, order=True)
class PushRank:
    """The rank of one candidate push; compared field by field, smaller first.

    Attributes:
        avoided: within ``PushConfig.avoid_within_rad`` of a direction that did not move
            the object before.
        hidden: the object would end hidden behind another (``PushConfig.max_hidden_share``).
        unturned: within ``PushConfig.turn_from_rad`` of a direction to turn from.
        path_blocked: the object would be pushed into another.
        tipping: the push would tip the object over its leading edge rather than slide it
            (:meth:`Ranking.tips`).
        out_of_reach_steps: how far the object's far side is out of every arm's reach after
            the push, in ``PushConfig.pushable_step_m`` steps (0: it can be pushed again;
            always 0 when ``PushConfig.keep_pushable`` is off).
        lowering_steps: how deep the lowered hand would land on another object, in
            :data:`LOWERING_STEP_M` steps, rounded up (0: on free table).
        turned: the hand turned, its long axis along the push.
        tilt_rank: 0 for the preferred tilt, 1 for the other.
        sweep_blocked: the pushing hand would run into another object.
        short: shorter than ``PushConfig.push_distance_m``.
        deviation_rad: the turn from the preferred direction, radians (rounded to 1e-6).
        level: 0 for the planned push height, k for the k-th raised one.
    """

    avoided: bool
    hidden: bool
    unturned: bool
    path_blocked: bool
    tipping: bool
    out_of_reach_steps: int
    lowering_steps: int
    turned: bool
    tilt_rank: int
    sweep_blocked: bool
    short: bool
    deviation_rad: float
    level: int


@dataclass(frozen=True)
class Ranking:
    """Ranks the candidates of one target for ``arms``.

    Attributes:
        target: the object's box.
        arms: the arms that could push it again (for :attr:`PushRank.out_of_reach_steps`).
        cfg: the planner's settings.
        preferred_tilt_rad: the tilt tried first (``PushFrame.tilts[0]``).
    """

    target: PushTarget
    arms: Sequence[ArmModel]
    cfg: PushConfig
    preferred_tilt_rad: float

    def rank(self, g: Candidate) -> PushRank:
        """The rank of candidate ``g``."""
        k = g.clearance
        return PushRank(
            avoided=self.avoided(g),
            hidden=k.hidden,
            unturned=self.within(g, self.cfg.turn_from_world, self.cfg.turn_from_rad),
            path_blocked=k.path,
            tipping=self.tips(g),
            out_of_reach_steps=self.out_of_reach_steps(g) if self.cfg.keep_pushable else 0,
            lowering_steps=int(np.ceil(k.lowering_depth_m / LOWERING_STEP_M)),
            turned=g.turned,
            tilt_rank=0 if g.tilt_rad == self.preferred_tilt_rad else 1,
            sweep_blocked=k.sweep,
            short=g.distance_m < self.cfg.push_distance_m,
            deviation_rad=round(g.deviation_rad, 6),
            level=g.level,
        )

    def avoided(self, g: Candidate) -> bool:
        """Whether ``g`` pushes within ``avoid_within_rad`` of a direction to avoid."""
        return self.within(g, self.cfg.avoid_directions_world, self.cfg.avoid_within_rad)

    @staticmethod
    def within(g: Candidate, directions: Sequence[tuple[float, float]], rad: float) -> bool:
        """Whether ``g`` pushes less than ``rad`` from one of the (x, y) ``directions``."""
        units = (unit_xy(np.array([x, y, 0.0])) for x, y in directions)
        limit = np.cos(rad)
        return any(float(g.direction @ u) > limit for u in units if u is not None)

    def tips(self, g: Candidate) -> bool:
        """Whether ``g`` would tip the object over its leading edge rather than slide it:
        quasi-statically the hand's force reaches the sliding friction ``tip_friction`` × its
        weight, and tips it first when that force's moment about the leading edge (at the
        TCP's height above the object's base) exceeds the weight's (its half depth along the
        push, from its box): ``tip_friction × height > half depth``."""
        mu = self.cfg.tip_friction
        if mu <= 0.0:
            return False
        d, half = g.direction, self.target.half_extent_m
        depth = abs(float(d[0])) * float(half[0]) + abs(float(d[1])) * float(half[1])
        height = float(g.start_world[2]) - float(self.target.min_world[2])
        return mu * height > depth

    def out_of_reach_steps(self, g: Candidate) -> int:
        """How far out of every arm's reach the object's far side (from the arm) is after
        this push, in ``pushable_step_m`` steps (0: it can be pushed again)."""
        cfg = self.cfg
        probe_m = float(np.max(self.target.half_extent_m[:2])) + cfg.pushable_margin_m
        end = np.array([g.object_end_world[0], g.object_end_world[1], g.start_world[2]])
        excess = np.inf
        for arm in self.arms:
            away = unit_xy(end - arm.base_world)
            probe = end if away is None else end + away * probe_m
            excess = min(excess, arm.reach_excess_m(probe))
        if excess <= 0.0:
            return 0
        return 1 + int(excess // max(cfg.pushable_step_m, 1e-6))


def ranked(
    found: Sequence[Candidate],
    target: PushTarget,
    arms: Sequence[ArmModel],
    cfg: PushConfig,
    preferred_tilt_rad: float,
) -> list[Candidate]:
    """The candidates in the order they are tried, best first (a stable sort by
    :class:`PushRank`)."""
    return sorted(found, key=Ranking(target, arms, cfg, preferred_tilt_rad).rank)
