"""Recognition's ICP on the learned points the camera can see (the visible-points retry)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest

from perception.push.cloud import fit_support_plane, organise
from perception.push.colour_icp import ColourTree, IcpConfig, transform
from perception.push.descriptor import (
    Check,
    DescriptorConfig,
    Recognition,
    accepted,
    choose,
    clean,
    icp_fit,
    learn,
    recognise,
    retry_accepted,
)
from perception.push.synthetic import SyntheticBox

from . import push_scenes as ps


def test_icp_from_the_true_pose_of_a_turned_box_stays_there_on_its_visible_points() -> None:
    tall = SyntheticBox((0.0, 0.0), (0.05, 0.04, 0.12), 0.0, (200, 40, 40), striped=True)
    frame = ps.scene([tall])
    model = learn(organise(frame), ps.lab(frame) == 1)
    # turned a quarter: the sides learned face away, two others face the camera
    seen = organise(ps.scene([tall.moved(0.02, -0.02, np.pi / 2)]))
    plane = fit_support_plane(seen)
    cfg, icp = DescriptorConfig(), IcpConfig()
    height = np.nan_to_num(seen.points_world @ plane[:3] + plane[3], nan=-1.0)
    usable = np.flatnonzero(seen.valid & (height > cfg.min_height_m))
    tree = ColourTree(seen.points_world[usable], seen.chroma[usable], icp.colour_weight_m)
    T_true = ps.gt_motion(tall, 0.02, -0.02, np.pi / 2)
    truth = transform(T_true, model.points_world)

    def error_m(visible: bool) -> float:
        T = icp_fit(model.points_world, model.chroma, tree, T_true, icp, seen, cfg, visible=visible)
        return float(np.linalg.norm(transform(T, model.points_world) - truth, axis=1).mean())

    assert error_m(True) < 0.01
    # on every learned point the hidden sides pull the fit onto the visible ones
    assert error_m(False) > 0.02


@pytest.mark.slow
def test_a_turned_box_missed_by_icp_on_every_point_is_found_by_the_visible_retry() -> None:
    flat = SyntheticBox((0.0, 0.0), (0.06, 0.03, 0.10), 0.0, (200, 40, 40))
    frame = ps.scene([flat, ps.BLUE, ps.GREEN])
    model = learn(organise(frame), ps.lab(frame) == 1)
    seen = organise(ps.scene([flat.moved(0.02, -0.02, np.pi / 2), ps.BLUE, ps.GREEN]))
    plane = fit_support_plane(seen)
    assert not recognise(model, seen, plane, DescriptorConfig(visible_retry_violations=-1.0)).found
    cfg = DescriptorConfig()  # the retry is on by default
    r = recognise(model, seen, plane, cfg)
    assert r.found and r.check is not None and r.check.violations <= 0.1
    truth = transform(ps.gt_motion(flat, 0.02, -0.02, np.pi / 2), model.points_world)
    assert np.linalg.norm(transform(r.T, model.points_world) - truth, axis=1).mean() < 0.01
    absent = organise(ps.scene([ps.BLUE, ps.GREEN]))
    assert not recognise(model, absent, fit_support_plane(absent), cfg).found


def test_the_visible_retry_takes_only_a_fit_resting_as_the_object_did() -> None:
    cfg = DescriptorConfig(visible_retry_violations=0.1, visible_retry_rest_m=0.002)
    fit = Check(
        visible=0.5,
        score_m=0.0025,
        inliers=1.0,
        violations=0.02,
        extent=1.1,
        outside=0.0,
        lift_m=0.0015,
    )
    assert accepted(fit, cfg) and retry_accepted(fit, cfg)
    assert not retry_accepted(replace(fit, violations=0.15), cfg)  # pokes out of the surface
    floating = replace(fit, lift_m=0.0028)  # standing on something, or fitted into a blob
    assert accepted(floating, cfg) and not retry_accepted(floating, cfg)
    assert retry_accepted(floating, replace(cfg, visible_retry_rest_m=-1.0))
    assert not retry_accepted(replace(fit, score_m=0.009), cfg)  # fails the acceptance tests


def _attempt(
    found: bool, score_m: float, violations: float = 0.02, lift_m: float = 0.0, visible: float = 0.9
) -> Recognition:
    """A fit of a window search as :func:`recognise` makes them."""
    check = Check(
        visible=visible,
        score_m=score_m,
        inliers=1.0,
        violations=violations,
        extent=1.0,
        outside=0.0,
        lift_m=lift_m,
    )
    return Recognition(found, 0.8, score_m, np.eye(4), (0, 0, 10, 10), check)


def test_a_loose_fit_that_passes_gives_way_to_a_clean_one_in_a_later_window() -> None:
    cfg = DescriptorConfig()
    loose = _attempt(True, 0.0045, violations=0.25)  # a quarter pokes out of the seen surface
    lifted = _attempt(True, 0.0045, lift_m=0.02)  # standing 2 cm above where it stood
    good = _attempt(True, 0.002)
    assert loose.check is not None and lifted.check is not None
    assert not clean(loose.check, cfg) and not clean(lifted.check, cfg)
    assert choose([loose, _attempt(False, 0.003), good], cfg) is good
    assert choose([lifted, good], cfg) is good
    assert choose([loose, lifted], cfg) is loose  # no clean one: the first that passed
    assert choose([loose, good], replace(cfg, prefer_clean=False)) is loose


def test_the_search_stops_at_the_first_clean_fit() -> None:
    cfg = DescriptorConfig()
    seen: list[int] = []

    def attempts() -> Iterator[Recognition]:
        for i, r in enumerate(
            [_attempt(False, 0.01), _attempt(True, 0.003), _attempt(True, 0.001)]
        ):
            seen.append(i)
            yield r

    r = choose(attempts(), cfg)
    assert r is not None and r.distance_m == 0.003 and seen == [0, 1]


def test_without_a_fit_that_passes_the_closest_well_seen_one_is_returned_not_found() -> None:
    cfg = DescriptorConfig()
    hidden = _attempt(False, 0.001, visible=0.1)  # mostly hidden, too little seen to tell
    far, near = _attempt(False, 0.02), _attempt(False, 0.009)
    r = choose([hidden, far, near], cfg)
    assert r is near and not r.found
    assert choose([hidden], cfg) is None
