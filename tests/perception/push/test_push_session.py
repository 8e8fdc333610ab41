"""A push session: one object followed across pushes, verified, extended and learned."""

from __future__ import annotations

import numpy as np
import pytest

from bus.errors import InputError
from perception.push.cloud import organise
from perception.push.session import (
    PushSession,
    PushTrackingConfig,
    subsample,
    subsample_mask,
    upsample_mask,
)

from . import push_scenes as ps

#: the synthetic scenes are rendered at the resolution the tracker's defaults are set for
FULL = PushTrackingConfig(pixel_stride=1)


def _three_pushes() -> list:  # type: ignore[type-arg]
    moves = [(0.07, 0.03, 0.4), (-0.05, 0.06, -0.3), (0.04, -0.07, 0.5)]
    box, frames = ps.RED, [ps.scene()]
    for m in moves:
        box = box.moved(*m)
        frames.append(ps.scene([box, ps.BLUE, ps.GREEN]))
    return frames


@pytest.mark.slow
def test_a_session_follows_verifies_and_learns_the_pushed_segment_over_three_pushes() -> None:
    frames = _three_pushes()
    red = ps.lab(frames[0]) == 1
    session = PushSession(frames[0], red, FULL)
    assert session.target is not None and not session.verified
    assert session.target_points is session.target.points_world
    steps = [session.after_push(f, np.array([0.07, 0.03, 0.0])) for f in frames[1:]]
    for k, step in enumerate(steps):
        assert step.moved and step.verified, (k, step.analysis.message)
        ratio, fp = ps.ratio_fp(step.mask, frames[k + 1].labels, 1)
        assert ratio > 0.85 and fp < 0.05, (k, ratio, fp)
        assert step.motion_m > 0.03
        assert len(step.points_world) >= step.n_verified > 0
    assert steps[-1].n_verified >= steps[0].n_verified  # points accumulate
    # the descriptor is learned after the first two pushes, not the third
    assert [s.learned for s in steps] == [True, True, False]
    assert session.model is not None and session.pushes == session.pushes_made == 3
    np.testing.assert_array_equal(session.target_points, steps[-1].points_world)


@pytest.mark.slow
def test_a_push_the_hand_did_not_make_teaches_nothing_and_a_miss_keeps_the_object() -> None:
    frames = _three_pushes()
    session = PushSession(frames[0], ps.lab(frames[0]) == 1, FULL)
    refused = session.after_push(frames[0], pushed=False)  # refused: nothing moved
    assert not refused.analysis.changed and not refused.moved and not refused.verified
    assert session.model is None and session.pushes_made == 0
    first = session.after_push(frames[1])
    assert first.verified and first.learned
    missed = session.after_push(frames[1])  # pushed again, missed: nothing moved
    assert not missed.moved and missed.verified and missed.mask.any()


@pytest.mark.slow
def test_without_a_target_the_first_push_chooses_and_learning_can_be_off() -> None:
    before, after = ps.push_pair()
    session = PushSession(before, None, PushTrackingConfig(pixel_stride=1, learn=False))
    assert session.target is None and session.target_points is None
    assert not session.target_mask.any()
    step = session.after_push(after)
    assert step.verified and not step.learned and session.model is None
    ratio, _ = ps.ratio_fp(step.mask, after.labels, 1)
    assert ratio > 0.85


@pytest.mark.slow
def test_a_target_no_hypothesis_stands_for_and_frames_that_do_not_fit() -> None:
    before, after = ps.push_pair()
    nowhere = np.zeros(before.shape, bool)
    nowhere[:3, :3] = True  # table only
    session = PushSession(before, nowhere, FULL)
    assert session.target is None and session.target_points is None
    with pytest.raises(InputError, match="does not fit"):
        PushSession(before, nowhere[:10], FULL)
    with pytest.raises(InputError, match="not the size"):
        session.after_push(subsample(after, 2))
    with pytest.raises(InputError, match="pixel_stride"):
        PushTrackingConfig(pixel_stride=0)


def test_subsampling_keeps_every_kept_pixel_in_place_and_masks_go_back_to_the_full_grid() -> None:
    f = ps.scene()
    h = subsample(f, 2)
    assert h.shape == (f.shape[0] // 2, f.shape[1] // 2) and subsample(f, 1) is f
    full, half = organise(f), organise(h)
    rows, cols = np.mgrid[0 : f.shape[0] : 2, 0 : f.shape[1] : 2]
    flat = (rows * f.shape[1] + cols).reshape(-1)
    ok = half.valid & full.valid[flat]
    np.testing.assert_allclose(half.points_world[ok], full.points_world[flat][ok], atol=1e-9)
    mask = ps.lab(f) == 1
    small = subsample_mask(mask, 2)
    np.testing.assert_array_equal(small, ps.lab(h) == 1)
    back = upsample_mask(small, 2, f.shape)
    assert back.shape == f.shape
    np.testing.assert_array_equal(back[::2, ::2], small)
    odd = upsample_mask(np.ones((3, 4), bool), 2, (5, 7))
    assert odd.shape == (5, 7) and odd.all()
