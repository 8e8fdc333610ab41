"""Extension through an object's surface: creases, foreign colours, table height, splitting."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from perception.push.cloud import fit_support_plane, organise
from perception.push.surface import connected_extension, creases, pixel_normals
from perception.push.synthetic import SyntheticBox, render
from perception.push.tracker import PushTracker
from perception.push.verify import VerifyConfig, height_threshold

from . import push_scenes as ps


def _top_face(cloud_pts: np.ndarray, normals: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return np.asarray(mask & (np.nan_to_num(normals[:, 2]) > 0.95) & np.isfinite(cloud_pts[:, 2]))


def test_normals_point_to_the_camera_and_are_not_blended_at_edges() -> None:
    f = ps.scene([ps.RED])
    c = organise(f)
    n = pixel_normals(c)
    red = ps.lab(f).reshape(-1) == 1
    view = c.points_world - c.T_world_cam[:3, 3]
    ok = c.valid & np.isfinite(n[:, 0])
    assert np.all(np.einsum("ij,ij->i", n[ok], view[ok]) <= 1e-9)
    # every pixel of the box has the normal of one of its faces (one-sided differences)
    box_n = n[red & ok]
    nearest_axis = np.max(np.abs(box_n @ ps.RED.pose()[:3, :3]), axis=1)
    assert np.mean(nearest_axis > 0.99) > 0.9


def _two_coloured_box() -> tuple[np.ndarray, np.ndarray, np.ndarray, object]:
    """A red box whose sides are repainted blue: (seeds, core chroma, pool, cloud)."""
    f = ps.scene([ps.RED, ps.BLUE, ps.GREEN])
    c = organise(f)
    n = pixel_normals(c)
    box = (ps.lab(f).reshape(-1) == 1) & c.valid
    top = _top_face(c.points_world, n, box)
    c.chroma[box & ~top] = np.array([0.15, 0.25, 0.6], dtype=np.float32)
    seeds = np.flatnonzero(top)
    return seeds, np.unique(np.round(c.chroma[seeds], 2), axis=0), box, c


def test_differently_coloured_faces_join_across_convex_creases() -> None:
    seeds, core_chroma, box, c = _two_coloured_box()
    for join_convex, expect_sides in ((True, True), (False, False)):
        cfg = VerifyConfig(join_convex=join_convex)
        kept, cand = connected_extension(seeds, seeds, core_chroma, c, box, cfg)  # type: ignore[arg-type]
        got = np.zeros(len(box), dtype=bool)
        got[kept] = True
        got[cand] = True
        share = got[box].mean()
        assert (share > 0.95) if expect_sides else (share < 0.7), (join_convex, share)


def test_creases_are_told_apart_by_how_the_surface_bends() -> None:
    cfg = VerifyConfig()
    up, front = np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, -1.0, 0.0]])
    # a box's top edge (seen from the front, above): top point behind, front point below
    ridge_dp = np.array([[0.0, 0.003, 0.0]]) - np.array([[0.0, 0.0, -0.003]])
    # a low box's top meeting a taller box's front face: top point in front, face point above
    valley_dp = np.array([[0.0, -0.003, 0.0]]) - np.array([[0.0, 0.0, 0.003]])
    convex, concave = creases(up, front, ridge_dp, cfg)
    assert convex[0] and not concave[0]
    convex, concave = creases(up, front, valley_dp, cfg)
    assert concave[0] and not convex[0]
    # a pair running along the crease line (where two objects meet at a point) is no ridge
    along_dp = np.array([[0.004, 0.001, -0.001]])
    convex, _ = creases(up, front, along_dp, cfg)
    assert not convex[0]


@pytest.mark.slow
def test_a_coplanar_neighbour_of_another_colour_is_cut_but_a_print_is_kept() -> None:
    red = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.08), 0.0, (200, 40, 40))
    yellow = SyntheticBox((0.08, 0.0), (0.08, 0.06, 0.08), 0.0, (230, 200, 40))
    f = render([red, yellow], ps.W, ps.H)
    c = organise(f)
    lab = ps.lab(f).reshape(-1)
    pool = (lab > 0) & c.valid
    seeds = np.flatnonzero((lab == 1) & c.valid)
    core = np.unique(np.round(c.chroma[seeds], 2), axis=0)
    for enclosure, fp_max, fp_min in ((0.5, 0.02, 0.0), (0.0, 1.0, 0.3)):
        cfg = VerifyConfig(min_foreign_enclosure=enclosure)
        kept, cand = connected_extension(seeds, seeds, core, c, pool, cfg)
        fp = float(np.mean(lab[np.concatenate([kept, cand])] == 2))
        assert fp_min <= fp <= fp_max, (enclosure, fp)
    # a yellow patch printed inside the red box's top face stays part of it
    n = pixel_normals(c)
    top = _top_face(c.points_world, n, (lab == 1) & c.valid)
    ctr = c.points_world[top].mean(axis=0)
    patch = top & (np.linalg.norm(c.points_world - ctr, axis=1) < 0.015)
    c.chroma[patch] = np.array([0.5, 0.45, 0.05], dtype=np.float32)
    own = np.flatnonzero((lab == 1) & c.valid & ~patch)
    kept, cand = connected_extension(own, own, core, c, (lab == 1) & c.valid, VerifyConfig())
    got = np.zeros(len(lab), dtype=bool)
    got[kept] = True
    got[cand] = True
    assert got[patch].mean() > 0.95


def test_height_threshold_follows_the_table_noise() -> None:
    cfg = VerifyConfig()
    rng = np.random.default_rng(0)
    clean = np.concatenate([rng.normal(0.0, 1e-5, 5000), rng.uniform(0.02, 0.1, 500)])
    noisy = np.concatenate([rng.normal(0.0, 0.003, 5000), rng.uniform(0.02, 0.1, 500)])
    assert height_threshold(clean, cfg) == cfg.min_height_floor_m
    assert height_threshold(noisy, cfg) == cfg.min_height_m
    mid = rng.normal(0.0, 0.001, 5000)
    assert 0.003 < height_threshold(mid, cfg) < 0.006
    # on a synthetic frame the table is exact: the floor applies
    f = ps.scene()
    c = organise(f)
    plane = fit_support_plane(c)
    h = c.points_world[c.valid] @ plane[:3] + plane[3]
    assert height_threshold(h, dataclasses.replace(cfg)) == cfg.min_height_floor_m


@pytest.mark.slow
def test_a_followed_hypothesis_holding_two_objects_follows_one_when_they_separate() -> None:
    # two touching red boxes pushed together (one segment), then apart
    a = SyntheticBox((0.0, 0.0), (0.06, 0.06, 0.08), 0.0, (200, 40, 40))
    b = SyntheticBox((0.0, 0.061), (0.06, 0.06, 0.08), 0.0, (200, 40, 40))
    frames = [
        render([a, b, ps.GREEN], ps.W, ps.H),
        render([a.moved(0.06, -0.02, 0.0), b.moved(0.06, -0.02, 0.0), ps.GREEN], ps.W, ps.H),
        render([a.moved(0.12, -0.06, 0.3), b.moved(0.03, 0.03, -0.2), ps.GREEN], ps.W, ps.H),
    ]
    tracker = PushTracker()
    tracker.observe_before(frames[0])
    first = tracker.observe_after(frames[1])
    assert first.objects, first.message
    lab1 = ps.lab(frames[1]).reshape(-1)[first.objects[0].pixel_index]
    assert np.isin(lab1, [1, 2]).mean() > 0.95 and (lab1 == 1).any() and (lab1 == 2).any()
    second = tracker.observe_after(frames[2])
    assert second.objects, second.message
    lab2 = ps.lab(frames[2]).reshape(-1)[second.objects[0].pixel_index]
    major = int(np.bincount(lab2).argmax())
    assert major in (1, 2)
    ratio, fp = ps.ratio_fp(second.segment_mask, frames[2].labels, major)
    assert ratio > 0.6 and fp < 0.1, (ratio, fp)
