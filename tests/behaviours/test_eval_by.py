"""``interseg eval DATA --by category|split``: per-group figures in the table and the JSON."""

from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from behaviours.cli import main
from hw.pcd import write_pcd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "perception"))
import seg_scenes as sc


def write_mosd(path: Path, frame: sc.RgbdFrame) -> None:
    """The frame as an organized mOSD PCD: camera-frame points, labels 1 = table, 10·k objects."""
    h, w = frame.depth.shape
    v, u = np.mgrid[0:h, 0:w]
    z = frame.depth.ravel().astype(np.float64)
    z = np.where(z > 0, z, np.nan)
    K = frame.K
    rgb = frame.rgb.reshape(-1, 3).astype(np.uint32)
    raw = frame.labels.ravel() if frame.labels is not None else np.zeros(h * w, np.int32)
    label = np.where(raw >= 2, raw * 10, raw).astype(np.uint32)
    write_pcd(
        path,
        {
            "label": label,
            "x": ((u.ravel() - K[0, 2]) * z / K[0, 0]).astype(np.float32),
            "y": ((v.ravel() - K[1, 2]) * z / K[1, 1]).astype(np.float32),
            "z": z.astype(np.float32),
            "rgba": (0xFF000000 | rgb[:, 0] << 16 | rgb[:, 1] << 8 | rgb[:, 2]).astype(np.uint32),
        },
        width=w,
        height=h,
    )


@pytest.mark.slow
def test_eval_by_category_reports_each_category(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    data = tmp_path / "mosd-learn"
    data.mkdir()
    write_mosd(data / "learn3.pcd", sc.two_apart_boxes())
    write_mosd(data / "learn20.pcd", sc.stacked_boxes())
    out = tmp_path / "r.json"
    code = main(["eval", str(data), "--interact", "none", "--by", "category", "--json", str(out)])
    printed = capsys.readouterr().out
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["by"] == "category"
    assert list(doc["groups"]) == ["boxes", "stacked"]
    for name, scene in zip(["boxes", "stacked"], doc["scenes"], strict=True):
        assert scene["group"] == name
        group = doc["groups"][name]
        assert group["n_scenes"] == 1
        assert group["before"]["overlap_f"] == pytest.approx(scene["before"]["overlap_f"])
    assert "by category" in printed and "stacked" in printed
    code = main(["eval", str(data), "--interact", "none", "--by", "split", "--json", str(out)])
    assert code == 0
    assert list(json.loads(out.read_text())["groups"]) == ["mosd-learn"]


@pytest.mark.slow
def test_eval_traces_each_question_and_scores_the_ceiling(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Each answered question's F before and after it chain from the scene's F before
    questions to its F after them, and no answer scores above the cloud's ceiling."""
    data = tmp_path / "mosd-learn"
    data.mkdir()
    write_mosd(data / "learn20.pcd", sc.stacked_boxes())
    out = tmp_path / "r.json"
    assert main(["eval", str(data), "--interact", "oracle", "--json", str(out)]) == 0
    assert "ceiling" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    scene = doc["scenes"][0]
    steps = scene["steps"]
    assert len(steps) == scene["questions"] >= 1
    assert steps[0]["question"]["kind"] == "CheckScene" and steps[0]["answer"] is not None
    assert steps[0]["f"][0] == pytest.approx(scene["before"]["overlap_f"], abs=1e-4)
    assert steps[-1]["f"][1] == pytest.approx(scene["after"]["overlap_f"], abs=1e-4)
    for a, b in itertools.pairwise(steps):
        assert a["f"][1] == b["f"][0]
    assert scene["ceiling"]["overlap_f"] >= scene["after"]["overlap_f"] - 1e-9
    assert doc["gain_per_question"][0]["scenes"] == 1
