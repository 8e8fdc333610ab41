"""A new user's sweep of the command line: every command's numbers and paths given out of
range, empty or absurd are refused with one line naming the flag and no traceback; every
number and path flag is parsed by a checking type; the help texts show every default one way
and no markup."""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_cli_bad_input import refused

from behaviours.cli import build_parser, main

HERE = Path(__file__).parent
SCENE = str(HERE / "tiny_scene.yaml")
RUN = ["--scene", SCENE, "--quiet"]
EE = ["eval", "explore", "--random", "1", "--json", "{tmp}/r.json"]
FT = ["serve", "ft", "--driver", "netft", "--host", "h"]
STEREO = ["serve", "head", "--driver", "stereo"]

#: (argv, what the error line must name); {tmp} is a fresh folder, {file} a file in it.
CASES: list[tuple[list[str], str]] = [
    # scene random
    (["scene", "random", "--seed", "-5"], "--seed"),
    (["scene", "random", "--seed", "1.5"], "--seed"),
    (["scene", "random", "--objects", "0"], "--objects"),
    (["scene", "random", "--gap-cm", "nan", "1"], "--gap-cm"),
    (["scene", "random", "--gap-cm", "-1", "1"], "--gap-cm"),
    (["scene", "random", "--gap-cm", "0", "12"], "--gap-cm"),  # the twin's widest gap is 10
    (["scene", "random", "--out", ""], "--out"),
    (["scene", "random", "--out", "{tmp}"], "--out"),  # a folder
    (["scene", "random", "--out", "{file}/scene.yaml"], "--out"),  # under a file
    (["scene", "random", "--out", "/proc/scene.yaml"], "--out"),  # a folder nobody writes
    (["scene", "random", "--models", ""], "--models"),
    # explore and session
    *[
        (cmd, flag)
        for c in ("explore", "session")
        for cmd, flag in [
            ([c, *RUN, "--report", ""], "--report"),
            ([c, *RUN, "--report", "{file}"], "--report"),
            ([c, *RUN, "--config", ""], "--config"),
            ([c, "--scene", "", "--quiet"], "--scene"),
            ([c, *RUN, "--pushes", "-1"], "--pushes"),
            ([c, *RUN, "--pushes", "2.5"], "--pushes"),
            ([c, *RUN, "--questions", "-1"], "--questions"),
            ([c, *RUN, "--seconds", "nan"], "--seconds"),
            ([c, *RUN, "--seconds", "0"], "--seconds"),
            ([c, *RUN, "--seconds", "-inf"], "--seconds"),
            ([c, *RUN, "--wait", "-1"], "--wait"),
            ([c, *RUN, "--viewer", "70000"], "--viewer"),
            ([c, *RUN, "--viewer", "0"], "--viewer"),
            ([c, *RUN, "--robot", "a/b"], "--robot"),
            ([c, *RUN, "--robot", ""], "--robot"),
            ([c, *RUN, "--zenoh-config", ""], "--zenoh-config"),
            ([c, *RUN, "--connect", "garbage"], "--connect"),
            ([c, *RUN, "--rendezvous", "7447"], "--rendezvous"),
        ]
    ],
    (["session", "--replay", "", "--quiet"], "--replay"),
    # eval explore
    (["eval", "explore", "--random", "0", "--json", "{tmp}/r.json"], "--random"),
    (["eval", "explore", "--random", "-1", "--json", "{tmp}/r.json"], "--random"),
    (["eval", "explore", "--random", "1", "--json", ""], "--json"),
    ([*EE, "--seed", "-1"], "--seed"),
    ([*EE, "--objects", "0"], "--objects"),
    ([*EE, "--pushes", "-1"], "--pushes"),
    ([*EE, "--seconds", "inf"], "--seconds"),
    ([*EE, "--report", ""], "--report"),
    # eval push
    (["eval", "push", "--pushes", "0"], "--pushes"),
    (["eval", "push", "--trials", "-1"], "--trials"),
    (["eval", "push", "--seed", "-1"], "--seed"),
    (["eval", "push", "--objects", "0"], "--objects"),
    (["eval", "push", "--random", "0"], "--random"),
    (["eval", "push", "--max-objects", "-1"], "--max-objects"),
    (["eval", "push", "--json", ""], "--json"),
    (["eval", "push", "--dump", ""], "--dump"),
    # eval, segment, capture, ask
    (["eval", SCENE, "--max-questions", "-1"], "--max-questions"),
    (["eval", SCENE, "--json", ""], "--json"),
    (["eval", SCENE, "--images", ""], "--images"),
    (["segment", "", "--out", "{tmp}/o"], "input"),
    (["segment", SCENE, "--out", ""], "--out"),
    (["segment", SCENE, "--out", "{file}"], "--out"),
    (["capture", "--out", ""], "--out"),
    (["capture", "--replay", "", "--out", "{tmp}/o"], "--replay"),
    (["ask", SCENE, "--out", ""], "--out"),
    (["ask", SCENE, "--out", "{tmp}/o", "--timeout", "0"], "--timeout"),
    (["ask", SCENE, "--out", "{tmp}/o", "--word-delay", "nan"], "--word-delay"),
    (["ask", SCENE, "--out", "{tmp}/o", "--word-delay", "-1"], "--word-delay"),
    (["ask", SCENE, "--out", "{tmp}/o", "--barge-in", "0"], "--barge-in"),
    (["ask", SCENE, "--out", "{tmp}/o", "--log", ""], "--log"),
    # tree, viewer
    (["tree", "--out", ""], "--out"),
    (["tree", "--config", ""], "--config"),
    (["viewer", "--port", "70000"], "--port"),
    (["viewer", "--port", "-1"], "--port"),
    (["viewer", "--port", "http"], "--port"),
    (["viewer", "--run", ""], "--run"),
    (["viewer", "--run", str(HERE.parents[1] / "README.md")], "README.md"),
    (["viewer", "--run", "{tmp}/absent.jsonl"], "absent.jsonl"),
    # ranker
    (["ranker", "train", "--out", ""], "--out"),
    (["ranker", "train", "--twin", "-1"], "--twin"),
    (["ranker", "train", "--twin-held-out", "x"], "--twin-held-out"),
    (["ranker", "train", "--intrinsics", "0,615,320,240"], "--intrinsics"),
    (["ranker", "eval", SCENE, "--splits", "0"], "--splits"),
    (["ranker", "eval", SCENE, "--train", "0"], "--train"),
    (["ranker", "eval", SCENE, "--held-out-twin-seed", "-1"], "--held-out-twin-seed"),
    (["ranker", "eval", SCENE, "--cache", ""], "--cache"),
    # serve
    (["serve", "sim", "--scene", ""], "--scene"),
    (["serve", "replay", SCENE, "--intrinsics", "nan,1,1,1"], "--intrinsics"),
    ([*FT, "--port", "70000"], "--port"),
    ([*FT, "--counts-per-force", "0"], "--counts-per-force"),
    ([*FT, "--timeout", "nan"], "--timeout"),
    (["serve", "ft", "--driver", "panda", "--host", "h"], "--driver"),
    (["serve", "ft", "--driver", "netft"], "--host"),
    (["serve", "head", "--driver", "realsense", "--fps", "0"], "--fps"),
    (["serve", "head", "--driver", "realsense", "--width", "-640"], "--width"),
    (["serve", "head", "--driver", "stereo", "--num-disparities", "0"], "--num-disparities"),
    (["serve", "perception", "--config", ""], "--config"),
    (["serve", "perception", "--scene", SCENE], "--scene"),  # not this node's flag
    (["serve", "dialog", "--robot", "a b"], "--robot"),
    # input files and folders that are not there, or not of their kind
    (["explore", "--scene", "{tmp}/absent.yaml", "--quiet"], "--scene"),
    (["explore", *RUN, "--config", "{tmp}"], "--config"),
    (["session", "--replay", "{tmp}/absent", "--quiet"], "--replay"),
    (["tree", "--config", "{tmp}/absent.yaml"], "--config"),
    (["scene", "random", "--models", "{file}"], "--models"),
    (["eval", "push", "--models", "{tmp}/absent"], "--models"),
    (["eval", "push", "--scenes", "{tmp}/absent"], "--scenes"),
    (["eval", "push", "--config", "{tmp}/absent.yaml"], "--config"),
    (["eval", "explore", "--scenes", "{file}", "--json", "{tmp}/r.json"], "--scenes"),
    (["capture", "--scene", "{tmp}/absent.yaml", "--out", "{tmp}/o"], "--scene"),
    (["serve", "sim", "--scene", "{tmp}/absent.yaml"], "--scene"),
    ([*STEREO, "--calibration", "{tmp}/absent.yaml"], "--calibration"),
    (["serve", "manipulation", "--config", "{tmp}"], "--config"),
]  # fmt: skip


