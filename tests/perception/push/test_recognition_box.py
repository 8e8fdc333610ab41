"""The box test of recognition: the surface of the object's colours that a match lies on."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from perception.push.cloud import fit_support_plane, organise
from perception.push.descriptor import (
    Check,
    DescriptorConfig,
    LearnedView,
    accepted,
    concave_creases,
    learn,
    recognise,
)
from perception.push.synthetic import SyntheticBox

from . import push_scenes as ps


@pytest.mark.slow
def test_a_few_pixels_of_a_touching_neighbour_in_the_mask_do_not_join_it_to_the_match() -> None:
    blue = SyntheticBox((0.0, 0.0), (0.06, 0.06, 0.06), 0.0, (40, 60, 200))
    red = SyntheticBox((0.06, 0.0), (0.06, 0.06, 0.06), 0.0, (200, 40, 40))  # touching it
    frame = ps.scene([blue, red])
    cloud = organise(frame)
    labels = ps.lab(frame).reshape(-1)
    # the learning mask holds the blue box and a few (4 %) of the red box's pixels, along
    # the edge where the boxes touch
    on_red = np.flatnonzero((labels == 2) & cloud.valid)
    on_red = on_red[np.argsort(cloud.points_world[on_red, 0])]
    n_blue = int(((labels == 1) & cloud.valid).sum())
    mask = labels == 1
    mask[on_red[: int(0.04 * n_blue)]] = True
    model = learn(cloud, mask)
    cfg = DescriptorConfig()
    r = recognise(model, cloud, fit_support_plane(cloud), cfg)
    assert r.found and r.check is not None and r.check.outside <= cfg.max_outside
    # with every learned colour (and no cut where the colour changes) the red box is part of
    # the surface, larger than the box
    loose = replace(cfg, box_colour_mass=1.0, box_colour_edges=False)
    old = recognise(model, cloud, fit_support_plane(cloud), loose)
    assert not old.found and old.check is not None and old.check.outside > cfg.max_outside


BLUE = SyntheticBox((0.0, 0.05), (0.07, 0.07, 0.07), 0.3, (40, 60, 200))
GREY = SyntheticBox((-0.02, -0.05), (0.07, 0.04, 0.16), 0.0, (128, 128, 128))  # in front


@pytest.mark.slow
def test_an_object_learned_mostly_hidden_is_found_with_its_hidden_part_in_view() -> None:
    frame = ps.scene([BLUE, GREY])
    model = learn(organise(frame), ps.lab(frame) == 1)  # a quarter of the box is in sight
    assert model.view is not None
    cfg = DescriptorConfig()
    for dx, dy, dyaw in ((0.08, -0.02, 0.2), (0.1, 0.0, -0.3), (-0.1, 0.02, 0.5)):
        test = organise(ps.scene([BLUE.moved(dx, dy, dyaw)]))
        plane = fit_support_plane(test)
        # all of it in sight lies beyond the learned points' box ...
        strict = recognise(model, test, plane, replace(cfg, box_learned_view=False))
        assert not strict.found and strict.check is not None
        assert strict.check.outside > cfg.max_outside
        # ... but where the grey box hid it when it was learned
        r = recognise(model, test, plane, cfg)
        assert r.found and r.check is not None and r.check.outside <= cfg.max_outside


@pytest.mark.slow
def test_what_the_learned_view_saw_still_bounds_the_object() -> None:
    frame = ps.scene([BLUE])
    model = learn(organise(frame), ps.lab(frame) == 1)
    cfg = DescriptorConfig()
    # boxes of its colour larger than it, in every direction: their extra part lies where the
    # camera saw the table (or, for a match turned over, below it)
    for size in ((0.14, 0.07, 0.07), (0.07, 0.14, 0.07), (0.07, 0.07, 0.14), (0.12, 0.12, 0.07)):
        for dx, dy, dyaw in ((0.08, -0.02, 0.2), (0.1, 0.0, -0.3)):
            big = replace(BLUE, size_m=size).moved(dx, dy, dyaw)
            test = organise(ps.scene([big]))
            assert not recognise(model, test, fit_support_plane(test), cfg).found, size


def test_the_learned_view_tells_what_the_camera_could_not_see() -> None:
    frame = ps.scene([BLUE, GREY])
    cloud = organise(frame)
    view = LearnedView.of(cloud)
    lab = ps.lab(frame).reshape(-1)
    on_grey = cloud.points_world[(lab == 2) & cloud.valid][::50]
    towards_cam = cloud.T_world_cam[:3, 3] - on_grey
    towards_cam /= np.linalg.norm(towards_cam, axis=1, keepdims=True)
    assert view.hidden(on_grey - 0.03 * towards_cam, 0.01).all()  # behind the grey box
    assert not view.hidden(on_grey, 0.01).any()  # on it
    assert not view.hidden(on_grey + 0.03 * towards_cam, 0.01).any()  # in front of it
    outside = np.array([[5.0, 0.0, 0.0]])  # out of the image
    assert not view.hidden(outside, 0.01).any()


@pytest.mark.slow
def test_a_model_learned_from_part_of_the_object_allows_for_the_rest_of_it() -> None:
    long = SyntheticBox((0.0, 0.05), (0.16, 0.06, 0.06), 0.3, (40, 60, 200))
    frame = ps.scene([long])
    cloud = organise(frame)
    on_it = (ps.lab(frame) == 1).reshape(-1) & cloud.valid
    along = cloud.points_world[:, :2] @ np.array([np.cos(0.3), np.sin(0.3)])
    part = on_it & (along < np.percentile(along[on_it], 40))  # the mask held 40 % of it
    model = learn(cloud, part)
    assert learn(cloud, on_it).outside_learned <= 0.02
    assert 0.2 <= model.outside_learned <= 0.7
    cfg = DescriptorConfig()
    off = replace(cfg, box_learned_extent=0.0)
    assert learn(cloud, part, off).outside_learned == 0.0
    for dx, dy, dyaw in ((0.06, -0.02, 0.2), (0.04, 0.0, -0.3)):
        test = organise(ps.scene([long.moved(dx, dy, dyaw)]))
        plane = fit_support_plane(test)
        # the rest of the box lies outside the part's box wherever the box is found ...
        strict = recognise(model, test, plane, off)
        assert not strict.found and strict.check is not None
        assert strict.check.outside > cfg.max_outside
        # ... as it did where it was learned
        r = recognise(model, test, plane, cfg)
        assert r.found, (dx, dy, dyaw)
        # a box of its colour twice as large is still too large
        big = replace(long, size_m=(0.32, 0.12, 0.12)).moved(dx, dy, dyaw)
        test = organise(ps.scene([big]))
        assert not recognise(model, test, fit_support_plane(test), cfg).found


def test_the_learned_extent_allows_only_a_clean_fit_resting_as_the_object_did() -> None:
    cfg = DescriptorConfig()
    fit = Check(visible=1.0, score_m=0.002, inliers=1.0, violations=0.05, extent=1.0, outside=0.3)
    assert accepted(fit, cfg, outside_learned=0.38)
    assert not accepted(fit, cfg)  # learned whole: the surface is too large
    assert not accepted(replace(fit, lift_m=0.006), cfg, outside_learned=0.38)  # floating
    assert not accepted(replace(fit, violations=0.25), cfg, outside_learned=0.38)
    # at most box_learned_extent more than max_outside
    assert not accepted(replace(fit, outside=0.5), cfg, outside_learned=0.9)
    assert not accepted(fit, replace(cfg, box_learned_extent=0.0), outside_learned=0.38)


@pytest.mark.slow
def test_an_object_whose_foot_was_hidden_when_learned_may_reach_down_to_the_table() -> None:
    tall = SyntheticBox((0.0, 0.05), (0.06, 0.06, 0.16), 0.0, (40, 60, 200))
    low = SyntheticBox((0.0, -0.05), (0.16, 0.04, 0.11), 0.0, (128, 128, 128))  # its foot
    frame = ps.scene([tall, low])
    cloud = organise(frame)
    model = learn(cloud, ps.lab(frame) == 1)  # its upper part, above the grey box
    assert model.view is not None and model.view.table_z is not None
    assert abs(model.view.table_z - float(cloud.points_world[cloud.valid][:, 2].min())) < 0.01
    learned_foot = float(model.points_world[:, 2].min()) - model.view.table_z
    assert learned_foot > 0.05  # the learned points begin well above the table
    cfg = DescriptorConfig()
    for dx, dy, dyaw in ((0.08, -0.02, 0.2), (-0.08, 0.0, -0.3)):
        test = organise(ps.scene([tall.moved(dx, dy, dyaw)]))
        plane = fit_support_plane(test)
        # in sight down to the table: its foot lies below the learned points' box, ...
        old = recognise(model, test, plane, replace(cfg, box_hidden_to_table=False))
        assert not old.found and old.check is not None and old.check.outside > cfg.max_outside
        # ... where the grey box hid it when it was learned, above the table
        r = recognise(model, test, plane, cfg)
        assert r.found and r.check is not None and r.check.outside <= cfg.max_outside


@pytest.mark.slow
def test_a_neighbour_of_one_of_its_colours_touching_another_of_its_faces_is_not_joined() -> None:
    # a two-coloured object (a red and a yellow box glued side by side) ...
    red = SyntheticBox((0.0, 0.0), (0.06, 0.06, 0.06), 0.0, (200, 40, 40))
    yellow = SyntheticBox((0.06, 0.0), (0.06, 0.06, 0.06), 0.0, (230, 210, 40))
    frame = ps.scene([red, yellow])
    model = learn(organise(frame), ps.lab(frame) > 0)
    # ... found again with a yellow box touching its red side
    other = SyntheticBox((-0.06, 0.0), (0.06, 0.06, 0.06), 0.0, (230, 210, 40))
    test = organise(ps.scene([red, yellow, other]))
    plane = fit_support_plane(test)
    cfg = DescriptorConfig()
    r = recognise(model, test, plane, cfg)
    assert r.found and r.check is not None and r.check.outside <= cfg.max_outside
    # joined through the red face, the yellow box looked like more of the object
    old = recognise(model, test, plane, replace(cfg, box_colour_edges=False))
    assert not old.found and old.check is not None and old.check.outside > cfg.max_outside


@pytest.mark.slow
def test_a_same_coloured_box_the_object_touches_is_cut_off_at_the_crease() -> None:
    cube = SyntheticBox((0.0, 0.0), (0.06, 0.06, 0.06), 0.0, (40, 60, 200))
    tall = SyntheticBox((0.0, 0.06), (0.08, 0.06, 0.16), 0.0, (40, 60, 200))  # behind it
    alone = ps.scene([cube])
    model = learn(organise(alone), ps.lab(alone) == 1)
    test = organise(ps.scene([cube, tall]))
    plane = fit_support_plane(test)
    cfg = DescriptorConfig()
    r = recognise(model, test, plane, cfg)
    assert r.found and r.check is not None and r.check.outside <= cfg.max_outside
    # without the cut the tall box's front face joins the cube's top across the edge where
    # they touch, and most of that surface lies outside the cube's box
    uncut = recognise(model, test, plane, replace(cfg, box_crease_deg=0.0))
    assert not uncut.found and uncut.check is not None
    assert uncut.check.outside > cfg.max_outside


def test_creases_lie_where_a_surface_meets_one_rising_behind_it() -> None:
    u, v = np.meshgrid(np.linspace(0.0, 0.1, 21), np.linspace(0.0, 0.1, 11))
    # a floor and a ramp rising from it at 45° (columns 10 on)
    fold = np.stack([u, v, np.where(u < 0.05, 0.0, u - 0.05)], axis=2)
    above, below = np.array([0.05, 0.05, 1.0]), np.array([0.05, 0.05, -1.0])
    cut = concave_creases(fold, above, 30.0)  # seen from above: an inner corner
    cols = np.flatnonzero(cut.any(axis=0))
    assert len(cols) and cols.min() >= 8 and cols.max() <= 11  # beside the fold only
    assert not concave_creases(fold, below, 30.0).any()  # from below: an outer edge
    assert not concave_creases(fold, above, 50.0).any()
    flat = np.stack([u, v, 0.3 * u + 0.1 * v], axis=2)
    assert not concave_creases(flat, above, 5.0).any()
    # the inside of a can of 3.3 cm radius, 2 mm a pixel: 3.5° from pixel to pixel
    a = np.linspace(-1.2, 1.2, 40)
    x, z = 0.033 * np.sin(a), 0.033 - 0.033 * np.cos(a)
    inside = np.stack([np.tile(x, (11, 1)), np.tile(v[:, :1], (1, 40)), np.tile(z, (11, 1))], 2)
    assert not concave_creases(inside, above, 30.0).any()
    holes = fold.copy()
    holes[5, 3] = np.nan  # an invalid pixel cuts nothing around it
    assert not concave_creases(holes, above, 30.0)[:, :7].any()
