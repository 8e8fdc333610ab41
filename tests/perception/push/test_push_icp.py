"""Colour ICP, relocalisation and x-means."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import open3d as o3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from perception.push.cloud import organise
from perception.push.colour_icp import (
    ColourTree,
    IcpConfig,
    along_push,
    colour_icp,
    hidden_from,
    push_starts,
    relocalise,
    relocalise_open3d,
    rigid_fit,
    seen_by,
    transform,
    went_back,
)
from perception.push.synthetic import SyntheticBox, default_camera, look_at, render
from perception.push.xmeans import xmeans

from . import push_scenes as ps


def _box_points(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    frame = ps.scene()
    cloud = organise(frame)
    idx = np.flatnonzero((ps.lab(frame).reshape(-1) == 2) & cloud.valid)
    return cloud.points_world[idx], cloud.chroma[idx]


def test_rigid_fit_matches_open3d() -> None:
    rng = np.random.default_rng(1)
    src = rng.normal(size=(50, 3))
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.2, -0.1, 0.4]).as_matrix()
    T[:3, 3] = [0.1, -0.2, 0.05]
    dst = transform(T, src) + rng.normal(scale=1e-3, size=src.shape)
    ours = rigid_fit(src, dst)
    est = o3d.pipelines.registration.TransformationEstimationPointToPoint()
    corr = o3d.utility.Vector2iVector(np.stack([np.arange(50), np.arange(50)], axis=1))
    theirs = est.compute_transformation(
        o3d.geometry.PointCloud(o3d.utility.Vector3dVector(src)),
        o3d.geometry.PointCloud(o3d.utility.Vector3dVector(dst)),
        corr,
    )
    np.testing.assert_allclose(ours, np.asarray(theirs), atol=1e-9)


@pytest.mark.slow
@settings(max_examples=15, deadline=None)
@given(
    yaw=st.floats(-0.25, 0.25),
    dx=st.floats(-0.015, 0.015),
    dy=st.floats(-0.015, 0.015),
    tilt=st.floats(-0.05, 0.05),
)
def test_colour_icp_recovers_a_small_rigid_motion(
    yaw: float, dx: float, dy: float, tilt: float
) -> None:
    pts, chroma = _box_points()
    c = pts.mean(axis=0)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("zx", [yaw, tilt]).as_matrix()
    T[:3, 3] = c + np.array([dx, dy, 0.0]) - T[:3, :3] @ c
    target = ColourTree(transform(T, pts), chroma, 0.1)
    res = colour_icp(pts, chroma, target, np.eye(4), IcpConfig(max_iterations=60, tolerance=1e-6))
    err = np.linalg.norm(transform(res.T, pts) - transform(T, pts), axis=1).mean()
    # the points lie ~2.8 mm apart (240 px wide image at 0.6 m): demand about one spacing
    assert err < 3e-3, f"mean point error {err * 1000:.2f} mm"


def test_icp_motion_is_colour_icps_motion_and_iterations_unscored() -> None:
    """The unscored ICP gives colour_icp's motion and iteration count; colour_icp then scores
    that motion as evaluate does (a small turn and slide of a box)."""
    from perception.push.colour_icp import evaluate, icp_motion

    pts, chroma = _box_points()
    c = pts.mean(axis=0)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", 0.1).as_matrix()
    T[:3, 3] = c + np.array([0.01, -0.005, 0.0]) - T[:3, :3] @ c
    target = ColourTree(transform(T, pts), chroma, 0.1)
    cfg = IcpConfig(max_iterations=40)
    T_m, it = icp_motion(pts, chroma, target, np.eye(4), cfg)
    res = colour_icp(pts, chroma, target, np.eye(4), cfg)
    assert np.array_equal(T_m, res.T) and it == res.iterations > 1
    scored = evaluate(pts, chroma, target, T_m, cfg, None, it)
    assert (res.score_m, res.inlier_fraction) == (scored.score_m, scored.inlier_fraction)
    assert not np.allclose(T_m, np.eye(4))


def _far_push() -> SimpleNamespace:
    """The red box moved 13 cm and turned 1 rad (too far for ICP from the old pose): its
    points, chroma and RGB before, the after cloud (trees of it and of the box's changed
    part, that part as the one colour region) and ``on_box``: the share of the points a
    motion puts on the moved box's surface."""
    before, after = ps.push_pair(0.12, -0.05, 1.0)
    cb, ca = organise(before), organise(after)
    idx = np.flatnonzero((ps.lab(before).reshape(-1) == 1) & cb.valid)
    pts, chroma = cb.points_world[idx], cb.chroma[idx]
    valid = np.flatnonzero(ca.valid)
    full = ColourTree(ca.points_world[valid], ca.chroma[valid], 0.1)
    moved = np.flatnonzero((ps.lab(after).reshape(-1) == 1) & ca.valid)
    search = ColourTree(ca.points_world[moved], ca.chroma[moved], 0.1)
    regions = [(ca.points_world[moved], ca.chroma[moved])]
    # the red box is unicoloured and symmetric: a half-turned pose fits as well, so judge a
    # result by whether the moved points lie on the moved box (box frame coordinates)
    box_after = ps.RED.moved(0.12, -0.05, 1.0)
    half = np.asarray(box_after.size_m) / 2

    def on_box(T: np.ndarray) -> float:
        q = transform(np.linalg.inv(box_after.pose()), transform(T, pts))
        inside = np.all(np.abs(q) <= half + 0.004, axis=1)
        surface = np.min(half - np.abs(q), axis=1) < 0.004
        return float(np.mean(inside & surface))

    return SimpleNamespace(
        pts=pts, chroma=chroma, rgb=cb.rgb[idx], after=ca, valid=valid, full=full,
        search=search, regions=regions, on_box=on_box,
    )  # fmt: skip


