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
from py_trees.common import Status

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
    real_push = world.push

    def push(req):  # type: ignore[no-untyped-def]
        time.sleep(0.1)  # a push takes ticks (an instant one could end within its first tick)
        return real_push(req)

    world.push = push  # type: ignore[method-assign]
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
    assert "CPU (s)" in timing
    # the plots, drawn beside the report
    for name in ("confident_over_time.png", "wrench.png", "fig6.png"):
        assert f"images/{name}" in page
        assert (tmp_path / "images" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the segments followed across the steps: one row per segment, one column per step
    assert "Each row is one segment through the run" in page
    # the pushes: one outcome column (the status, and its reason only when that says more)
    pushes = page.split("<h2>Pushes</h2>", 1)[1].split("</table>", 1)[0]
    heads = re.findall(r"<th>([^<]*)</th>", pushes)
    assert heads[:2] == ["target", "outcome"] and "why" not in heads and "status" not in heads
    assert "<td>pushed</td>" in pushes and "pushed — pushed" not in pushes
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
    assert "status when the run finished: every segment is confident" in svg
    assert "The tree when the run finished: every segment is confident</h2>" in page
    # the legend: kinds as outlines (no fill of theirs), status as fills
    from behaviours.tree_drawing import DOT_STYLE

    for _, colour in DOT_STYLE.values():
        assert f'fill="{colour}"' not in svg.split("legend", 1)[-1]


@pytest.mark.slow
def test_a_run_interrupted_says_it_ended_early_and_draws_the_tree_as_it_stood(
    sessions, tmp_path, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    """Ctrl-C resets the tree (every node INVALID) before the report: the report still draws
    each node as it stood at the last tick, and says the run ended early, not "final"."""
    import behaviours.tree_run as tree_run

    py_trees.blackboard.Blackboard.clear()
    a, b = sessions
    cfg = AppConfig(budget=BudgetConfig(max_seconds=30.0), tick_period_s=0.005)
    calls = {"n": 0}
    real_sleep = time.sleep

    def sleepy(s: float) -> None:
        calls["n"] += 1
        if calls["n"] == 40:
            raise KeyboardInterrupt
        real_sleep(s)

    with serve_world(a, FakeWorld(segment_delay_s=2.0)):
        monkeypatch.setattr(tree_run.time, "sleep", sleepy)
        result = run_tree(b, cfg, tmp_path)
        monkeypatch.setattr(tree_run.time, "sleep", real_sleep)
    py_trees.blackboard.Blackboard.clear()
    assert result.interrupted
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "<b>How the run ended:</b> ended early: interrupted (Ctrl-C)" in page
    assert "The tree when the run ended early: interrupted" in page
    assert "final status" not in page
    # stopped before its first segmentation, with no force sensor: said, not drawn empty
    assert "No segmentation in this run" in page and "No wrench reading in this run" in page
    assert "<td>not measured</td>" in page and "<td>None</td>" not in page
    text = page.split("as text</summary><pre>", 1)[1].split("</pre>", 1)[0]
    assert "Start the clock [succeeded]" in text and "Segment [running]" in text, text
    if shutil.which("dot") is None:
        pytest.skip("graphviz is not installed: no tree drawing")
    svg = (tmp_path / "tree.svg").read_text(encoding="utf-8")
    assert "status at the last tick before the run ended early: interrupted" in svg
    fills = {
        name: fill
        for fill, name in re.findall(
            r'<g id="node\d+" class="node">.*?fill="([^"]+)".*?<text[^>]*>([^<]+)</text>', svg, re.S
        )
    }
    assert fills["Start the clock"] == "#82e0aa", fills  # what had succeeded is drawn so


def test_how_a_run_ended_reads_early_for_a_stop_a_failure_ctrl_c_or_no_time() -> None:
    from behaviours.report import ended_early, how_it_ended

    for verdict in (
        "stopped: unexpected wrench: |F| = 55.0 N > 40 N",
        "failed: the perception node left the bus",
        "interrupted (Ctrl-C): every arm stopped",
        "out of time (900 s)",
        "",
    ):
        assert ended_early(verdict) and how_it_ended(verdict).startswith("ended early"), verdict
    for verdict in (
        "every segment is confident",
        "nothing left to try",
        "budget spent: 4 pushes, 0 questions",
        "nothing on the table",
    ):
        assert how_it_ended(verdict) == f"finished: {verdict}"


def test_the_text_tree_names_each_status_and_a_no_is_an_answer() -> None:
    from behaviours.tree_drawing import status_text

    ready = py_trees.behaviours.Failure(name="Ready?")
    root = py_trees.composites.Selector(
        "Either", memory=False, children=[ready, py_trees.behaviours.Success(name="Do it")]
    )
    text = status_text(root, {0: Status.SUCCESS, 1: Status.FAILURE, 2: Status.SUCCESS})
    assert text.splitlines() == [
        "{o} Either [succeeded]",
        "    --> Ready? [answered no]",
        "    --> Do it [succeeded]",
    ]
    assert status_text(root, {}).splitlines()[0] == "{o} Either [not run]"


def test_describe_run_names_the_command_and_leaves_push_defaults_unbuilt() -> None:
    info = describe_run(AppConfig(), None, None, ["explore", "--pushes", "2"])
    assert info["command"] == "interseg explore --pushes 2"
    assert "not known" in info["scene"]
    assert info["config"]["perception"] == {"segment": "defaults", "tracking": "defaults"}
    manipulation = info["config"]["manipulation"]
    assert manipulation["planner"] == "defaults" and manipulation["retry"] == "defaults"


def test_fig6_point_measures_each_objects_matched_segment() -> None:
    from behaviours.run_metrics import fig6_point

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


def test_a_confirmed_scene_and_a_replay_are_said_so() -> None:
    from behaviours.report import worded_verdict

    yes = [{"speaker": "robot", "act": "CheckScene"}, {"speaker": "user", "act": "ConfirmScene"}]
    no = [*yes, {"speaker": "robot", "act": "CheckScene"}, {"speaker": "user", "act": "Neg"}]
    said = "every segment is confident"
    assert worded_verdict(said, yes) == f"the person confirmed the scene ({said})"
    assert worded_verdict(said, no) == said and worded_verdict(said, []) == said
    assert worded_verdict("nothing left to try", yes) == "nothing left to try"
    info = describe_run(AppConfig(), argv=["session", "--replay", "f.pcd"], replay="f.pcd")
    assert info["seed"] == "none (replay of f.pcd)" and info["scene"] == "replay of f.pcd"
    assert describe_run(AppConfig(), "tiny", None, ["explore"])["seed"] == "none"
