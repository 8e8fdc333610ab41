"""Table I replayed offline: the dumped frames' loader and the eval's scoring of a match."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from behaviours.commands.eval_push import recognised, save_frame, table_one
from behaviours.commands.eval_push.replay import load_table_one, replay_recognition
from perception.push.cloud import organise
from perception.push.descriptor import DescriptorConfig, Recognition, learn
from perception.push.synthetic import SyntheticBox
from perception.push.tracker import TrackerConfig

from . import push_scenes as ps


def test_table_one_frames_load_with_the_labels_that_count(tmp_path: Path) -> None:
    frame = ps.scene()
    stem = "000_s_obj1"
    save_frame(tmp_path / f"{stem}_similar_view.npz", frame, -1, np.eye(4), copies=[1, 3])
    save_frame(tmp_path / f"{stem}_false_positive.npz", frame, -1, np.eye(4), copies=[])
    # a view the eval left an occluder out of saves the object's label in it
    save_frame(tmp_path / f"{stem}_different_view.npz", frame, -1, np.eye(4), copies=[1], label=1)
    got = load_table_one(tmp_path, stem, 2)
    assert set(got) == {"similar_view", "different_view", "false_positive"}  # absent: left out
    assert got["similar_view"][1] == {1, 3}
    assert got["false_positive"][1] is None  # anything found there counts
    assert got["similar_view"][2] == 2  # no label saved: the trial's
    assert got["different_view"][2] == 1
    np.testing.assert_array_equal(got["similar_view"][0].labels, ps.lab(frame))
    # a frame of an older dump, without the labels that count, is refused
    save_frame(tmp_path / f"{stem}_occluded.npz", frame, -1, np.eye(4))
    with pytest.raises(ValueError, match="copies"):
        load_table_one(tmp_path, stem, 2)


@pytest.mark.slow
def test_recognition_counts_only_on_the_labels_given_and_reports_where_it_landed() -> None:
    red = ps.RED
    frame = ps.scene([red, ps.BLUE, ps.GREEN])
    model = learn(organise(frame), ps.lab(frame) == 1)
    moved = ps.scene([red.moved(0.04, -0.05, 0.2), ps.BLUE, ps.GREEN])
    detail: dict[str, object] = {}
    assert recognised(model, moved, {1}, detail=detail)
    assert detail["landed"] == 1
    assert not recognised(model, moved, {2, 3}, detail=detail)
    assert detail["landed"] == 1
    absent = ps.scene([ps.BLUE, ps.GREEN])
    assert not recognised(model, absent, None, detail=detail)
    assert detail["landed"] is None


@pytest.mark.slow
def test_a_match_on_an_object_mostly_hidden_is_scored_on_the_points_in_sight(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    tall = SyntheticBox((0.0, 0.04), (0.06, 0.06, 0.12), 0.0, (200, 40, 40))
    model = learn(organise(ps.scene([tall])), ps.lab(ps.scene([tall])) == 1)
    # a grey box in front hides most of it
    grey = SyntheticBox((0.0, -0.02), (0.10, 0.04, 0.12), 0.0, (128, 128, 128))
    test = ps.scene([tall, grey])
    cloud = organise(test)
    # the match at the true pose: most learned points, moved there, project onto the grey box
    idx, inside = cloud.project(model.points_world)
    assert np.mean(ps.lab(test).reshape(-1)[idx[inside]] == 1) < 0.5
    found = Recognition(True, 1.0, 0.002, np.eye(4), (0, 0, 1, 1))
    monkeypatch.setattr(table_one, "recognise", lambda *args, **kwargs: found)
    detail: dict[str, object] = {}
    assert recognised(model, test, {1}, detail=detail) and detail["landed"] == 1
    # a match off the object is still refused: there the points in sight lie on the grey box
    off = Recognition(True, 1.0, 0.002, ps.gt_motion(tall, 0.0, -0.06, 0.0), (0, 0, 1, 1))
    monkeypatch.setattr(table_one, "recognise", lambda *args, **kwargs: off)
    assert not recognised(model, test, {1}, detail=detail)


def test_a_trial_refused_as_out_of_reach_is_left_out_of_the_replayed_table_one(
    tmp_path: Path,
) -> None:
    frame = ps.scene()
    save_frame(tmp_path / "000_s_obj1_push0.npz", frame, 1, np.eye(4))
    refused = {"status": "refused: out of reach", "out_of_reach": True}
    run = {"details": {"objects": [{"per_push": [refused, refused, refused]}]}}
    res, skipped, pairs = replay_recognition(
        tmp_path, TrackerConfig(), DescriptorConfig(), False, run
    )
    assert all(not v for v in res.values()) and skipped == 0 and not pairs
    # refused for another reason: pushed by nobody, so no model, and a miss where in view
    other = {"status": "refused: the hand would meet a neighbour", "out_of_reach": False}
    run["details"]["objects"][0]["per_push"] = [other, other, other]
    res, _, pairs = replay_recognition(tmp_path, TrackerConfig(), DescriptorConfig(), False, run)
    assert res["similar_view"] == [False] and res["false_positive"] == []
    assert {c for _, c, _, _ in pairs} >= {"similar_view", "different_view", "occluded"}
