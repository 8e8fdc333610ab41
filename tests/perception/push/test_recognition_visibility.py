"""Which moved learned points the camera can see: the split recognition refines ICP on."""

from __future__ import annotations

import numpy as np

from perception.push.cloud import organise
from perception.push.descriptor import visibility

from . import push_scenes as ps


def test_points_on_in_front_of_and_behind_the_seen_surface() -> None:
    frame = ps.scene()
    cloud = organise(frame)
    on = np.flatnonzero((ps.lab(frame).reshape(-1) == 1) & cloud.valid)[::7]
    pts = cloud.points_world[on]
    ray = pts - cloud.T_world_cam[:3, 3]
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    outside = np.array([[5.0, 5.0, -5.0]])  # behind the camera: outside the image
    moved = np.vstack([pts, pts - 0.03 * ray, pts + 0.03 * ray, outside])
    idx, seen, violation = visibility(moved, cloud, 0.01)
    n = len(pts)
    np.testing.assert_array_equal(idx[:n], on)
    assert seen[:n].all() and not violation[:n].any()
    assert violation[n : 2 * n].all() and not seen[n : 2 * n].any()
    assert not (seen | violation)[2 * n :].any()  # behind the surface or out of view: hidden
