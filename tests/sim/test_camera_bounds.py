"""The twin's head refuses look-at targets it cannot aim at and keeps its camera (no pybullet)."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from bus.errors import ConfigError, InputError
from sim.head import TwinHead
from sim.scene import CameraSpec
from sim.scene_file import CAMERA_MAX_DISTANCE_M
from sim.twin import Twin


def _head() -> TwinHead:
    return TwinHead(cast(Twin, None))  # look_at and the pose need no running twin


@pytest.mark.parametrize(
    "target",
    [
        [1e308, 1e308, 1e308],
        [-1e308, 0.0, 0.6],
        [np.nan, 0.0, 0.6],
        [0.5, np.inf, 0.6],
        [0.5, 0.0, 0.6 + CAMERA_MAX_DISTANCE_M + 0.5],  # finite, but far from the table
        list(CameraSpec().position),  # the camera's own position
    ],
)
def test_a_target_the_head_cannot_aim_at_is_refused_and_the_camera_unchanged(
    target: list[float],
) -> None:
    head = _head()
    head.look_at(np.array([0.7, 0.2, 0.62]))
    before = head.T_world_cam.copy()
    with pytest.raises(InputError, match="target"):
        head.look_at(np.array(target, dtype=np.float64))
    np.testing.assert_array_equal(head.T_world_cam, before)
    assert np.all(np.isfinite(head.T_world_cam))


def test_set_camera_refuses_a_camera_out_of_bounds() -> None:
    head = _head()
    with pytest.raises(ConfigError, match=r"camera\.width: "):
        head.set_camera(CameraSpec(width=100_000, height=100_000))
    assert (head.spec.width, head.spec.height) == (640, 480)
