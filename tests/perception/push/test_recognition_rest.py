"""The fit's own-colour violations, its lift off where the learned object stood and how much
of it sank into the table."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from perception.push.cloud import OrganisedCloud, organise
from perception.push.colour_icp import ColourTree, IcpConfig
from perception.push.descriptor import Check, DescriptorConfig, accepted, check_match
from perception.push.synthetic import SyntheticBox

from . import push_scenes as ps

BOX = SyntheticBox((0.0, 0.0), (0.07, 0.07, 0.07), 0.3, (40, 60, 200))


def _check(
    model_cloud: OrganisedCloud,
    mask: np.ndarray,
    cloud: OrganisedCloud,
    T: np.ndarray,
    plane: np.ndarray | None = None,
) -> Check:
    idx = np.flatnonzero(mask & model_cloud.valid)
    usable = cloud.valid & (cloud.points_world[:, 2] > 0.005)
    tree = ColourTree(cloud.points_world[usable], cloud.chroma[usable], IcpConfig().colour_weight_m)
    pts, chroma = model_cloud.points_world[idx], model_cloud.chroma[idx]
    cfg = DescriptorConfig()
    return check_match(pts, chroma, T, cloud, tree, usable, cfg, IcpConfig(), plane=plane)


def test_violations_count_in_front_of_the_objects_own_colour_only() -> None:
    frame = ps.scene([BOX])
    learned = organise(frame)
    mask = ps.lab(frame).reshape(-1) == 1
    toward = learned.T_world_cam[:3, 3] - learned.points_world[mask & learned.valid].mean(axis=0)
    T = np.eye(4)
    T[:3, 3] = 0.03 * toward / np.linalg.norm(toward)  # 3 cm towards the camera
    blue = _check(learned, mask, learned, T)
    assert blue.violations > 0.5
    assert blue.colour_violations > 0.5
    # the same surface in another colour: as many violations, none in front of its colour
    red = organise(ps.scene([replace(BOX, colour=(200, 40, 40))]))
    other = _check(learned, mask, red, T)
    assert abs(other.violations - blue.violations) < 0.05
    assert other.colour_violations < 0.05
    assert _check(learned, mask, learned, np.eye(4)).colour_violations < 0.05


def test_lift_is_the_height_of_the_fits_bottom_over_the_learned_one() -> None:
    frame = ps.scene([BOX])
    cloud = organise(frame)
    mask = ps.lab(frame).reshape(-1) == 1
    assert abs(_check(cloud, mask, cloud, np.eye(4)).lift_m) < 1e-9
    up = np.eye(4)
    up[2, 3] = 0.02
    assert abs(_check(cloud, mask, cloud, up).lift_m - 0.02) < 1e-9


def test_a_fit_poking_out_of_its_colour_is_accepted_only_resting_where_it_stood() -> None:
    cfg = DescriptorConfig()
    good = Check(0.8, 0.005, 0.95, 0.33, 1.0, 0.0, colour_violations=0.3, lift_m=-0.001)
    assert accepted(good, cfg)
    lifted = replace(good, lift_m=0.005)
    assert not accepted(lifted, cfg)
    assert accepted(replace(lifted, colour_violations=0.2), cfg)
    assert accepted(lifted, replace(cfg, max_colour_violations=1.0))  # off


TABLE = np.array([0.0, 0.0, 1.0, 0.0])  # the synthetic scenes' table: z = 0, normal up


def test_sunk_is_the_share_of_the_fit_below_the_table() -> None:
    frame = ps.scene([BOX])
    cloud = organise(frame)
    mask = ps.lab(frame).reshape(-1) == 1
    assert _check(cloud, mask, cloud, np.eye(4), TABLE).sunk == 0.0
    down = np.eye(4)
    down[2, 3] = -0.03  # 3 cm into the table: the points lower than 2 cm on the box sink
    pts = cloud.points_world[mask & cloud.valid]
    expected = float(np.mean(pts[:, 2] - 0.03 < -DescriptorConfig().sink_tolerance_m))
    assert expected > 0.1
    assert abs(_check(cloud, mask, cloud, down, TABLE).sunk - expected) < 0.02
    assert _check(cloud, mask, cloud, down).sunk == 0.0  # no plane given: not measured


def test_a_fit_sunk_into_the_table_is_no_match() -> None:
    cfg = DescriptorConfig()
    good = Check(0.8, 0.004, 0.95, 0.05, 1.0, 0.0, sunk=0.03)
    assert accepted(good, cfg)
    sunk = replace(good, sunk=0.2)
    assert not accepted(sunk, cfg)
    assert accepted(sunk, replace(cfg, max_sunk=1.0))  # off
