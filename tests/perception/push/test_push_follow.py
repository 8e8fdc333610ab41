"""Which hypothesis the tracker follows and what it keeps: colour-seeded search, the pushed
one's proxy and part, a neighbour met in a valley,
a low object's hypothesis."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from perception.push.cloud import fit_support_plane, organise
from perception.push.hypotheses import HypothesisConfig, generate_hypotheses
from perception.push.surface import unenclosed_foreign
from perception.push.synthetic import SyntheticBox, render
from perception.push.tracker import PushTracker, TrackerConfig
from perception.push.tracking.grouping import representative, sharing
from perception.push.tracking.relocalisation import colour_regions
from perception.push.types import Hypothesis, HypothesisOutcome

from . import push_scenes as ps


def _grid(x0: float, y0: float, nx: int, ny: int, step: float = 0.005) -> np.ndarray:
    xs, ys = np.meshgrid(x0 + step * np.arange(nx), y0 + step * np.arange(ny))
    return np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 0.05)], axis=1)


def _hyp(hyp_id: int, points: np.ndarray, pixels: np.ndarray | None = None) -> Hypothesis:
    n = len(points)
    return Hypothesis(
        id=hyp_id,
        points_world=points,
        rgb=np.full((n, 3), 0.5, np.float32),
        chroma=np.full((n, 3), 1 / 3, np.float32),
        pixel_index=np.arange(n, dtype=np.int64) if pixels is None else pixels,
        confirmations=np.ones(n, dtype=np.int32),
        source="test",
    )


def _outcome(
    before: Hypothesis, score_m: float = 0.002, result: Hypothesis | None = None
) -> HypothesisOutcome:
    return HypothesisOutcome(
        hypothesis_id=before.id,
        source="test",
        T_motion=np.eye(4),
        motion_m=0.1,
        score_m=score_m,
        changed_fraction=1.0,
        accepted=True,
        reason="",
        verified=np.ones(len(before), dtype=bool),
        result=result if result is not None else before,
        before=before,
    )


def test_the_proxy_of_an_unverified_pushed_hypothesis_is_the_one_on_its_object() -> None:
    pushed = _hyp(1, _grid(0.0, 0.0, 8, 8))
    on_object = _outcome(_hyp(2, _grid(-0.005, -0.005, 10, 10)))
    # holds all of the pushed points too, but spans two neighbours besides
    spanning = _outcome(_hyp(3, np.vstack([_grid(0.0, 0.0, 8, 8), _grid(0.05, 0.0, 16, 8)])))
    for order in ([on_object, spanning], [spanning, on_object]):
        assert sharing(pushed, order, 0.012) == 2
    # one holding too little of it is no proxy
    far = _outcome(_hyp(4, _grid(0.2, 0.2, 8, 8)))
    assert sharing(pushed, [far], 0.012) is None


def test_a_poorly_matched_pushed_hypothesis_is_followed_through_its_better_part() -> None:
    tracker = PushTracker()
    span_pts = np.vstack([_grid(0.0, 0.0, 8, 8), _grid(0.04, 0.0, 8, 8)])
    span_result = _hyp(1, span_pts, np.arange(128, dtype=np.int64))
    part_result = _hyp(2, _grid(0.0, 0.0, 8, 8), np.arange(64, dtype=np.int64))
    pushed = _outcome(_hyp(1, span_pts), score_m=0.008, result=span_result)
    part = _outcome(_hyp(2, _grid(0.0, 0.0, 8, 8)), score_m=0.003, result=part_result)
    assert representative(pushed, [pushed, part], tracker.config) is part
    # a pushed hypothesis that matched well stays followed itself
    good = _outcome(_hyp(1, span_pts), score_m=0.004, result=span_result)
    assert representative(good, [good, part], tracker.config) is good
    # a part that ended up elsewhere after the push is not the pushed object
    away = _outcome(
        _hyp(2, _grid(0.0, 0.0, 8, 8)),
        score_m=0.003,
        result=_hyp(2, _grid(0.0, 0.0, 8, 8), np.arange(500, 564, dtype=np.int64)),
    )
    assert representative(pushed, [pushed, away], tracker.config) is pushed
    # one as large holding the same points that ended up elsewhere matched better: the
    # pushed hypothesis' own place is the doubtful one (it was placed on a moved twin)
    same = _outcome(
        _hyp(3, _grid(-0.005, 0.0, 18, 8)),
        score_m=0.003,
        result=_hyp(3, _grid(0.0, 0.0, 18, 8), np.arange(500, 644, dtype=np.int64)),
    )
    assert representative(pushed, [pushed, same], tracker.config) is same
    within = PushTracker(TrackerConfig(rep_elsewhere=False))
    assert representative(pushed, [pushed, same], within.config) is pushed


def _moved(outcome: HypothesisOutcome, shift: tuple[float, float, float]) -> HypothesisOutcome:
    outcome.T_motion = np.eye(4)
    outcome.T_motion[:3, 3] = shift
    return outcome


def test_a_pushed_hypothesis_that_went_where_the_push_sent_it_keeps_being_followed() -> None:
    tracker = PushTracker()
    span_pts = np.vstack([_grid(0.0, 0.0, 8, 8), _grid(0.04, 0.0, 8, 8)])
    span_result = _hyp(1, span_pts, np.arange(128, dtype=np.int64))
    # poorly matched, but it went 14 cm along a 15 cm push
    pushed = _moved(_outcome(_hyp(1, span_pts), 0.008, span_result), (0.14, 0.0, 0.0))
    # a larger hypothesis of the same points matched better on a look-alike 25 cm away
    larger = _moved(
        _outcome(
            _hyp(3, _grid(-0.005, 0.0, 18, 8)),
            0.003,
            _hyp(3, _grid(0.0, 0.0, 18, 8), np.arange(500, 644, dtype=np.int64)),
        ),
        (0.2, 0.15, 0.0),
    )
    up = np.array([0.0, 0.0, 1.0])
    push = SimpleNamespace(push_shift=np.array([0.15, 0.0, 0.0]), up=up)
    assert representative(pushed, [pushed, larger], tracker.config, push) is pushed  # type: ignore[arg-type]
    # without the push it is given up as before, and for one that went the push's way too
    assert representative(pushed, [pushed, larger], tracker.config) is larger
    _moved(larger, (0.13, 0.01, 0.0))
    assert representative(pushed, [pushed, larger], tracker.config, push) is larger  # type: ignore[arg-type]
    # a pushed hypothesis that went elsewhere than the push sent it is no reason to keep it
    _moved(pushed, (0.0, 0.14, 0.0))
    _moved(larger, (0.2, 0.15, 0.0))
    assert representative(pushed, [pushed, larger], tracker.config, push) is larger  # type: ignore[arg-type]


@pytest.mark.slow
def test_colour_regions_seed_the_search_where_the_hypothesis_colours_are() -> None:
    before, after = ps.push_pair(0.07, 0.03, 0.4)
    tracker = PushTracker()
    hyps = tracker.observe_before(before)
    lab_b = ps.lab(before).reshape(-1)
    red = max(hyps, key=lambda h: int((lab_b[h.pixel_index] == 1).sum()))
    assert (lab_b[red.pixel_index] == 1).mean() > 0.9
    cloud = organise(after)
    plane = tracker.plane
    assert plane is not None
    above = cloud.valid & (np.nan_to_num(cloud.points_world @ plane[:3] + plane[3]) > 0.01)
    regions = colour_regions(red, cloud, above, tracker.config)
    assert regions
    lab_a = ps.lab(after).reshape(-1)
    red_after = cloud.points_world[(lab_a == 1) & cloud.valid].mean(axis=0)
    pts, _chroma = regions[0]
    assert np.linalg.norm(pts.mean(axis=0) - red_after) < 0.03
    # none on the blue or green box, whose colours the red hypothesis does not have
    for other in (2, 3):
        centre = cloud.points_world[(lab_a == other) & cloud.valid].mean(axis=0)
        assert all(np.linalg.norm(p.mean(axis=0) - centre) > 0.03 for p, _ in regions)
    assert colour_regions(red, cloud, above, TrackerConfig(colour_regions=0)) == []


def _two_part_graph() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A 4 × 8 image: own colour in columns 0–3, foreign in 4–7; every neighbour pair within
    a part joined and one pair across the seam joined at a ridge (noisy normals)."""
    h, w = 4, 8
    nodes = np.arange(h * w)
    pairs = [(r * w + c, r * w + c + 1) for r in range(h) for c in range(w - 1) if c != 3]
    pairs += [(r * w + c, (r + 1) * w + c) for r in range(h - 1) for c in range(w)]
    pairs.append((3, 4))
    i, j = (np.array(x) for x in zip(*pairs, strict=True))
    ridge = np.zeros(len(i), dtype=bool)
    ridge[-1] = True
    own = (nodes % w) < 4
    return nodes, i, j, ridge, own


