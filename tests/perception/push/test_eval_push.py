"""The eval-push command: its metrics and plot, and a short run in the twin."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from behaviours.commands.eval_push import halve, plot_fig6, ratio_fp, relocalisation_ok
from perception.push.cloud import organise
from perception.push.hypotheses import hypothesis_from_pixels

from . import push_scenes as ps


def test_ratio_and_false_positive_rate() -> None:
    labels = np.zeros((4, 4), dtype=np.int32)
    labels[:2, :2] = 5
    seg = np.zeros((4, 4), dtype=bool)
    seg[0, :] = True  # 2 on the object, 2 off it
    assert ratio_fp(seg, labels, 5) == (0.5, 0.5)
    assert ratio_fp(np.zeros((4, 4), bool), labels, 5) == (0.0, 0.0)


def test_halving_keeps_points_in_place() -> None:
    f = ps.scene()
    h = halve(f)
    assert h.shape == (f.shape[0] // 2, f.shape[1] // 2)
    full, half = organise(f), organise(h)
    np.testing.assert_allclose(
        half.points_world.reshape(*h.shape, 3)[10, 20],
        full.points_world.reshape(*f.shape, 3)[20, 40],
        atol=1e-9,
    )


def _pushed_red_box() -> tuple[Any, Any, np.ndarray]:
    """The synthetic push of the red box: before frame, its hypothesis, its points after."""
    before, after = ps.push_pair(0.07, 0.03, 0.4)
    cb, ca = organise(before), organise(after)
    assert before.labels is not None and after.labels is not None
    pix = np.flatnonzero((before.labels.reshape(-1) == 1) & cb.valid)
    hyp = hypothesis_from_pixels(cb, pix, "test", 1)
    return before, hyp, ca.points_world[(after.labels.reshape(-1) == 1) & ca.valid]


def test_relocalisation_check_uses_where_the_points_land() -> None:
    before, hyp, on_obj = _pushed_red_box()
    assert relocalisation_ok(ps.gt_motion(ps.RED, 0.07, 0.03, 0.4), hyp, before.labels, on_obj, 1)
    assert not relocalisation_ok(np.eye(4), hyp, before.labels, on_obj, 1)
    assert relocalisation_ok(np.eye(4), hyp, before.labels, on_obj, 7) is None


def test_relocalisation_check_judges_only_points_still_in_view() -> None:
    before, hyp, on_obj = _pushed_red_box()
    seen = on_obj[on_obj[:, 0] < np.median(on_obj[:, 0])]  # half the object hidden after
    T_gt = ps.gt_motion(ps.RED, 0.07, 0.03, 0.4)
    assert not relocalisation_ok(T_gt, hyp, before.labels, seen, 1)  # hidden points count
    assert relocalisation_ok(T_gt, hyp, before.labels, seen, 1, T_true=T_gt)
    assert not relocalisation_ok(np.eye(4), hyp, before.labels, seen, 1, T_true=T_gt)
    off = T_gt.copy()
    off[:3, 3] += [0.02, 0.0, 0.0]
    assert not relocalisation_ok(off, hyp, before.labels, seen, 1, T_true=T_gt)


def test_fig6_plot_is_written(tmp_path: Path) -> None:
    rows = [
        {"push": 1, "segmentation_ratio": 0.7, "false_positive_rate": 0.02},
        {"push": 2, "segmentation_ratio": 0.9, "false_positive_rate": 0.04},
    ]
    out = tmp_path / "fig6.png"
    plot_fig6(rows, out)
    img = cv2.imread(str(out))
    assert img is not None and img.shape == (420, 640, 3)
    assert (img[:, :, 2] > 180).any()  # the red line


def _one_push(out: Path) -> list[str]:
    """eval-push arguments: one object of a random scene, one trial, one push."""
    return [
        "eval-push", "--random", "1", "--objects", "2", "--max-objects", "1",
        "--trials", "1", "--pushes", "1", "--no-open3d", "--no-recognition",
        "--json", str(out),
    ]  # fmt: skip


@pytest.mark.sim
@pytest.mark.slow
def test_eval_push_runs_in_the_twin(tmp_path: Path) -> None:
    from behaviours.cli import main

    out = tmp_path / "push.json"
    assert main(_one_push(out)) == 0
    res = json.loads(out.read_text())
    assert set(res) >= {
        "per_push", "relocalisation_success", "seconds_per_analysis", "recognition"
    }  # fmt: skip
    assert res["per_push"][0]["push"] == 1
    assert 0.0 <= res["per_push"][0]["segmentation_ratio"] <= 1.0
    assert set(res["recognition"]) == {
        "similar_view",
        "different_view",
        "occluded",
        "false_positive",
    }
    assert out.with_suffix(".png").is_file()


@pytest.mark.sim
@pytest.mark.slow
def test_eval_push_replays_exactly_in_lockstep(tmp_path: Path) -> None:
    """The default lockstep twin: two runs of the same trial give the same figures, however
    long the analysis took (a free-running twin lets objects settle for as long as that)."""
    from behaviours.cli import main

    def run(name: str) -> list[dict[str, object]]:
        out = tmp_path / f"{name}.json"
        assert main(_one_push(out)) == 0
        res = json.loads(out.read_text())
        assert res["details"]["twin"] == "lockstep"
        rows = [dict(r) for o in res["details"]["objects"] for r in o["per_push"]]
        for r in rows:
            r.pop("seconds", None)
        return rows

    first = run("a")
    assert first and first[0]["status"] == "pushed"
    assert run("b") == first
