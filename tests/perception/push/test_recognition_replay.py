"""Table I replayed offline: the dumped frames' loader and the eval's scoring of a match."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from behaviours.commands.eval_push import _recognised, _save_frame
from bench.bench_push_offline import load_table_one
from perception.push.cloud import organise
from perception.push.descriptor import learn

from . import push_scenes as ps


def test_table_one_frames_load_with_the_labels_that_count(tmp_path: Path) -> None:
    frame = ps.scene()
    stem = "000_s_obj1"
    _save_frame(tmp_path / f"{stem}_similar_view.npz", frame, -1, np.eye(4), copies=[1, 3])
    _save_frame(tmp_path / f"{stem}_false_positive.npz", frame, -1, np.eye(4), copies=[])
    got = load_table_one(tmp_path, stem)
    assert set(got) == {"similar_view", "false_positive"}  # absent conditions left out
    assert got["similar_view"][1] == {1, 3}
    assert got["false_positive"][1] is None  # anything found there counts
    np.testing.assert_array_equal(got["similar_view"][0].labels, ps.lab(frame))
    # a frame of an older dump, without the labels that count, is refused
    _save_frame(tmp_path / f"{stem}_occluded.npz", frame, -1, np.eye(4))
    with pytest.raises(ValueError, match="copies"):
        load_table_one(tmp_path, stem)


def test_recognition_counts_only_on_the_labels_given_and_reports_where_it_landed() -> None:
    red = ps.RED
    frame = ps.scene([red, ps.BLUE, ps.GREEN])
    model = learn(organise(frame), ps.lab(frame) == 1)
    moved = ps.scene([red.moved(0.04, -0.05, 0.2), ps.BLUE, ps.GREEN])
    detail: dict[str, object] = {}
    assert _recognised(model, moved, {1}, detail=detail)
    assert detail["landed"] == 1
    assert not _recognised(model, moved, {2, 3}, detail=detail)
    assert detail["landed"] == 1
    absent = ps.scene([ps.BLUE, ps.GREEN])
    assert not _recognised(model, absent, None, detail=detail)
    assert detail["landed"] is None
