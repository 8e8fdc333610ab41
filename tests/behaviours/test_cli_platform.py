"""CLI smoke tests of the platform commands (capture, serve, --help, --version)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from behaviours.cli import build_parser, main
from hw.pcd import write_pcd


def _pcd(tmp: Path) -> Path:
    h, w = 12, 16
    v, u = np.mgrid[0:h, 0:w]
    z = np.full(h * w, 1.2, np.float32)
    path = tmp / "scene.pcd"
    write_pcd(
        path,
        {
            "x": ((u.ravel() - 7.5) * 1.2 / 20).astype(np.float32),
            "y": ((v.ravel() - 5.5) * 1.2 / 20).astype(np.float32),
            "z": z,
            "rgba": np.full(h * w, 0xFF204060, np.uint32),
            "label": (u.ravel() > 8).astype(np.uint32) * 20,
        },
        width=w,
        height=h,
    )
    return path


def test_version_and_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.startswith("interseg ")
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    for name in ("capture", "serve"):
        assert name in commands
    for name, sub in commands.items():
        text = sub.format_help()
        assert "usage:" in text, name


def test_bad_arguments_exit_non_zero(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["capture"])  # --out is required
    assert info.value.code == 2
    assert "--out" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["no-such-command"])
    assert info.value.code == 2


def test_capture_replay_writes_files(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["capture", "--replay", str(_pcd(tmp_path)), "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["cloud.ply", "depth.png", "intrinsics.json", "labels.png", "rgb.png"]
    depth = cv2.imread(str(out / "depth.png"), cv2.IMREAD_ANYDEPTH)
    assert depth.dtype == np.uint16 and depth[3, 3] == 1200
    intr = json.loads((out / "intrinsics.json").read_text())
    assert intr["fx"] == pytest.approx(20.0, abs=1e-3)
    labels = cv2.imread(str(out / "labels.png"), cv2.IMREAD_ANYDEPTH)
    assert set(np.unique(labels)) == {0, 20}
    assert (out / "cloud.ply").read_bytes().startswith(b"ply\n")


def test_capture_of_a_missing_file_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:  # refused when parsed
        main(["capture", "--replay", str(tmp_path / "nope.pcd"), "--out", str(tmp_path)])
    assert info.value.code == 2
    assert "--replay" in (err := capsys.readouterr().err) and "nope.pcd" in err


@pytest.mark.slow
def test_serve_replay_answers_captures(tmp_path: Path) -> None:
    from bus.keys import Node, key
    from bus.messages import CaptureRequest, RgbdFrame
    from bus.node import wait_for
    from bus.rpc import Client
    from bus.session import BusConfig, free_loopback_endpoint, open_session

    ep = free_loopback_endpoint()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "behaviours.cli",
            "serve",
            "replay",
            str(_pcd(tmp_path)),
            "--listen",
            ep,
            "--robot",
            "clitest",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        time.sleep(0.5)
        session = open_session(BusConfig(connect=(ep,), listen=("tcp/127.0.0.1:0",)))
        try:
            wait_for(session, [Node.HEAD], timeout_s=20.0, robot="clitest")
            frame = Client(session, key(Node.HEAD, "capture", "clitest"), RgbdFrame).call(
                CaptureRequest(), 10.0
            )
            assert frame.shape == (12, 16)
        finally:
            session.close()
    finally:
        proc.terminate()
        proc.wait(10)
    assert proc.returncode == 0, proc.stderr.read() if proc.stderr else ""


def test_the_command_table_is_what_the_modules_register() -> None:
    """`interseg --help` lists COMMANDS without importing the command modules; each name and
    help there is what its module registers, and every module is listed."""
    import argparse
    import importlib
    import pkgutil

    import behaviours.commands as package
    from behaviours.cli import COMMANDS

    modules = {m.name for m in pkgutil.iter_modules(package.__path__)} - {"_common"}
    assert {module for module, _ in COMMANDS.values()} == modules
    for name, (module, help_text) in COMMANDS.items():
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(f"behaviours.commands.{module}").register(sub)
        assert name in sub.choices, (module, list(sub.choices))
        registered = {a.dest: a.help for a in sub._choices_actions}
        assert registered[name] == help_text, name


def test_help_imports_no_command_module() -> None:
    import subprocess
    import sys

    code = (
        "import sys, runpy\n"
        "sys.argv = ['interseg', '--help']\n"
        "try:\n"
        "    runpy.run_module('behaviours.cli', run_name='__main__')\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = [m for m in ('numpy', 'scipy', 'sklearn', 'py_trees', 'zenoh')\n"
        "         if m in sys.modules]\n"
        "loaded = [m for m in sys.modules if m.startswith('behaviours.commands.')]\n"
        "print('HEAVY', heavy, loaded, file=sys.stderr)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "HEAVY [] []" in done.stderr, done.stderr


@pytest.mark.slow
def test_no_commands_help_loads_the_twin_or_the_push_pipeline() -> None:
    """``interseg COMMAND --help`` for every command: none loads pybullet or the twin, and
    none the libraries of the push pipeline and its measurement (SciPy, scikit-learn, OpenCV,
    Open3D, matplotlib) — a help text takes a fraction of a second."""
    import subprocess
    import sys

    from behaviours.cli import COMMANDS

    code = (
        "import sys, runpy\n"
        "sys.argv = ['interseg', *sys.argv[1:], '--help']\n"
        "try:\n"
        "    runpy.run_module('behaviours.cli', run_name='__main__')\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = ('pybullet', 'sim.twin', 'scipy', 'sklearn', 'cv2', 'open3d', 'matplotlib')\n"
        "print('HEAVY', sorted(m for m in heavy if m in sys.modules), file=sys.stderr)\n"
    )
    loaded = {}
    for name in COMMANDS:
        done = subprocess.run(
            [sys.executable, "-c", code, *name.split()], capture_output=True, text=True, timeout=120
        )
        assert "usage:" in done.stdout, (name, done.stdout, done.stderr)
        loaded[name] = done.stderr.rsplit("HEAVY ", 1)[-1].strip()
    assert {k: v for k, v in loaded.items() if v != "[]"} == {}


def test_every_option_writes_its_value_one_way_and_shows_its_default() -> None:
    """Across every command: an option's value is written with a name of one vocabulary
    (:data:`behaviours.cli.METAVARS`; never argparse's upper-cased option name, so
    ``--config`` is ``FILE`` everywhere), and its help shows its default (an option that is
    required or a switch has none to show)."""
    import argparse

    from behaviours.cli import METAVARS, build_parser

    vocabulary = {*METAVARS.values(), "DATA", "WAV", "DEVICE", "MIN", "MAX", "FILE.npz", "RANGE"}

    def options(parser: argparse.ArgumentParser, name: str) -> Any:
        for a in parser._actions:
            if isinstance(a, argparse._SubParsersAction):
                for sub, p in a.choices.items():
                    yield from options(p, f"{name} {sub}")
            elif a.option_strings and a.nargs != 0 and a.help != argparse.SUPPRESS:
                yield name, parser, a

    unnamed, undefaulted = [], []
    for name, parser, a in options(build_parser(""), "interseg"):
        f = parser._get_formatter()
        if not a.choices:
            written = f._format_args(a, f._get_default_metavar_for_optional(a))  # type: ignore[attr-defined]
            words = written.replace("[", " ").replace("]", " ").replace("...", " ").split()
            if any(w not in vocabulary for w in words):
                unnamed.append(f"{name} {a.option_strings[-1]} {written}")
        if not a.required and "default" not in (f._get_help_string(a) or ""):  # type: ignore[attr-defined]
            undefaulted.append(f"{name} {a.option_strings[-1]}")
    assert unnamed == [] and undefaulted == []
    # and the help shows a default that only the parser knew
    text = build_parser("viewer")._subparsers._group_actions[0].choices["viewer"].format_help()  # type: ignore[union-attr]
    assert "--port PORT" in text and "(default: 8765)" in text
    assert "--robot NAME" in text and "--rendezvous ENDPOINT" in text