def _argv(argv: list[str], tmp_path: Path) -> list[str]:
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder\n")
    return [w.replace("{tmp}", str(tmp_path)).replace("{file}", str(a_file)) for w in argv]


@pytest.mark.slow
@pytest.mark.parametrize(("argv", "named"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_input_is_one_line_naming_the_flag(  # type: ignore[no-untyped-def]
    argv: list[str], named: str, tmp_path: Path, capsys
) -> None:
    refused(_argv(argv, tmp_path), capsys, named)


@pytest.mark.slow
def test_a_negative_seed_in_a_process_of_its_own() -> None:
    """The blind tester's case, as a user runs it: exit 2, one line, no traceback."""
    done = subprocess.run(
        [sys.executable, "-m", "behaviours.cli", "scene", "random", "--seed", "-5"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("interseg scene random: error:")
    assert "--seed" in done.stderr and not done.stdout


@pytest.fixture
def busy_port() -> Iterator[int]:
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    yield s.getsockname()[1]
    s.close()


@pytest.mark.parametrize("command", [["serve", "perception"], ["explore", *RUN]])
def test_a_listen_endpoint_in_use_is_one_line_naming_it(  # type: ignore[no-untyped-def]
    command: list[str], busy_port: int, tmp_path: Path, capsys
) -> None:
    endpoint = f"tcp/127.0.0.1:{busy_port}"
    argv = [*command, "--listen", endpoint]
    if command[0] == "explore":  # after its start-up line
        argv += ["--report", str(tmp_path / "r")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    line = err.strip().splitlines()[-1]
    assert "Traceback" not in err and ": error: " in line and endpoint in line, err
    assert "in use" in line and ".rs" not in line  # no zenoh source paths


def _parsers() -> Iterator[tuple[str, argparse.ArgumentParser]]:
    def walk(
        p: argparse.ArgumentParser, name: str
    ) -> Iterator[tuple[str, argparse.ArgumentParser]]:
        yield name, p
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                for word, sub in action.choices.items():
                    yield from walk(sub, f"{name} {word}")

    return walk(build_parser(""), "interseg")


def _options(p: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in p._actions if a.dest not in ("help", "version")]


def test_every_number_and_path_is_parsed_by_a_checking_type() -> None:
    """A bare int, float or Path (or a FILE/DIR given as text) takes -1, nan or ""."""
    unchecked = [
        f"{name} {a.option_strings or a.dest}"
        for name, p in _parsers()
        for a in _options(p)
        if a.type in (int, float, Path)
        or (a.type is None and str(a.metavar).split(".")[0] in ("FILE", "DIR", "PATH"))
    ]
    assert not unchecked


def _help(p: argparse.ArgumentParser, action: argparse.Action) -> str:
    text = action.help or ""
    return text % {**vars(action), "prog": p.prog} if "%" in text else text


def test_help_shows_every_default_one_way_and_no_markup() -> None:
    missing, other_form = [], []
    for name, p in _parsers():
        text = p.format_help()
        assert "``" not in text and not re.search(r":(class|func|mod|data|attr):", text), name
        assert not re.search(r"\bseeds? \d{2,}", text), name  # no experiment notes
        for a in _options(p):
            if not a.option_strings:
                continue
            shown = a.default not in (None, False, [], "") and not isinstance(
                a, (argparse._StoreTrueAction, argparse._StoreFalseAction, argparse._CountAction)
            )
            help_text = _help(p, a)
            if shown and "(default: " not in help_text:
                missing.append(f"{name} {a.option_strings[0]}")
            if re.search(r"\(default(?!: )|\(\d[\d.]*\)|\(\d[\d.]*[:,] ", help_text):
                other_form.append(f"{name} {a.option_strings[0]}: {help_text}")
    assert not missing
    assert not other_form


def test_serve_shows_only_the_nodes_own_flags() -> None:
    nodes = {
        name.split()[-1]: {o for a in _options(p) for o in a.option_strings}
        for name, p in _parsers()
        if name.startswith("interseg serve ")
    }
    bus = {"--connect", "--listen", "--zenoh-config", "--robot", "--scouting", "--rendezvous"}
    assert nodes["perception"] == bus | {"--config"}
    assert nodes["dialog"] == bus | {"--config"}
    assert nodes["sim"] == bus | {"--scene", "--gui", "--config"}
    assert "--host" not in nodes["head"] and "--calibration" not in nodes["ft"]


def test_one_name_per_command() -> None:
    """`eval push` and `eval explore` are their names everywhere: in the command list, their
    usage and their errors; the hyphenated spelling is not a second name."""
    top = next(a for a in build_parser("")._actions if isinstance(a, argparse._SubParsersAction))
    assert {"eval push", "eval explore"} <= set(top.choices)
    assert not [n for n in top.choices if "-" in n]
    for name in ("eval push", "eval explore"):
        assert top.choices[name].format_usage().startswith(f"usage: interseg {name} ")
