"""`capture`'s point cloud: the valid pixels back-projected into the world with their colours."""

from __future__ import annotations

import numpy as np

from behaviours.commands.capture import frame_points_world
from bus.messages import RgbdFrame


def test_valid_pixels_become_world_points_with_their_colours() -> None:
    depth = np.array([[0.0, 2.0], [np.nan, 1.0]], dtype=np.float32)
    rgb = np.arange(12, dtype=np.uint8).reshape(2, 2, 3)
    K = np.array([[10.0, 0.0, 1.0], [0.0, 10.0, 1.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.0]  # the camera half a metre along x
    pts, cols = frame_points_world(RgbdFrame(rgb=rgb, depth=depth, K=K, T_world_cam=T))
    # (row 0, col 1) at 2 m and (row 1, col 1) at 1 m; the zero and the NaN are left out
    np.testing.assert_allclose(pts, [[0.5, -0.2, 2.0], [0.5, 0.0, 1.0]])
    np.testing.assert_array_equal(cols, [rgb[0, 1], rgb[1, 1]])
