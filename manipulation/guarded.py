"""How much of a push's lowering and lift runs at the guarded speed: the part where the hand
is within reach of something it could meet.

The lowering beside the object and the lift after the push are guarded moves at
``PushConfig.guarded_speed_mps``, so that a contact stops the hand before it presses hard.
They run from and to the safe height, which clears the tallest neighbour within the approach
margin; with a tall object anywhere near, the hand would creep through tens of centimetres of
free air at every push. Above the height where every part of the hand (``hand_samples``) is
``PushConfig.guarded_zone_m`` above what lies under it — the obstacle map's tops, and the
pushed object's box, widened by the standoff, where it stands (the lowering) or where the push
leaves it (the lift; widened by the slide margin too) — nothing the camera saw can be met, so
that part is a move of its own at the approach speed, still guarded with the stage's force
limit. The hand beside the object is slow from the zone above the object's top down, as
before: the object's far side, which the camera may not see, is where the fingers go down.
What the camera could not see elsewhere is met at the faster speed only above the last
``guarded_zone_m`` over the table.
"""

from __future__ import annotations

import numpy as np

from manipulation.candidates import Candidate
from manipulation.clearance import ObstacleMap
from manipulation.hand import hand_samples, turned_hand
from manipulation.push_types import PushConfig, PushTarget

#: A split that leaves less than this to the fast part is not made, metres.
MIN_FAST_M = 0.02
#: The obstacle map leaves out the points this near the object's footprint
#: (``ObstacleMap.from_points``' ``exclude_margin_m``): the object's top counts that far out.
OBJECT_MARGIN_M = 0.015


def clear_height(
    xy: np.ndarray,
    direction: np.ndarray,
    hand: np.ndarray,
    obstacles: ObstacleMap | None,
    object_min: np.ndarray,
    object_max: np.ndarray,
    table_z_m: float,
    margin_m: float,
) -> float:
    """The lowest TCP height (m) at which every sample of the hand stands at least on what is
    under it: the map's tops (dilated by a cell, the samples are 2 cm apart) and the object's
    top over its box widened by ``margin_m``.

    Args:
        xy: (2,) the TCP's x, y, world frame.
        direction: (2,) or (3,) the push direction (the hand's forward axis).
        hand: (M, 3) the hand's samples, (forward, across, height) from the TCP
            (:func:`manipulation.hand.hand_samples`).
        obstacles: the other objects (``None``: the table only).
        object_min, object_max: (3,) the pushed object's box where it stands.
        table_z_m: the table surface.
        margin_m: how far around the object's footprint its top counts.
    """
    d = np.asarray(direction, dtype=np.float64)[:2]
    d = d / max(float(np.linalg.norm(d)), 1e-12)
    n = np.array([-d[1], d[0]])
    pts = np.asarray(xy, dtype=np.float64)[:2] + hand[:, 0:1] * d + hand[:, 1:2] * n
    if obstacles is None:
        ground = np.full(len(pts), float(table_z_m))
    else:
        ground = obstacles.dilated(obstacles.cell_m).top_at(pts)
    lo, hi = np.asarray(object_min)[:2] - margin_m, np.asarray(object_max)[:2] + margin_m
    over = np.all((pts >= lo) & (pts <= hi), axis=1)
    ground = np.where(over, np.maximum(ground, float(object_max[2])), ground)
    return float(np.max(ground - hand[:, 2]))


def split_heights(
    geo: Candidate,
    target: PushTarget,
    obstacles: ObstacleMap | None,
    cfg: PushConfig,
    safe_z: float,
    table_z_m: float,
) -> tuple[float | None, float | None]:
    """The TCP heights at which the lowering of push ``geo`` turns slow and its lift turns
    fast, or ``None`` for a stage that stays slow all the way (``guarded_zone_m`` is
    ``None``; no obstacle map, so nothing is known of what is under the hand; or the fast part
    would be shorter than :data:`MIN_FAST_M`). Each is at least ``guarded_zone_m`` above the
    push's own height.

    Args:
        geo: the push (its start and end, direction, tilt, hand turn, the object's end).
        target: the object's box before the push.
        obstacles: the other objects.
        cfg: the planner's settings (``guarded_zone_m``; ``standoff_m`` widens the object's
            box, and ``slide_margin_m``, how much further it may slide, its box at the end).
        safe_z: the height the lowering starts and the lift ends at.
        table_z_m: the table surface.
    """
    zone = cfg.guarded_zone_m
    if zone is None or obstacles is None:
        return None, None
    hand = hand_samples(turned_hand(cfg) if geo.turned else cfg, geo.tilt_rad)
    shift = geo.object_end_world - target.centre_world
    below = clear_height(
        geo.start_world,
        geo.direction,
        hand,
        obstacles,
        target.min_world,
        target.max_world,
        table_z_m,
        OBJECT_MARGIN_M + cfg.standoff_m,
    )
    after = clear_height(
        geo.end_world,
        geo.direction,
        hand,
        obstacles,
        target.min_world + shift,
        target.max_world + shift,
        table_z_m,
        OBJECT_MARGIN_M + cfg.standoff_m + cfg.slide_margin_m,
    )
    lower = max(below, float(geo.start_world[2])) + zone
    lift = max(after, float(geo.end_world[2])) + zone
    return (
        lower if safe_z - lower >= MIN_FAST_M else None,
        lift if safe_z - lift >= MIN_FAST_M else None,
    )
