"""Initial hypotheses, saliency, the relative height map, the RFCH descriptor."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bus.errors import InputError
from perception.push.cloud import fit_support_plane, organise
from perception.push.descriptor import (
    Check,
    DescriptorConfig,
    accepted,
    candidate_windows,
    colour_regions,
    learn,
    recognise,
)
from perception.push.heightmap import relative_height_map
from perception.push.hypotheses import HypothesisConfig, generate_hypotheses, saliency_map
from perception.push.synthetic import SyntheticBox
from perception.push.types import Hypothesis

from . import push_scenes as ps


def test_height_map_is_positive_on_a_box_and_zero_on_a_flat_table() -> None:
    h = np.zeros((64, 64))
    valid = np.ones((64, 64), dtype=bool)
    assert np.allclose(relative_height_map(h, valid), 0.0)
    h[24:40, 24:40] = 0.1
    rel = relative_height_map(h, valid)
    assert rel[28:36, 28:36].min() > 0
    assert rel[:8, :8].max() <= 1e-12


def test_saliency_peaks_on_a_coloured_blob() -> None:
    img = np.full((120, 160, 3), 0.5, dtype=np.float32)
    img[50:70, 70:90] = [1.0, 0.0, 0.0]
    s = saliency_map(img, 80.0, 10.0)
    assert s.shape == (120, 160)
    assert s[60, 80] > 3 * s[5, 5]


@pytest.mark.slow
def test_hypotheses_cover_every_box_and_no_table() -> None:
    frame = ps.scene()
    cloud = organise(frame)
    hyps = generate_hypotheses(cloud, fit_support_plane(cloud))
    labels = ps.lab(frame).reshape(-1)
    assert hyps
    for hyp in hyps:
        assert len(hyp) == len(hyp.pixel_index) == len(hyp.chroma)
        assert (labels[hyp.pixel_index] > 0).mean() > 0.9  # on objects, not the table
    for lab in (1, 2, 3):
        best = max((labels[h.pixel_index] == lab).mean() for h in hyps)
        assert best > 0.9, lab


@pytest.mark.slow
def test_descriptor_recognises_the_object_and_not_its_absence() -> None:
    red = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40), striped=True)
    frame = ps.scene([red, ps.BLUE, ps.GREEN])
    cloud = organise(frame)
    model = learn(cloud, ps.lab(frame) == 1)
    seen = organise(ps.scene([red.moved(0.05, -0.06, 0.2), ps.BLUE, ps.GREEN]))
    r = recognise(model, seen, fit_support_plane(seen))
    assert r.found and r.distance_m < 0.01
    absent = organise(ps.scene([ps.BLUE, ps.GREEN]))
    assert not recognise(model, absent, fit_support_plane(absent)).found
    with pytest.raises(InputError, match="valid pixels"):
        learn(cloud, np.zeros(frame.shape, dtype=bool))


@pytest.mark.slow
def test_descriptor_rejects_a_larger_box_of_the_same_colour_and_finds_a_covered_one() -> None:
    small = SyntheticBox((0.0, 0.0), (0.05, 0.05, 0.06), 0.3, (200, 40, 40))
    frame = ps.scene([small, ps.BLUE, ps.GREEN])
    model = learn(organise(frame), ps.lab(frame) == 1)
    # a bigger box of the same colour where the small one was: the small box fits into a
    # corner of it (within 1 cm), but the red surface it lies on is too large
    big = SyntheticBox((0.0, 0.0), (0.11, 0.09, 0.10), 0.3, (200, 40, 40))
    blob = organise(ps.scene([big, ps.BLUE, ps.GREEN]))
    r = recognise(model, blob, fit_support_plane(blob))
    assert not r.found
    assert r.check is not None and r.check.outside > 0.04
    # the small box moved, with a grey box in front covering about a third of it
    moved = small.moved(0.03, -0.04, 0.3)
    grey = SyntheticBox((0.0, -0.09), (0.12, 0.03, 0.05), 0.0, (128, 128, 128))
    frame_covered = ps.scene([moved, grey, ps.BLUE, ps.GREEN])
    uncovered = ps.scene([moved, ps.BLUE, ps.GREEN])
    assert (ps.lab(frame_covered) == 1).sum() < 0.8 * (ps.lab(uncovered) == 1).sum()
    covered = organise(frame_covered)
    r = recognise(model, covered, fit_support_plane(covered))
    assert r.found and r.check is not None and r.check.score_m < 0.01


@pytest.mark.slow
def test_colour_regions_seed_a_window_on_the_object_of_its_colours_only() -> None:
    red = SyntheticBox((0.0, 0.0), (0.08, 0.06, 0.10), 0.0, (200, 40, 40), striped=True)
    frame = ps.scene([red, ps.BLUE, ps.GREEN])
    model = learn(organise(frame), ps.lab(frame) == 1)
    cfg = DescriptorConfig()
    moved_frame = ps.scene([red.moved(0.05, -0.06, 0.2), ps.BLUE, ps.GREEN])
    seen = organise(moved_frame)
    plane = fit_support_plane(seen)
    usable = seen.valid & (seen.points_world @ plane[:3] + plane[3] > cfg.min_height_m)
    labels = ps.lab(moved_frame).reshape(-1)
    regions = colour_regions(model, seen, usable, cfg)
    assert regions
    for _score, pix in regions:  # none on the blue or green box
        assert (labels[pix] == 1).mean() > 0.9
    assert (labels[regions[0][1]] == 1).sum() > 0.5 * (labels == 1).sum()
    cands = candidate_windows(model, seen, plane, cfg)
    colour = [c for c in cands if c.source == "colour"]
    assert colour and (labels[colour[0].pixels] == 1).mean() > 0.9
    # a red box four times the learned one's image size is no candidate region
    big = SyntheticBox((0.0, 0.0), (0.16, 0.12, 0.14), 0.0, (200, 40, 40), striped=True)
    blob_frame = ps.scene([big, ps.BLUE, ps.GREEN])
    blob = organise(blob_frame)
    plane_b = fit_support_plane(blob)
    usable_b = blob.valid & (blob.points_world @ plane_b[:3] + plane_b[3] > cfg.min_height_m)
    assert (ps.lab(blob_frame) == 1).sum() > cfg.region_max_share * len(model.points_world)
    assert not colour_regions(model, blob, usable_b, cfg)


def test_acceptance_allows_a_looser_fit_only_when_little_pokes_out_of_the_surface() -> None:
    cfg = DescriptorConfig()
    fit = Check(visible=0.9, score_m=0.0, inliers=0.95, violations=0.0, extent=1.0, outside=0.0)

    def ok(score_m: float, violations: float) -> bool:
        return accepted(replace(fit, score_m=score_m, violations=violations), cfg)

    assert ok(0.9 * cfg.accept_distance_m, 0.45)  # close: violations do not matter
    between = 0.5 * (cfg.accept_distance_m + cfg.clear_distance_m)
    assert ok(between, 0.5 * cfg.clear_violations)
    assert not ok(between, 2.0 * cfg.clear_violations)  # a wrong object poking out
    assert not ok(1.05 * cfg.clear_distance_m, 0.0)
    assert not accepted(replace(fit, score_m=0.001, outside=0.3), cfg)  # inside a larger blob


def _best_share(hyps: list[Hypothesis], labels: np.ndarray, label: int) -> float:
    return max(((labels[h.pixel_index] == label).mean() for h in hyps), default=0.0)


def _best_cover(hyps: list[Hypothesis], labels: np.ndarray, label: int) -> float:
    """The largest share of the object that one hypothesis mostly on it covers."""
    n = max(1, int((labels == label).sum()))
    return max(
        (
            float((labels[h.pixel_index] == label).sum() / n)
            for h in hyps
            if (labels[h.pixel_index] == label).mean() > 0.5
        ),
        default=0.0,
    )


def test_an_object_seen_behind_another_of_its_colour_is_a_hypothesis_of_its_own() -> None:
    # a low yellow box behind a taller yellow one: in the image the tall box's top meets the
    # low box's top (one colour region), in space they are centimetres apart
    low = SyntheticBox((0.0, 0.09), (0.10, 0.10, 0.03), 0.0, (220, 200, 30))
    tall = SyntheticBox((0.0, -0.03), (0.16, 0.08, 0.10), 0.0, (220, 200, 30))
    frame = ps.scene([low, tall])
    cloud = organise(frame)
    labels = ps.lab(frame).reshape(-1)
    plane = fit_support_plane(cloud)
    assert _best_share(generate_hypotheses(cloud, plane), labels, 1) > 0.9
    joined = HypothesisConfig(max_step_m=10.0)  # regions not cut where space jumps
    assert _best_share(generate_hypotheses(cloud, plane, joined), labels, 1) < 0.5


@pytest.mark.slow
def test_an_object_of_many_colour_bins_is_found_as_a_surface() -> None:
    # a box painted with a smooth two-way colour gradient of constant brightness (no
    # corners for ORB): each colour bin holds a small patch of it, too small for a region
    box = SyntheticBox((0.0, 0.0), (0.07, 0.05, 0.05), 0.3, (60, 60, 60))
    frame = ps.scene([box, ps.BLUE])
    on = ps.lab(frame) == 1
    ys, xs = np.nonzero(on)
    u = (xs - xs.min()) / max(1, xs.max() - xs.min())
    v = (ys - ys.min()) / max(1, ys.max() - ys.min())
    rgb = frame.rgb.copy()
    r, g = 20 + 100 * u, 20 + 100 * v
    rgb[ys, xs] = np.stack([r, g, 200 - r - g], axis=1).astype(np.uint8)
    frame = replace(frame, rgb=rgb)
    cloud = organise(frame)
    labels = ps.lab(frame).reshape(-1)
    plane = fit_support_plane(cloud)
    # coverage of the object by one hypothesis lying on it; saliency off (here it would find
    # the lone box too, in clutter its regions span several objects)
    no_saliency = HypothesisConfig(saliency_sigmas=1e9)
    hyps = generate_hypotheses(cloud, plane, no_saliency)
    assert _best_cover(hyps, labels, 1) > 0.9
    assert all((labels[h.pixel_index] > 0).mean() > 0.9 for h in hyps)
    no_surface = replace(no_saliency, surface_regions=False)
    assert _best_cover(generate_hypotheses(cloud, plane, no_surface), labels, 1) < 0.5
