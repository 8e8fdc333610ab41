"""``interseg ask`` on a real frame, scripted through stdin (skips without the data)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import cv2
import pytest

from behaviours.cli import main
from dialog.console import CONSOLE


def _console_lines(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The lines written through the terminal's one writer from now on."""
    lines: list[str] = []
    write = CONSOLE.line

    def line(out: object, text: str) -> None:
        lines.append(text)
        write(out, text)  # type: ignore[arg-type]

    monkeypatch.setattr(CONSOLE, "line", line)
    return lines


@pytest.mark.slow
def test_ask_scripted_session(
    data_root: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    frame = data_root / "mosd-learn" / "learn20.pcd"
    if not frame.exists():
        pytest.skip(f"{frame} not found")
    script = "uh, no, there are three objects\nyes\nyes\nyes\nyes\nyes\n"
    monkeypatch.setattr("sys.stdin", io.StringIO(script))
    log = tmp_path / "ask.jsonl"
    code = main(["ask", str(frame), "--out", str(tmp_path / "out"), "--log", str(log)])
    assert code == 0
    out = capsys.readouterr().out
    robot = [line for line in out.splitlines() if line.startswith("robot: ")]
    assert robot[0].startswith("robot: I think there ")
    entries = [json.loads(line) for line in log.read_text().splitlines()]
    assert {"t", "speaker", "text", "act", "args"} <= set(entries[0])
    user = [e for e in entries if e["speaker"] == "user"]
    assert user[0]["act"] == "AssertScene" and user[0]["args"] == {"nobjects": 3}
    assert user[0]["text"] == "uh, no, there are three objects"
    labels = cv2.imread(str(tmp_path / "out" / "labels.png"), cv2.IMREAD_UNCHANGED)
    assert labels is not None and labels.shape == (480, 640)
    info = json.loads((tmp_path / "out" / "segments.json").read_text())
    assert info["dialog"]["confirmed"] is True
    assert (tmp_path / "out" / "overlay.png").exists()


@pytest.mark.slow
def test_ask_echoes_piped_answers_and_a_give_up_is_not_a_confirmation(
    data_root: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    frame = data_root / "mosd-learn" / "learn20.pcd"
    if not frame.exists():
        pytest.skip(f"{frame} not found")
    script = "blah\nqwerty uiop\nzzz\n"
    monkeypatch.setattr("sys.stdin", io.StringIO(script))
    through_console = _console_lines(monkeypatch)
    assert main(["ask", str(frame), "--out", str(tmp_path / "out")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == through_console  # every line, the robot's and the echoed answers
    assert [ln for ln in lines if ln.startswith("user: ")] == [
        "user: blah",
        "user: qwerty uiop",
        "user: zzz",
    ]
    robot = [ln for ln in lines if ln.startswith("robot: ")]
    assert robot[-1] == "robot: Sorry, I will leave it as it is."
    assert not any("thank" in ln.lower() for ln in robot)
    info = json.loads((tmp_path / "out" / "segments.json").read_text())
    assert info["dialog"]["confirmed"] is False and info["dialog"]["ended"] == "gave_up"
    said = info["dialog"]["transcript"]
    # the robot's words, and each answer not understood with the person's words
    assert [e["text"] for e in said if e["speaker"] == "robot"] == [ln[7:] for ln in robot]
    assert [(e["text"], e["act"]) for e in said if e["speaker"] == "user"] == [
        ("blah", "NotUnderstood"),
        ("qwerty uiop", "NotUnderstood"),
        ("zzz", "NotUnderstood"),
    ]


def test_ask_is_registered() -> None:
    from behaviours.cli import build_parser

    args = build_parser().parse_args(["ask", "x.pcd", "--voice", "--log", "l.jsonl"])
    assert args.voice and str(args.log) == "l.jsonl"


@pytest.mark.slow
def test_ask_on_an_empty_table_says_so_and_writes_empty_results(
    data_root: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    frame = data_root / "ocid-easy" / "rgb" / "result_2018-08-24-13-22-52.png"  # empty table
    if not frame.exists():
        pytest.skip(f"{frame} not found")
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    through_console = _console_lines(monkeypatch)
    out = tmp_path / "out"
    argv = ["ask", str(frame), "--intrinsics", "615,615,320,240", "--out", str(out)]
    assert main(argv) == 0
    assert "robot: I do not see any object on the table." in capsys.readouterr().out
    assert through_console[0] == "robot: I do not see any object on the table."
    info = json.loads((out / "segments.json").read_text())
    assert info["n_segments"] == 0 and info["dialog"]["ended"] == "empty table"
    assert [e["text"] for e in info["dialog"]["transcript"]] == [
        "I do not see any object on the table."
    ]
    labels = cv2.imread(str(out / "labels.png"), cv2.IMREAD_UNCHANGED)
    assert labels is not None and not labels.any()
