"""Organised clouds and change detection."""

from __future__ import annotations

import numpy as np
import pytest

from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.cloud import backproject, pixels_to_world
from perception.push.change import ChangeConfig, ChangeMethod, detect_change, shift_image
from perception.push.cloud import fit_support_plane, organise

from . import push_scenes as ps


def test_organise_back_projects_onto_the_pixels() -> None:
    frame = ps.scene()
    cloud = organise(frame)
    idx = np.flatnonzero(cloud.valid)
    pix, inside = cloud.project(cloud.points_world[idx])
    assert inside.all()
    np.testing.assert_array_equal(pix, idx)
    plane = fit_support_plane(cloud)
    np.testing.assert_allclose(plane, [0, 0, 1, 0], atol=2e-3)


def test_a_pixel_goes_along_its_ray_by_its_depth_into_the_world() -> None:
    K = np.array([[500.0, 0.0, 320.0], [0.0, 400.0, 240.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]  # looking down
    T[:3, 3] = [0.1, 0.2, 1.5]
    rows, cols, z = np.array([240.0, 440.0]), np.array([320.0, 820.0]), np.array([2.0, 1.0])
    pts = pixels_to_world(rows, cols, z, K, T)
    np.testing.assert_allclose(pts, [[0.1, 0.2, -0.5], [1.1, -0.3, 0.5]])


def test_the_push_and_the_segmentation_clouds_are_the_same_points() -> None:
    frame = ps.scene()
    cloud = organise(frame)
    pts, pix = backproject(frame)
    np.testing.assert_array_equal(pix, np.flatnonzero(cloud.valid))
    np.testing.assert_array_equal(pts, cloud.points_world[pix])


def test_frame_without_depth_is_refused() -> None:
    f = ps.scene()
    empty = RgbdFrame(f.rgb, np.zeros_like(f.depth), f.K, f.T_world_cam, frame_id="blank")
    with pytest.raises(InputError, match="no valid depth"):
        organise(empty)


def test_moved_box_changes_its_old_and_new_place() -> None:
    before, after = ps.push_pair()
    res = detect_change(organise(before), organise(after))
    assert res.any_change
    assert res.shift_px == (0, 0)
    old = ps.lab(before).reshape(-1) == 1
    new = ps.lab(after).reshape(-1) == 1
    assert res.changed_before[old].mean() > 0.6
    assert res.changed_after[new].mean() > 0.6
    others = (ps.lab(before).reshape(-1) >= 2) & (ps.lab(after).reshape(-1) >= 2)
    assert res.changed_before[others].mean() < 0.05


def test_nothing_moved_means_no_change() -> None:
    f = ps.scene()
    res = detect_change(organise(f), organise(ps.scene()))
    assert not res.any_change
    assert res.changed_fraction == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("dy,dx", [(3, -2), (-4, 4), (1, 0)])
def test_image_shift_is_found_and_not_mistaken_for_change(dy: int, dx: int) -> None:
    f = ps.scene()
    shifted = RgbdFrame(
        np.ascontiguousarray(shift_image(f.rgb, -dy, -dx)),
        np.ascontiguousarray(shift_image(f.depth, -dy, -dx)),
        f.K,
        f.T_world_cam,
    )
    res = detect_change(organise(f), organise(shifted))
    assert res.shift_px == (dy, dx)
    assert not res.any_change


@pytest.mark.slow
def test_cloud_alignment_method_finds_the_moved_box() -> None:
    before, after = ps.push_pair()
    res = detect_change(organise(before), organise(after), ChangeConfig(method=ChangeMethod.CLOUD))
    assert res.any_change
    new = ps.lab(after).reshape(-1) == 1
    assert res.changed_after[new].mean() > 0.6
    table = (ps.lab(before).reshape(-1) == 0) & (ps.lab(after).reshape(-1) == 0)
    assert res.changed_after[table & organise(after).valid].mean() < 0.05
