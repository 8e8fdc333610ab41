"""The pushing hand's shape and what it met: samples of its volume and outline (the boxes of
``PushConfig.hand_boxes``), the push height it sets for an object of a given height, and the
obstacle map updated after it stopped on a contact.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from manipulation.clearance import ObstacleMap
from manipulation.push_types import PushConfig


def hand_samples(cfg: PushConfig, tilt_rad: float) -> np.ndarray:
    """(M, 3) samples of the hand's volume: (forward along the push, across it, height) from
    the TCP, about 2 cm apart."""
    c, s = np.cos(tilt_rad), np.sin(tilt_rad)
    pts = []
    for (half, z_min, z_max), width in zip(cfg.hand_boxes, cfg.hand_half_widths_m, strict=True):
        n_y = max(2, int(np.ceil(2 * width / 0.02)) + 1)
        for x in np.linspace(-half, half, max(2, int(np.ceil(2 * half / 0.02)) + 1)):
            for z in np.linspace(z_min, z_max, max(2, int(np.ceil((z_max - z_min) / 0.02)) + 1)):
                for y in np.linspace(-width, width, n_y):
                    pts.append((x * c + z * s, y, x * s - z * c))
    return np.asarray(pts, dtype=np.float64)


def turned_hand(cfg: PushConfig) -> PushConfig:
    """The hand turned 90° about the tool axis: each box's depth along the push and half
    width across it swap."""
    boxes = tuple(
        (w, z_min, z_max)
        for (_, z_min, z_max), w in zip(cfg.hand_boxes, cfg.hand_half_widths_m, strict=True)
    )
    return dataclasses.replace(
        cfg, hand_boxes=boxes, hand_half_widths_m=tuple(b[0] for b in cfg.hand_boxes)
    )


def hand_outline(cfg: PushConfig, tilt_rad: float) -> np.ndarray:
    """(M, 2) samples of the hand outline: (forward along the push, height) from the TCP."""
    c, s = np.cos(tilt_rad), np.sin(tilt_rad)
    pts = [
        (x * c + z * s, x * s - z * c)
        for half, z_min, z_max in cfg.hand_boxes
        for x in np.linspace(-half, half, 5)
        for z in np.linspace(z_min, z_max, 6)
    ]
    return np.asarray(pts, dtype=np.float64)


def hand_points_world(T_world_tcp: np.ndarray, config: PushConfig | None = None) -> np.ndarray:
    """(M, 3) samples of the hand's volume (``hand_boxes``, about 2 cm apart) at the TCP pose
    ``T_world_tcp`` (4, 4) of a push orientation (tool x along the push, y across it)."""
    cfg = config or PushConfig()
    local = hand_samples(cfg, 0.0)  # (forward, across, height) = (x, y, -z) in the tool frame
    tool = np.column_stack([local[:, 0], local[:, 1], -local[:, 2]])
    T = np.asarray(T_world_tcp, dtype=np.float64)
    return np.asarray(tool @ T[:3, :3].T + T[:3, 3])


def mark_contact(
    obstacles: ObstacleMap,
    T_world_tcp: np.ndarray,
    config: PushConfig | None = None,
    depth_m: float = 0.04,
) -> ObstacleMap:
    """The obstacle map with what the hand met at ``T_world_tcp`` (4, 4): the cells under the
    hand's lowest parts (within ``depth_m`` of its lowest point) are taken up to their height,
    so a new plan lowers the hand elsewhere."""
    pts = hand_points_world(T_world_tcp, config)
    low = pts[pts[:, 2] <= float(pts[:, 2].min()) + depth_m]
    return obstacles.with_points(low, radius_m=0.01)


def after_contact(
    obstacles: ObstacleMap,
    T_world_tcp: np.ndarray,
    push_vector_world: np.ndarray,
    config: PushConfig,
) -> tuple[ObstacleMap, PushConfig]:
    """What planning again after a push stopped on contact knows: the spot the hand met at
    ``T_world_tcp`` (4, 4) is taken (:func:`mark_contact`) and the push's direction
    (``push_vector_world``, (3,)) comes after the others (``avoid_directions_world``) — it may
    have been the arm, not the hand, that met something, with the hand's own spot free."""
    d = np.asarray(push_vector_world, dtype=np.float64)
    avoid = (*config.avoid_directions_world, (float(d[0]), float(d[1])))
    return (
        mark_contact(obstacles, T_world_tcp, config),
        dataclasses.replace(config, avoid_directions_world=avoid),
    )


def push_height_m(object_height_m: float, config: PushConfig | None = None) -> float:
    """How high above the table the TCP pushes an object ``object_height_m`` tall.

    ``push_height_fraction`` of its height within ``min_push_height_m``–``max_push_height_m``,
    lowered so that the finger tips (``hand_boxes[0]`` reaches below the TCP) are no higher
    than ``tip_height_fraction`` of its height or ``tip_engagement_m`` below its top,
    whichever is higher: a 20 cm box is pushed at 8 cm, a 10 cm can at 5 cm, a 5.7 cm cube at
    4.8 cm (its tips 2 cm below the top), a 3.5 cm banana at 2.9 cm (its tips at 1.75 cm).
    The planner raises a push whose hand would come closer to the table than the workspace
    allows.
    """
    cfg = config or PushConfig()
    h = max(float(object_height_m), 0.0)
    z = float(np.clip(cfg.push_height_fraction * h, cfg.min_push_height_m, cfg.max_push_height_m))
    if cfg.tip_height_fraction is None:
        return z
    tip_below_tcp = max(float(cfg.hand_boxes[0][2]), 0.0)
    tip = max(cfg.tip_height_fraction * h, h - cfg.tip_engagement_m)
    return min(z, tip + tip_below_tcp)
