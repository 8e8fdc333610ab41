"""Where a pushed object may end up: its predicted footprint after a push, and the longest
push (down to a floor) that keeps that footprint on the table and inside the camera's view,
each with a margin (:func:`fitting_push`).

The hand travels the push distance plus its overshoot past the contact, and an object may
slide or roll on past the hand; the footprint is the object's box moved by the distance and
the overshoot and stretched along the push by a slide margin. Pure numpy, world frame,
metres.
"""

from __future__ import annotations

import numpy as np

from bus.errors import InputError
from manipulation.push_types import CameraModel, PushConfig, PushTarget, Workspace

__all__ = ["fitting_push", "footprint_problem", "predicted_footprint"]

#: the step, metres, in which a push that does not fit is shortened
SHORTEN_STEP_M = 0.01


def predicted_footprint(
    target: PushTarget, direction_world: np.ndarray, distance_m: float, cfg: PushConfig
) -> np.ndarray:
    """(16, 3) float64 corners of the space the object may take after a push of
    ``distance_m`` along the unit ``direction_world`` (3,): its box moved by the distance and
    ``cfg.push_overshoot_m``, and moved on by ``cfg.slide_margin_m`` (both boxes' corners).

    Raises:
        InputError: the direction is not a finite unit vector in x–y, or the distance < 0.
    """
    d = np.asarray(direction_world, dtype=np.float64).reshape(-1)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or abs(np.linalg.norm(d[:2]) - 1) > 1e-6:
        raise InputError(f"direction_world must be a unit x–y vector (3,), got {direction_world}")
    if not distance_m >= 0.0:
        raise InputError(f"distance_m must be >= 0, got {distance_m}")
    flat = np.array([d[0], d[1], 0.0])
    moved = distance_m + cfg.push_overshoot_m
    return np.vstack(
        [target.corners(flat * moved), target.corners(flat * (moved + cfg.slide_margin_m))]
    )


def footprint_problem(
    corners_world: np.ndarray,
    workspace: Workspace,
    camera: CameraModel | None,
    cfg: PushConfig,
) -> str:
    """Why the predicted footprint (N, 3) does not fit, or ``""``: every corner at least
    ``cfg.table_margin_m`` inside the table (the workspace's x–y extent) and, with a camera,
    ``cfg.image_margin_px`` inside its image."""
    pts = np.asarray(corners_world, dtype=np.float64).reshape(-1, 3)
    lo = workspace.min_world[:2] + cfg.table_margin_m
    hi = workspace.max_world[:2] - cfg.table_margin_m
    if np.any(pts[:, :2] < lo) or np.any(pts[:, :2] > hi):
        return "object would leave the table"
    if camera is not None and not np.all(camera.in_view(pts, cfg.image_margin_px)):
        return "object would leave the camera's view"
    return ""


def fitting_push(
    target: PushTarget,
    direction_world: np.ndarray,
    distance_m: float,
    min_distance_m: float,
    workspace: Workspace,
    camera: CameraModel | None,
    cfg: PushConfig,
) -> tuple[float | None, str]:
    """The longest push along ``direction_world`` of at most ``distance_m`` and at least
    ``min_distance_m`` (shortened in :data:`SHORTEN_STEP_M` steps) whose predicted footprint
    fits (:func:`footprint_problem`) → (that distance, ``""``), or (``None``, why the
    shortest does not fit)."""
    why = ""
    n = int(np.floor(max(distance_m - min_distance_m, 0.0) / SHORTEN_STEP_M + 1e-9))
    for k in range(n + 1):
        dist = distance_m - k * SHORTEN_STEP_M
        why = footprint_problem(
            predicted_footprint(target, direction_world, dist, cfg), workspace, camera, cfg
        )
        if not why:
            return dist, ""
    return None, why