@pytest.mark.slow
def test_relocalise_finds_a_far_moved_box_from_a_colour_region() -> None:
    f = _far_push()
    reloc = relocalise(f.pts, f.chroma, f.full, f.search, f.regions, np.array([0.0, 0.0, 1.0]))
    assert reloc.start != "old_pose"
    assert f.on_box(reloc.result.T) > 0.95
    # ICP from the old pose alone ends somewhere else
    only_old = colour_icp(f.pts, f.chroma, f.full, np.eye(4))
    assert f.on_box(only_old.T) < 0.5
    # Open3D's coloured ICP from the same starts, as the comparison in eval-push
    ca, valid = f.after, f.valid
    T_o3d, fitness, _ = relocalise_open3d(
        f.pts, f.rgb, ca.points_world[valid], ca.rgb[valid], [("old", np.eye(4))]
    )
    assert 0.0 <= fitness <= 1.0 and T_o3d.shape == (4, 4)


def test_xmeans_picks_the_number_of_blobs() -> None:
    rng = np.random.default_rng(0)
    centres = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.3, 0.0]])
    pts = np.vstack([c + rng.normal(scale=0.01, size=(200, 3)) for c in centres])
    labels = xmeans(pts, 2, 5)
    assert len(np.unique(labels)) == 3
    for i in range(3):
        assert len(np.unique(labels[i * 200 : (i + 1) * 200])) == 1
    assert len(np.unique(xmeans(pts[:3], 2, 5))) == 1  # too few points: one cluster


#: A tall striped box, and its points seen from the default camera and from behind.
TALL = SyntheticBox((0.0, 0.0), (0.06, 0.16, 0.12), 0.3, striped=True)


def _two_sided(box: SyntheticBox) -> tuple[np.ndarray, np.ndarray]:
    _K, T_cam = default_camera()
    back = look_at(np.array([-T_cam[0, 3], -T_cam[1, 3], T_cam[2, 3]]), np.array([0, 0, 0.05]))
    parts = []
    for frame in (render([box]), render([box], T_world_cam=back)):
        c = organise(frame)
        assert frame.labels is not None
        i = np.flatnonzero((frame.labels.reshape(-1) == 1) & c.valid)
        parts.append((c.points_world[i], c.chroma[i]))
    return np.vstack([p for p, _ in parts]), np.vstack([c for _, c in parts])


@pytest.mark.slow
def test_visible_icp_ignores_the_sides_the_motion_turned_away() -> None:
    """Points of a box seen from two sides, matched to one view of it moved and turned:
    plain ICP is pulled by the far side (nothing to pair with but the near faces), the
    visibility-aware one pairs only what the camera can see and lands on the truth."""
    box = TALL
    pts, chroma = _two_sided(box)
    moved = box.moved(0.05, 0.03, 0.5)
    after = organise(render([moved]))
    v = np.flatnonzero(after.valid)
    target = ColourTree(after.points_world[v], after.chroma[v], 0.1)
    T_true = moved.pose() @ np.linalg.inv(box.pose())
    start = Rotation.from_euler("z", 0.2).as_matrix()
    T0 = np.eye(4)
    c0 = transform(T_true, pts).mean(axis=0)
    T0[:3, :3] = start
    T0[:3, 3] = c0 - start @ c0 + np.array([0.01, -0.01, 0.0])
    T0 = T0 @ T_true
    hidden = hidden_from(after, transform(T_true, pts), 0.012)
    assert 0.15 < hidden.mean() < 0.6  # the far side is hidden, the near side seen

    def error_m(visible: bool) -> float:
        cfg = IcpConfig(max_iterations=60)
        seen = seen_by(after, cfg.inlier_m) if visible else None
        res = colour_icp(pts, chroma, target, T0, cfg, pairable=seen)
        return float(np.linalg.norm(transform(res.T, pts) - transform(T_true, pts), axis=1).mean())

    plain, visible = error_m(False), error_m(True)
    assert visible < 3e-3, f"visible ICP off by {visible * 1000:.1f} mm"
    assert plain > 3 * visible, f"plain {plain * 1000:.1f} mm, visible {visible * 1000:.1f} mm"


