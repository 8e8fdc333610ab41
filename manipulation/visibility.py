"""Occlusion prediction: how much of a pushed object the other objects would hide from the
camera where the push leaves it (:func:`hidden_share`)."""

from __future__ import annotations

import numpy as np

from bus.errors import InputError
from manipulation.clearance import ObstacleMap
from manipulation.push_types import CameraModel, PushTarget


def hidden_share(
    target: PushTarget,
    shift_world: np.ndarray,
    obstacles: ObstacleMap,
    camera: CameraModel,
    samples: int = 5,
    tolerance_m: float = 0.005,
) -> float:
    """The share of the target's box, moved by ``shift_world`` (3,), that the obstacles
    would hide from the camera: of sample points on its top face and on the side faces
    turned to the camera (``samples`` × ``samples`` on each), those whose line of sight
    passes more than ``tolerance_m`` below an obstacle's top outside the box's own
    footprint. The map holds what the camera saw of the other objects, so a hidden point
    is hidden by a surface seen in front of it; what stands unseen behind them is table.

    Raises:
        InputError: the shift is not 3 finite numbers, or ``samples`` is below 2.
    """
    shift = np.asarray(shift_world, dtype=np.float64).reshape(-1)
    if shift.shape != (3,) or not np.all(np.isfinite(shift)):
        raise InputError(f"shift_world must be 3 finite numbers (metres), got {shift_world!r}")
    if samples < 2:
        raise InputError(f"hidden_share needs at least 2 samples per side, got {samples}")
    top = obstacles.highest_m
    if top <= obstacles.table_z_m:
        return 0.0  # nothing stands on the table to hide it
    lo, hi = target.min_world + shift, target.max_world + shift
    eye = np.asarray(camera.T_world_cam[:3, 3], dtype=np.float64)
    u = np.linspace(0.0, 1.0, samples)
    faces = []
    grid = np.meshgrid(u, u, indexing="ij")
    a, b = grid[0].reshape(-1), grid[1].reshape(-1)

    def face(axis: int, value: float) -> np.ndarray:
        others = [i for i in range(3) if i != axis]
        p = np.empty((len(a), 3))
        p[:, axis] = value
        p[:, others[0]] = lo[others[0]] + a * (hi[others[0]] - lo[others[0]])
        p[:, others[1]] = lo[others[1]] + b * (hi[others[1]] - lo[others[1]])
        return p

    if eye[2] > hi[2]:
        faces.append(face(2, hi[2]))
    for axis in (0, 1):
        if eye[axis] > hi[axis]:
            faces.append(face(axis, hi[axis]))
        elif eye[axis] < lo[axis]:
            faces.append(face(axis, lo[axis]))
    if not faces:
        return 0.0
    pts = np.vstack(faces)
    ray = eye - pts
    # march each sight line until it passes above the highest obstacle
    with np.errstate(divide="ignore", invalid="ignore"):
        t_end = np.where(ray[:, 2] > 1e-9, (top - pts[:, 2]) / ray[:, 2], 1.0)
    t_end = np.clip(t_end, 0.0, 1.0)
    run = float(np.max(np.hypot(ray[:, 0], ray[:, 1]) * t_end))
    n = max(2, int(np.ceil(run / (0.5 * obstacles.cell_m))) + 1)
    t = np.linspace(0.0, 1.0, n)[1:][None, :] * t_end[:, None]  # (N, S)
    along = pts[:, None, :] + t[..., None] * ray[:, None, :]
    xy = along[..., :2].reshape(-1, 2)
    own = np.all((xy >= lo[:2] - obstacles.cell_m) & (xy <= hi[:2] + obstacles.cell_m), axis=1)
    under = obstacles.top_at(xy) > along[..., 2].reshape(-1) + tolerance_m
    hidden = (under & ~own).reshape(t.shape).any(axis=1)
    return float(hidden.mean())
