"""The report of a run against the fake world: what the run was, its timing, plots, the
segments followed across steps, the tree coloured by status."""

from __future__ import annotations

import re
import shutil
import threading
import time

import numpy as np
import py_trees
import pytest
from bh_fakes import FakeWorld, publish_wrench, serve_world

from behaviours.config import AppConfig, BudgetConfig, PolicyConfig
from behaviours.report import describe_run
from behaviours.wiring import run_tree


@pytest.mark.slow
def test_the_report_says_what_the_run_was_and_how_it_went(sessions, tmp_path) -> None:  # type: ignore[no-untyped-def]
    py_trees.blackboard.Blackboard.clear()
    a, b = sessions
    cfg = AppConfig(
        budget=BudgetConfig(max_seconds=30.0, max_pushes=2),
        policy=PolicyConfig(ranker_alone="always"),
        tick_period_s=0.005,
    )
    info = describe_run(cfg, "tiny", 7, ["explore", "--scene", "tiny scene.yaml"])
    world = FakeWorld(p_wrong=[[0.9, 0.2], [0.9, 0.2]])
    stop = threading.Event()
    with serve_world(a, world) as nodes:

        def wrist() -> None:  # the force sensor publishes all along
            while not stop.is_set():
                publish_wrench(nodes["ft"], 3.0 + float(np.sin(time.monotonic())))
                time.sleep(0.02)

        t = threading.Thread(target=wrist, daemon=True)
        t.start()
        try:
            run_tree(b, cfg, tmp_path, run_info=info)
        finally:
            stop.set()
            t.join()
    py_trees.blackboard.Blackboard.clear()
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    # the scene, seed, command, version, date and the configuration
    assert "interseg explore --scene &#x27;tiny scene.yaml&#x27;" in page
    assert "<td>tiny</td>" in page and "<td>7</td>" in page
    assert re.search(r"<td>\d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC</td>", page)
    assert "0.1.0" in page and "configuration</summary>" in page and "max_pushes" in page
    # per-step timing: the push leaf ran over ticks
    timing = page.split("Time per step", 1)[1].split("</table>", 1)[0]
    assert "<td>Push</td>" in timing and "<td>Segment</td>" in timing
    # the plots, drawn beside the report
    for name in ("confident_over_time.png", "wrench.png", "fig6.png"):
        assert f"images/{name}" in page
        assert (tmp_path / "images" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the segments followed across the steps: one row per segment, one column per step
    assert "Each row is one segment through the run" in page
    # the raw frame beside the result
    assert "images/final_raw.png" in page and (tmp_path / "images" / "final_raw.png").is_file()
    if shutil.which("dot") is None:
        pytest.skip("graphviz is not installed: no tree drawing")
    svg = (tmp_path / "tree.svg").read_text(encoding="utf-8")
    assert "#82e0aa" in svg  # nodes that succeeded are filled green
    assert 'class="tree"' in page  # at its own size, scrolled, not shrunk to the page
    # drawn after the run ended: the root and the report step finished, titled so
    fills = {
        name: fill
        for fill, name in re.findall(
            r'<g id="node\d+" class="node">.*?fill="([^"]+)".*?<text[^>]*>([^<]+)</text>', svg, re.S
        )
    }
    assert fills["interseg"] == fills["Write the report"] == "#82e0aa", fills
    assert "final status" in svg
    # the legend: kinds as outlines (no fill of theirs), status as fills
    from behaviours.tree_drawing import DOT_STYLE

    for _, colour in DOT_STYLE.values():
        assert f'fill="{colour}"' not in svg.split("legend", 1)[-1]


def test_describe_run_names_the_command_and_leaves_push_defaults_unbuilt() -> None:
    info = describe_run(AppConfig(), None, None, ["explore", "--pushes", "2"])
    assert info["command"] == "interseg explore --pushes 2"
    assert "not known" in info["scene"]
    assert info["config"]["perception"] == {"segment": "defaults", "tracking": "defaults"}
    manipulation = info["config"]["manipulation"]
    assert manipulation["planner"] == "defaults" and manipulation["retry"] == "defaults"


def test_fig6_point_measures_each_objects_matched_segment() -> None:
    from behaviours.report import fig6_point

    gt = np.zeros((10, 20), np.int32)
    gt[:, :10] = 1  # 100 pixels
    gt[:, 10:] = 2  # 100 pixels
    pred = np.zeros_like(gt)
    pred[:, :8] = 5  # 80 of object 1, nothing else
    pred[:, 8:] = 6  # 20 of object 1 and all 100 of object 2
    got = fig6_point(pred, gt)
    # object 1 → segment 5: ratio 0.8, no false positives; object 2 → segment 6: ratio 1.0,
    # 20 of its 120 pixels are not on the object
    assert got["n"] == 2
    assert got["segmentation_ratio"] == pytest.approx((0.8 + 1.0) / 2)
    assert got["false_positive_rate"] == pytest.approx((0.0 + 20 / 120) / 2, abs=1e-4)
    none = fig6_point(np.zeros_like(gt), gt)
    assert none == {"segmentation_ratio": 0.0, "false_positive_rate": None, "n": 2}
