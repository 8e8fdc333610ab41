"""Counts with their noun in the right number; a reason's prefix said once."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from bus.wording import collapse, counted, prefixed, said_once

ROOT = Path(__file__).resolve().parents[2]


def test_counts_read_as_words() -> None:
    assert [counted(1, "push"), counted(3, "push"), counted(0, "step")] == [
        "1 push",
        "3 pushes",
        "0 steps",
    ]
    assert counted(2, "reading") == "2 readings" and counted(1, "scene") == "1 scene"
    assert counted(2, "box") == "2 boxes" and counted(2, "ply", "plies") == "2 plies"


def test_a_prefix_is_said_once_however_many_layers_pass_the_reason_on() -> None:
    # the manipulation service's retry, then the tree's push step, then the tree's stop note
    layer = "stopped during push"
    for _ in range(3):
        layer = prefixed("stopped", layer)
    assert layer == "stopped during push"
    assert prefixed("stopped", "stopped: stopped: the arm") == "stopped: the arm"
    assert prefixed("failed", "push failed: no IK") == "failed: push failed: no IK"
    assert prefixed("stopped", "") == "stopped"
    assert prefixed("stopped", "unexpected wrench: |F| = 55.0 N") == (
        "stopped: unexpected wrench: |F| = 55.0 N"
    )
    inner = "push of segment 1 (red): stopped: stopped: stopped during push"
    assert prefixed("stopped", inner) == "stopped: push of segment 1 (red): stopped during push"
    assert collapse("a b: a b: x") == "a b: x"
    assert collapse("arm/home arm0: stopped") == "arm/home arm0: stopped"  # nothing repeated


#: a whole count put before a plural noun by hand ("{n} pushes", where n may be 1; a float
#: with a format, "{r:.2f} pushes per object", is not a count)
_HAND_PLURAL = re.compile(
    r"\{[^{}:]+\} (pushes|questions|objects|segments|scenes|ticks|rounds|frames|tries|points)\b"
)
#: the modules that speak to the user: the console, the verdicts, the report, the viewer, the
#: twin's replies (the ranker's commands print counts of hundreds of segments: left out)
_SAYING = sorted(
    p
    for p in [*(ROOT / "behaviours").rglob("*.py"), ROOT / "sim" / "node.py"]
    if "ranker" not in p.relative_to(ROOT).parts
)


def test_the_console_verdicts_and_report_count_through_counted() -> None:
    """No f-string of the modules that speak to the user puts a count before a plural noun by
    hand (which says "1 pushes"); they call :func:`counted`."""
    found = []
    for path in _SAYING:
        name = str(path.relative_to(ROOT))
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.JoinedStr):
                text = ast.unparse(node)
                if m := _HAND_PLURAL.search(text):
                    found.append(f"{name}:{node.lineno}: {m.group(0)}")
    assert not found, found


def test_reasons_that_differ_only_in_their_numbers_are_said_once_and_counted() -> None:
    """A refusal listed every candidate push's "beyond the arm's reach" verbatim, line after
    line; each kind is said once now, with how many more there were."""
    far = "arm0: ({}, 0.28, 0.79) beyond the arm's reach"
    reasons = [far.format(x) for x in (0.86, 0.86, 0.84, 0.85)]
    reasons += ["arm1: (0.86, 0.28, 0.79) beyond the arm's reach", "arm0: |force| 9.9 N > 8 N"]
    assert said_once(reasons, 3) == [
        "arm0: (0.86, 0.28, 0.79) beyond the arm's reach (and 3 more like it)",
        "arm1: (0.86, 0.28, 0.79) beyond the arm's reach",  # another arm: another reason
        "arm0: |force| 9.9 N > 8 N",
    ]
    assert said_once(reasons, 1) == [
        "arm0: (0.86, 0.28, 0.79) beyond the arm's reach (and 3 more like it)",
        "… 2 more",
    ]
    tries = ["refused: no arm: a (1.0, 2.0)", "refused: no arm: a (1.5, 2.0)", "contact: 9 N"]
    assert said_once(tries, 0) == [
        "refused: no arm: a (1.0, 2.0) (and 1 more like it)",
        "contact: 9 N",
    ]
    assert said_once([]) == []
