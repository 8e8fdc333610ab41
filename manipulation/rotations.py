"""The one rotation convention of the manipulation package, and the pushing hand's orientation.

Quaternions are ``(x, y, z, w)`` (scalar last), as :class:`bus.messages.CartesianMove` carries
them; conversions go through :class:`scipy.spatial.transform.Rotation`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from manipulation.kinematics import ArmModel


def unit_xy(v: np.ndarray) -> np.ndarray | None:
    """(3,) the unit vector of ``v``'s x, y (z = 0), or ``None`` when that is shorter than 1 µm."""
    n = float(np.hypot(v[0], v[1]))
    return None if n < 1e-6 else np.array([v[0] / n, v[1] / n, 0.0])


def rotate_xy(d: np.ndarray, angle: float) -> np.ndarray:
    """(3,) ``d``'s x, y turned by ``angle`` (rad, anticlockwise) about the vertical, z = 0."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], 0.0])


def tool_axis_world(direction_world: np.ndarray, tilt_rad: float) -> np.ndarray:
    """(3,) tool z axis: down, tilted by ``tilt_rad`` towards the push direction."""
    d = np.array([direction_world[0], direction_world[1], 0.0])
    d /= np.linalg.norm(d)
    return np.asarray(np.cos(tilt_rad) * np.array([0.0, 0.0, -1.0]) + np.sin(tilt_rad) * d)


def quat_xyzw_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) x, y, z, w of a (3, 3) rotation matrix, w >= 0 (of q and -q, which
    are the same rotation, the one the Panda driver and scipy's canonical form choose)."""
    q = np.asarray(Rotation.from_matrix(R).as_quat(), dtype=np.float64)
    return q if q[3] >= 0.0 else -q


def matrix_from_quat_xyzw(q: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a quaternion (4,) x, y, z, w (normalised here; q and -q alike)."""
    return np.asarray(Rotation.from_quat(q).as_matrix(), dtype=np.float64)


def push_rotation(
    direction_world: np.ndarray, tilt_rad: float, flip: bool, turned: bool = False
) -> np.ndarray:
    """The pushing hand orientation (3, 3), world frame: tool z down (tilted ``tilt_rad``
    towards the push), the hand's long axis (tool y) across the push, tool x along the push
    (``flip``: against it — the hand is symmetric under a half turn about tool z);
    ``turned``: a quarter turn further about tool z, the long axis along the push."""
    d = np.array([direction_world[0], direction_world[1], 0.0])
    d /= np.linalg.norm(d)
    z = tool_axis_world(d, tilt_rad)
    x = np.cos(tilt_rad) * d + np.sin(tilt_rad) * np.array([0.0, 0.0, 1.0])
    if flip:
        x = -x
    y = np.cross(z, x)
    if turned:
        x, y = y, -x
    return np.column_stack([x, y, z])


def hand_flips(
    direction_world: np.ndarray, arm: ArmModel, turned: bool = False
) -> tuple[bool, bool]:
    """Both half turns of the hand, the one whose tool x is nearer the arm's forward axis
    (least wrist turn) first."""
    x = push_rotation(direction_world, 0.0, False, turned)[:2, 0]
    flip = float(x @ arm.T_world_base[:2, 0]) < 0
    return (flip, not flip)


def hand_orientation_xyzw(
    direction_world: np.ndarray, arm: ArmModel, tilt_rad: float = 0.0
) -> np.ndarray:
    """The preferred pushing orientation (4,) x, y, z, w (see :func:`push_rotation`): of the
    two half turns, the one nearer the arm's forward axis."""
    return quat_xyzw_from_matrix(
        push_rotation(direction_world, tilt_rad, hand_flips(direction_world, arm)[0])
    )


def rotation_between(R0: np.ndarray, R1: np.ndarray) -> tuple[np.ndarray, float]:
    """Axis (3,) in R0's frame and angle of R0ᵀ·R1."""
    M = R0.T @ R1
    angle = float(np.arccos(np.clip(0.5 * (np.trace(M) - 1.0), -1.0, 1.0)))
    axis = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    n = float(np.linalg.norm(axis))
    if n < 1e-9:
        if angle < 1e-6:
            return np.array([0.0, 0.0, 1.0]), 0.0
        # a half turn: the axis is the eigenvector of M with eigenvalue 1
        w, v = np.linalg.eigh(0.5 * (M + M.T))
        return np.asarray(v[:, int(np.argmax(w))]), angle
    return axis / n, angle


def rotate(R0: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) ``R0`` turned by ``angle`` about the unit ``axis`` (3,) of its own frame."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.asarray(R0 @ (np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K))