def test_a_foreign_part_meeting_the_object_in_a_valley_is_cut() -> None:
    nodes, i, j, ridge, own = _two_part_graph()
    seam_i = np.array([3, 11, 19, 27])
    seam_j = seam_i + 1
    foreign = ~own
    for valley, limit, dropped in (
        ([True, True, True, False], 0.4, True),  # touching objects: mostly a valley
        ([False, False, False, False], 0.4, False),  # another face of the object: a ridge
        ([True, True, True, False], 1.0, False),  # the rule off
    ):
        drop = unenclosed_foreign(
            nodes,
            i,
            j,
            ridge,
            own,
            (4, 8),
            0.5,
            (seam_i, seam_j, np.array(valley)),
            limit,
        )
        assert bool(drop[foreign].all()) is dropped and not drop[own].any(), (valley, limit)


@pytest.mark.slow
def test_a_low_object_between_taller_ones_keeps_its_hypothesis() -> None:
    low = SyntheticBox((0.0, -0.05), (0.06, 0.05, 0.02), 0.0, (40, 180, 60))
    tall = SyntheticBox((0.0, 0.0), (0.14, 0.05, 0.15), 0.0, (200, 40, 40))
    tall2 = SyntheticBox((0.085, -0.05), (0.05, 0.05, 0.15), 0.0, (40, 60, 200))
    f = render([low, tall, tall2], ps.W, ps.H)
    cloud = organise(f)
    plane = fit_support_plane(cloud)
    lab = ps.lab(f).reshape(-1)
    for rim_share, found in ((0.3, True), (1.1, False)):  # 1.1: the relative height map alone
        hyps = generate_hypotheses(cloud, plane, HypothesisConfig(min_rim_share=rim_share))
        on_low = [h for h in hyps if (lab[h.pixel_index] == 1).mean() >= 0.5]
        assert bool(on_low) is found, rim_share


