"""Saliency and fixations with inhibition of return."""

from __future__ import annotations

import numpy as np
import pytest
import seg_scenes as sc

from perception.attention import (
    AttentionConfig,
    connected_parts,
    fixate,
    rgb_to_lab,
    saliency_map,
)
from perception.cloud import frame_to_cloud


def test_saliency_peaks_on_a_coloured_patch() -> None:
    img = np.full((240, 320, 3), 120, np.uint8)
    img[100:140, 200:240] = (255, 0, 0)
    sal = saliency_map(img)
    assert sal.shape == (240, 320)
    assert sal.dtype == np.float32
    assert sal.min() >= 0
    assert sal[120, 220] > 5 * sal[30, 30]


def test_saliency_of_a_flat_image_is_zero() -> None:
    sal = saliency_map(np.full((48, 64, 3), 77, np.uint8), AttentionConfig(downscale=1))
    np.testing.assert_allclose(sal, 0.0, atol=1e-5)


def test_connected_parts_separates_apart_clusters() -> None:
    a = np.random.default_rng(0).uniform(0, 0.05, (200, 3))
    comp = connected_parts(np.concatenate([a, a + np.array([0.2, 0, 0])]), 0.015)
    assert comp[:200].max() == comp[:200].min()
    assert comp[200] != comp[0]


@pytest.mark.slow
def test_fixations_one_per_separate_object_and_none_on_empty() -> None:
    frame = sc.two_apart_boxes()
    cloud = frame_to_cloud(frame)
    fx = fixate(cloud, frame.rgb)
    assert cloud.gt_labels is not None
    assert set(cloud.gt_labels[fx.seeds]) == {2, 3}
    assert len(fx.seeds) == len(set(fx.seeds.tolist()))
    empty = frame_to_cloud(sc.empty_table())
    assert len(fixate(empty, frame.rgb).seeds) == 0


@pytest.mark.slow
def test_touching_boxes_of_different_colour_get_a_seed_each() -> None:
    frame = sc.two_touching_boxes()
    cloud = frame_to_cloud(frame)
    fx = fixate(cloud, frame.rgb)
    assert cloud.gt_labels is not None
    assert set(cloud.gt_labels[fx.seeds]) == {2, 3}


def test_lab_of_white_and_black() -> None:
    lab = rgb_to_lab(np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]))
    np.testing.assert_allclose(lab[:, 0], [100.0, 0.0], atol=0.5)


def test_a_box_on_a_box_gets_a_seed_each_from_their_convex_parts() -> None:
    frame = sc.stacked_boxes()
    cloud = frame_to_cloud(frame)
    assert len(np.unique(connected_parts(cloud.points_world, 0.01))) == 1
    assert cloud.gt_labels is not None
    fx = fixate(cloud, frame.rgb, AttentionConfig(novelty=1e9))  # no colour seeds
    assert sorted(cloud.gt_labels[fx.seeds].tolist()) == [2, 3]
    one = fixate(cloud, frame.rgb, AttentionConfig(novelty=1e9, use_convexity=False))
    assert len(one.seeds) == 1
