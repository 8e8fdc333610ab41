"""CLI smoke tests: `interseg tree` without services, `interseg explore` on a tiny twin scene."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from behaviours.cli import main

HERE = Path(__file__).parent


def test_tree_ascii_and_dot_need_no_services(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["tree"]) == 0
    out = capsys.readouterr().out
    assert "Push or give up" in out and "While no unexpected wrench" in out
    assert main(["tree", "--format", "dot"]) == 0
    assert capsys.readouterr().out.startswith("digraph")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("dot") is None, reason="graphviz is not installed")
def test_tree_png(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "tree.png"
    assert main(["tree", "--format", "png", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.sim
@pytest.mark.slow
def test_explore_on_a_tiny_scene_writes_the_report(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    report = tmp_path / "report"
    code = main(
        [
            "explore",
            "--scene",
            str(HERE / "tiny_scene.yaml"),
            "--pushes",
            "1",
            "--seconds",
            "40",
            "--report",
            str(report),
            "--quiet",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    metrics = json.loads((report / "metrics.json").read_text())
    assert {"objects", "segmented", "overlap_f", "pushes", "questions", "seconds"} <= set(metrics)
    assert metrics["objects"] == 2 and metrics["pushes"] <= 1 and metrics["questions"] == 0
    assert "verdict:" in out and "report:" in out
    page = (report / "report.html").read_text()
    assert "Segmentation after each step" in page and "images/step_" in page
    assert (report / "run.jsonl").is_file()


@pytest.mark.sim
@pytest.mark.slow
def test_session_scripted_from_stdin(tmp_path, capsys, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import io
    import sys

    monkeypatch.setattr(sys, "stdin", io.StringIO("flibber jabber\nyes\n"))
    report = tmp_path / "session"
    cfg = tmp_path / "ask_always.yaml"
    cfg.write_text("policy: {confident_below: 0.0, ask_above: 0.0}\n")
    code = main(
        [
            "session",
            "--scene",
            str(HERE / "tiny_scene.yaml"),
            "--config",
            str(cfg),
            "--report",
            str(report),
            "--seconds",
            "60",
            "--quiet",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "robot: " in out and "user: yes" in out
    metrics = json.loads((report / "metrics.json").read_text())
    assert metrics["questions"] >= 1
    assert "the person confirmed the scene" in (report / "run.jsonl").read_text()
    page = (report / "report.html").read_text()
    assert "<b>user:</b> yes" in page
    # the robot's words and the turn it did not understand, with the person's words
    assert "<b>user:</b> flibber jabber <i>NotUnderstood" in page
    assert "<b>robot:</b> Sorry, I did not understand" in page
    run = (report / "run.jsonl").read_text()
    assert "flibber jabber" in run and "NotUnderstood" in run