def test_the_rest_of_its_own_surface_does_not_hide_that_a_region_rises_from_the_table() -> None:
    from perception.push.hypotheses import rises_from_table

    h, w = 20, 20
    height = np.full((h, w), 0.02)  # the region (rows 8-11, cols 8-11) and its own surface
    height[:10, 12:] = 0.05  # a taller neighbour behind on the right
    height[10:, 12:] = 0.0  # the table in front on the right
    rows, cols = np.meshgrid(np.arange(8, 12), np.arange(8, 12), indexing="ij")
    pix = (rows * w + cols).ravel()
    valid = np.ones(h * w, dtype=bool)
    flat = height.reshape(-1)
    whole_ring = HypothesisConfig(rim_level_out=False)
    assert not rises_from_table(pix, flat, valid, (h, w), whole_ring)  # table under 30 %
    level_out = HypothesisConfig()
    assert rises_from_table(pix, flat, valid, (h, w), level_out)
    # on the table (nothing lower around it) it still does not rise
    assert not rises_from_table(pix, np.zeros(h * w), valid, (h, w), level_out)


def _pushed_and_neighbour(
    nb_pixels: np.ndarray,
) -> tuple[HypothesisOutcome, Hypothesis, HypothesisOutcome]:
    pushed = _outcome(_hyp(1, _grid(0.0, 0.0, 8, 8)))
    pushed.T_motion = np.eye(4)
    pushed.T_motion[0, 3] = 0.10
    # its result: 64 confirmed points on itself (pixels 0-63), 64 candidates (64-127)
    res = _hyp(1, _grid(0.1, 0.0, 16, 8), np.arange(128, dtype=np.int64))
    res.confirmations = np.r_[np.ones(64, np.int32), np.zeros(64, np.int32)]
    pushed.result = res
    # a hypothesis from elsewhere before the push that moved differently (6 cm the other way)
    nb = _outcome(_hyp(2, _grid(0.2, 0.0, 8, 8)), result=_hyp(2, _grid(0.14, 0.0, 8, 8), nb_pixels))
    nb.T_motion = np.eye(4)
    nb.T_motion[0, 3] = -0.06
    return pushed, res, nb
