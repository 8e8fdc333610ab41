"""``interseg eval``: ground-truth objects whose pixels never reach the cloud are flagged."""

from __future__ import annotations

import numpy as np
import pytest

from behaviours.commands.eval import objects_out_of_cloud
from bus.errors import InputError


def _images() -> tuple[np.ndarray, np.ndarray]:
    gt = np.zeros((10, 10), np.int32)
    gt[0:4, 0:4] = 1  # 16 pixels, all in the cloud
    gt[5:10, 0:10] = 2  # 50 pixels, 40 never in the cloud (a room labelled as an object)
    gt[0:2, 6:10] = 3  # 8 pixels, 3 lost
    reached = np.zeros_like(gt)
    reached[0:4, 0:4] = 1
    reached[5, 0:10] = 2
    reached[0:2, 6:10] = 3
    reached[0, 6:9] = 0
    return gt, reached


def test_an_object_mostly_out_of_the_cloud_is_flagged_with_its_share() -> None:
    gt, reached = _images()
    assert objects_out_of_cloud(gt, reached) == [{"object": 2, "pixels": 50, "out_of_cloud": 0.8}]


def test_the_share_bound_decides_which_objects_are_flagged() -> None:
    gt, reached = _images()
    assert [o["object"] for o in objects_out_of_cloud(gt, reached, share=0.3)] == [2, 3]
    assert objects_out_of_cloud(gt, reached, share=0.9) == []


def test_a_point_given_another_object_counts_as_not_reaching_it() -> None:
    gt, reached = _images()
    reached[0:4, 0:4] = 3
    assert [o["object"] for o in objects_out_of_cloud(gt, reached)] == [1, 2]


def test_images_of_different_shapes_are_an_input_error() -> None:
    with pytest.raises(InputError, match="differ in shape"):
        objects_out_of_cloud(np.zeros((4, 4), np.int32), np.zeros((4, 5), np.int32))
