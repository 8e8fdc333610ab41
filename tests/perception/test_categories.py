"""Scene categories and named splits of the labelled data."""

from __future__ import annotations

import pytest

from perception.categories import group_of, scene_category, split_name


def test_mosd_learn_numbers_map_to_their_categories() -> None:
    names = {
        k: scene_category(f"/d/mosd-learn/learn{k}.pcd") for k in (0, 16, 17, 24, 25, 32, 33, 44)
    }
    assert names == {
        0: "boxes",
        16: "boxes",
        17: "stacked",
        24: "stacked",
        25: "occluded",
        32: "occluded",
        33: "cylinders",
        44: "cylinders",
    }


def test_complex_scenes_are_cluttered_and_other_frames_take_their_split() -> None:
    assert scene_category("/d/mosd-complex/complex57.pcd") == "cluttered"
    assert scene_category("/d/ocid-easy/rgb/result_2018-08-20.png") == "ocid-easy"
    assert scene_category("/d/mosd-learn/learn99.pcd") == "mosd-learn"  # not a known number
    assert split_name("/d/mosd-learn/learn3.pcd") == "mosd-learn"
    assert group_of("/d/mosd-learn/learn3.pcd", "split") == "mosd-learn"
    assert group_of("/d/mosd-learn/learn3.pcd", "category") == "boxes"
    with pytest.raises(ValueError, match="category or split"):
        group_of("x.pcd", "colour")