def test_push_starts_slide_the_hypothesis_along_the_push_and_turn_it() -> None:
    pts = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.0, 0.02, 0.04]])
    c = pts.mean(axis=0)
    up = np.array([0.0, 0.0, 1.0])
    cfg = IcpConfig(push_start_fractions=(0.5, 1.0), push_start_yaws_rad=(0.0, np.pi / 2))
    starts = push_starts(pts, np.array([0.10, 0.0, 0.03]), up, cfg)
    assert [n for n, _ in starts] == ["push0/yaw0", "push0/yaw1", "push1/yaw0", "push1/yaw1"]
    for (_, T), f in zip(starts, (0.5, 0.5, 1.0, 1.0), strict=True):
        # the centre slides by the horizontal part of the push only
        want = c + np.array([0.10 * f, 0.0, 0.0])
        np.testing.assert_allclose(transform(T, c[None])[0], want, atol=1e-12)
    np.testing.assert_allclose(starts[1][1][:3, :3] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)
    assert push_starts(pts, np.array([0.1, 0.0, 0.0]), up, IcpConfig(push_start_fractions=())) == []


@pytest.mark.slow
def test_relocalise_finds_a_pushed_box_from_the_push_without_colour_regions() -> None:
    f = _far_push()
    up = np.array([0.0, 0.0, 1.0])
    # no colour region seeds a start: only the old pose is tried, and it is wrong
    lost = relocalise(f.pts, f.chroma, f.full, f.search, [], up)
    assert lost.start == "old_pose" and f.on_box(lost.result.T) < 0.5
    # the push meant to move it 15 cm that way: starting from there finds it
    shift = np.array([0.14, -0.06, 0.0])
    found = relocalise(f.pts, f.chroma, f.full, f.search, [], up, push_shift=shift)
    assert found.start.startswith("push")
    assert f.on_box(found.result.T) > 0.95


def test_went_back_measures_the_motion_along_the_table_against_the_push() -> None:
    pts = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.0, 0.02, 0.04]])
    up = np.array([0.0, 0.0, 1.0])
    push = np.array([0.10, 0.0, 0.05])  # its height does not count

    def moved(dx: float, dy: float, dz: float = 0.0) -> np.ndarray:
        T = np.eye(4)
        T[:3, 3] = [dx, dy, dz]
        return T

    assert went_back(pts, moved(-0.05, 0.0), push, up, 0.4)
    assert not went_back(pts, moved(-0.03, 0.0), push, up, 0.4)
    # sideways, forward and up are not back
    assert not went_back(pts, moved(0.0, -0.2, 0.1), push, up, 0.4)
    assert not went_back(pts, moved(0.12, 0.0), push, up, 0.4)
    assert not went_back(pts, moved(-0.05, 0.0), np.array([0.0, 0.0, 0.1]), up, 0.4)
    along, across, length = along_push(pts, moved(0.06, -0.08, 0.3), push, up)
    np.testing.assert_allclose([along, across, length], [0.06, 0.08, 0.10], atol=1e-12)


@pytest.mark.slow
def test_relocalise_does_not_take_a_place_back_against_the_push() -> None:
    f = _far_push()
    up = np.array([0.0, 0.0, 1.0])
    # the box went 13 cm this way; told the push went the other way, the place it went to is
    # back against the push: not taken
    back = np.array([-0.14, 0.06, 0.0])
    kept = relocalise(f.pts, f.chroma, f.full, f.search, f.regions, up, push_shift=back)
    assert f.on_box(kept.result.T) < 0.5
    assert not went_back(f.pts, kept.result.T, back, up, 0.4)
    off = IcpConfig(push_backward=1.0)
    found = relocalise(f.pts, f.chroma, f.full, f.search, f.regions, up, off, push_shift=back)
    assert found.start != "old_pose" and f.on_box(found.result.T) > 0.95
