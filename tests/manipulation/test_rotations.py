"""The one quaternion convention: (x, y, z, w), scalar last, w >= 0 (scipy's canonical form).

The reference formulas below are the ones the planner and the Panda driver each wrote out by
hand before both used scipy's ``Rotation``: the helpers must give the same rotations, and the
driver's sign (w >= 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from manipulation.rotations import matrix_from_quat_xyzw, quat_xyzw_from_matrix


def _textbook_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _shepperd_w_positive(m: np.ndarray) -> np.ndarray:
    """The Panda driver's former ``matrix_to_quat``: Shepperd's method, sign w >= 0."""
    tr = float(np.trace(m))
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    out = np.array(q) / np.linalg.norm(q)
    return out if out[3] >= 0 else -out


quaternions = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).map(np.asarray)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True)
@given(quaternions)
def test_matrix_of_a_quaternion_is_the_textbook_rotation(q: np.ndarray) -> None:
    if np.linalg.norm(q) < 0.1:
        q = np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(matrix_from_quat_xyzw(q), _textbook_matrix(q), atol=1e-12)
    np.testing.assert_allclose(matrix_from_quat_xyzw(-q), _textbook_matrix(q), atol=1e-12)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True)
@given(quaternions)
def test_quaternion_of_a_matrix_has_w_non_negative_and_the_same_rotation(q: np.ndarray) -> None:
    if np.linalg.norm(q) < 0.1:
        q = np.array([0.0, 0.0, 0.0, 1.0])
    R = _textbook_matrix(q)
    out = quat_xyzw_from_matrix(R)
    assert out.shape == (4,) and abs(float(np.linalg.norm(out)) - 1.0) < 1e-12
    assert out[3] >= 0.0
    np.testing.assert_allclose(_textbook_matrix(out), R, atol=1e-12)
    if abs(out[3]) > 1e-9:  # (at w = 0 both signs are canonical up to rounding)
        np.testing.assert_allclose(out, _shepperd_w_positive(R), atol=1e-12)


def test_half_turns_and_the_gripper_pointing_down() -> None:
    # the gripper pointing down: a half turn about x, (1, 0, 0, 0) up to sign
    down = np.diag([1.0, -1.0, -1.0])
    q = quat_xyzw_from_matrix(down)
    np.testing.assert_allclose(np.abs(q), [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    for R in (np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]), np.eye(3)):
        np.testing.assert_allclose(matrix_from_quat_xyzw(quat_xyzw_from_matrix(R)), R, atol=1e-12)
    # a quarter turn about z: w = cos 45°, z = sin 45°
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    s = math.sqrt(0.5)
    np.testing.assert_allclose(quat_xyzw_from_matrix(Rz), [0.0, 0.0, s, s], atol=1e-12)
    np.testing.assert_allclose(quat_xyzw_from_matrix(Rz.T), [0.0, 0.0, -s, s], atol=1e-12)
