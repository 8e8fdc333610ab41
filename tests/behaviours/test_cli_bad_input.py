"""Bad command-line input: one clear line naming the flag, file or field, exit code 2, no
traceback, and nothing started (no twin, no session) before the input is refused."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from behaviours.cli import main
from hw.pcd import write_pcd

HERE = Path(__file__).parent
TINY = ["--scene", str(HERE / "tiny_scene.yaml"), "--seconds", "1", "--pushes", "0", "--quiet"]


def refused(argv: list[str], capsys: pytest.CaptureFixture[str], *named: str) -> str:
    """Run the CLI on ``argv``; assert it exits 2 with one error line naming each of
    ``named`` and no traceback; return that line."""
    code: int | str | None
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    # the last line is the error; before it, at most argparse's usage
    *usage, line = err.strip().splitlines()
    assert ": error: " in line and all(u.startswith(("usage:", " ")) for u in usage), err
    for name in named:
        assert name in line, line
    return line


@pytest.fixture
def pcd(tmp_path: Path) -> Path:
    """A small organized cloud of a flat wall, 12 × 16."""
    h, w = 12, 16
    v, u = np.mgrid[0:h, 0:w]
    path = tmp_path / "scene.pcd"
    write_pcd(
        path,
        {
            "x": ((u.ravel() - 7.5) * 1.2 / 20).astype(np.float32),
            "y": ((v.ravel() - 5.5) * 1.2 / 20).astype(np.float32),
            "z": np.full(h * w, 1.2, np.float32),
            "rgba": np.full(h * w, 0xFF204060, np.uint32),
        },
        width=w,
        height=h,
    )
    return path


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    path = tmp_path / "a_file"
    path.write_text("not a folder\n")
    return path


# ----------------------------------------------------------------------------- output paths


def test_segment_out_an_existing_file(pcd: Path, a_file: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["segment", str(pcd), "--out", str(a_file)], capsys, "--out", str(a_file))


def test_segment_out_a_path_that_cannot_be_made(pcd: Path, a_file: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = a_file / "out"  # under a file: no folder can be made there
    refused(["segment", str(pcd), "--out", str(out)], capsys, "--out", str(out))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_segment_out_a_read_only_folder(pcd: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        refused(["segment", str(pcd), "--out", str(locked)], capsys, "--out", "not writable")
    finally:
        locked.chmod(0o700)


def test_capture_out_an_existing_file(pcd: Path, a_file: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["capture", "--replay", str(pcd), "--out", str(a_file)], capsys, "--out")


def test_tree_out_a_folder(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["tree", "--out", str(tmp_path)], capsys, "--out", "folder")


def test_tree_out_under_a_file(a_file: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["tree", "--out", str(a_file / "tree.txt")], capsys, "--out", str(a_file))


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_tree_out_in_a_missing_folder(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    missing = tmp_path / "nonexist"
    refused(["tree", "--out", str(missing / "x.txt")], capsys, "--out", "no such folder")
    assert not missing.exists()


def test_tree_out_a_write_that_fails(capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["tree", "--out", "/dev/full"], capsys, "--out", "/dev/full")


def test_any_other_file_error_is_one_line(monkeypatch: pytest.MonkeyPatch, capsys) -> None:  # type: ignore[no-untyped-def]
    def unreadable(*args: object) -> bytes:
        raise PermissionError(13, "Permission denied", "/models/tree.json")

    monkeypatch.setattr("behaviours.commands.tree.render", unreadable)
    refused(["tree"], capsys, "Permission denied", "/models/tree.json")


def test_ask_out_an_existing_file_and_log_a_folder(  # type: ignore[no-untyped-def]
    pcd: Path, a_file: Path, tmp_path: Path, capsys
) -> None:
    refused(["ask", str(pcd), "--out", str(a_file)], capsys, "--out")
    refused(
        ["ask", str(pcd), "--out", str(tmp_path / "o"), "--log", str(tmp_path)], capsys, "--log"
    )


def test_eval_json_a_folder_and_images_a_file(  # type: ignore[no-untyped-def]
    pcd: Path, a_file: Path, tmp_path: Path, capsys
) -> None:
    refused(["eval", str(pcd), "--json", str(tmp_path)], capsys, "--json")
    refused(["eval", str(pcd), "--images", str(a_file)], capsys, "--images")


def test_explore_report_an_existing_file(a_file: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["explore", *TINY, "--report", str(a_file)], capsys, "--report")


def test_eval_explore_json_under_a_file(a_file: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = a_file / "r.json"
    refused(["eval", "explore", "--random", "1", "--json", str(out)], capsys, "--json")


# ----------------------------------------------------------------------------- robot, ports


@pytest.mark.parametrize("command", [["explore", *TINY], ["viewer"], ["serve", "perception"]])
def test_a_robot_name_that_breaks_key_expressions(command: list[str], capsys) -> None:  # type: ignore[no-untyped-def]
    refused([*command, "--robot", "a/b"], capsys, "--robot", "a/b")


@pytest.mark.parametrize("port", ["70000", "65536"])
def test_viewer_port_out_of_range(port: str, capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["viewer", f"--port={port}"], capsys, "--port")


def test_explore_viewer_port_out_of_range(capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["explore", *TINY, "--viewer", "70000"], capsys, "--viewer")


# ----------------------------------------------------------------------------- numbers


@pytest.mark.slow
@pytest.mark.parametrize(
    "value", ["nan,615,320,240", "0,615,320,240", "615,-615,320,240", "615,615,inf,240", "1,2,3"]
)
@pytest.mark.parametrize("command", ["segment", "capture", "ask", "eval", "serve"])
def test_intrinsics_nan_zero_or_negative(  # type: ignore[no-untyped-def]
    command: str, value: str, pcd: Path, tmp_path: Path, capsys
) -> None:
    argv = {
        "segment": ["segment", str(pcd), "--out", str(tmp_path / "o")],
        "capture": ["capture", "--replay", str(pcd), "--out", str(tmp_path / "o")],
        "ask": ["ask", str(pcd), "--out", str(tmp_path / "o")],
        "eval": ["eval", str(pcd)],
        "serve": ["serve", "replay", str(pcd)],
    }[command]
    refused([*argv, f"--intrinsics={value}"], capsys, "--intrinsics", value)


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--seconds", "nan"),
        ("--seconds", "inf"),
        ("--seconds", "0"),
        ("--seconds", "-5"),
        ("--pushes", "-1"),
        ("--questions", "-1"),
        ("--wait", "nan"),
    ],
)
@pytest.mark.parametrize("command", ["explore", "session"])
def test_budgets_and_seconds_out_of_range(  # type: ignore[no-untyped-def]
    command: str, flag: str, value: str, tmp_path: Path, capsys
) -> None:
    argv = [command, "--scene", str(HERE / "tiny_scene.yaml"), "--quiet", f"{flag}={value}"]
    refused([*argv, "--report", str(tmp_path / "r")], capsys, flag)


def test_eval_explore_seconds_nan(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    argv = ["eval", "explore", "--random", "1", "--json", str(tmp_path / "r.json")]
    refused([*argv, "--seconds", "nan"], capsys, "--seconds")


def test_ask_timeout_nan(pcd: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    argv = ["ask", str(pcd), "--out", str(tmp_path / "o"), "--timeout", "nan"]
    refused(argv, capsys, "--timeout")


# ----------------------------------------------------------------------------- config files


@pytest.mark.slow
@pytest.mark.parametrize(
    ("yaml_text", "field"),
    [
        ("safety: {max_force_N: -1}", "safety.max_force_N"),
        ("safety: {max_force_N: .inf}", "safety.max_force_N"),
        ("safety: {wrench_max_age_s: 0}", "safety.wrench_max_age_s"),
        ("policy: {push_above: .nan}", "policy.push_above"),
        ("policy: {ask_above: 1.5}", "policy.ask_above"),
        ("policy: {ask_when_person: 'no'}", "policy.ask_when_person"),
        ("budget: {max_seconds: -3}", "budget.max_seconds"),
        ("budget: {max_seconds: .inf}", "budget.max_seconds"),
        ("budget: {max_seconds: 0}", "budget.max_seconds"),
        ("budget: {max_pushes: -1}", "budget.max_pushes"),
        ("manipulation: {retry: {tries: -1}}", "manipulation.retry.tries"),
        ("manipulation: {retry: {central_points_xy: []}}", "manipulation.retry.central_points_xy"),
        (
            "manipulation: {retry: {central_points_xy: [[0.6, .nan]]}}",
            "manipulation.retry.central_points_xy",
        ),
        ("perception: {tracking: {pixel_stride: 0}}", "perception.tracking.pixel_stride"),
        (
            "perception: {tracking: {tracker: {icp: {max_iterations: 0}}}}",
            "tracker.icp.max_iterations",
        ),
        (
            "perception: {tracking: {tracker: {xmeans_k: [2]}}}",
            "perception.tracking.tracker.xmeans_k",
        ),
        ("budget: {max_questions: abc}", "budget.max_questions"),
        ("budget: {max_questions: 2.5}", "budget.max_questions"),
        ("timeouts: {push_s: 0}", "timeouts.push_s"),
        ("timeouts: {retries: -1}", "timeouts.retries"),
        ("workspace: {push_distance_m: 2.0}", "workspace.push_distance_m"),
        ("workspace: {min_world: [0.9, 0.5, 1.2]}", "workspace.max_world"),
        ("workspace: {max_world: [1, .nan, 1]}", "workspace.max_world"),
        ("workspace: {min_world: 5}", "workspace.min_world"),
        ("robot: a/b", "robot"),
        ("tick_period_s: 0", "tick_period_s"),
        ("snapshot_every: 0", "snapshot_every"),
        ("segmented_f: .nan", "segmented_f"),
    ],
)
def test_config_field_out_of_range_names_the_file_and_field(  # type: ignore[no-untyped-def]
    yaml_text: str, field: str, tmp_path: Path, capsys
) -> None:
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml_text + "\n")
    refused(["tree", "--config", str(cfg)], capsys, str(cfg), f"{field} must be")


def test_config_out_of_range_stops_explore_before_the_twin(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("safety: {max_force_N: -1}\n")
    argv = ["explore", *TINY, "--config", str(cfg), "--report", str(tmp_path / "r")]
    refused(argv, capsys, str(cfg), "safety.max_force_N")


def test_a_valid_config_still_loads(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    cfg = tmp_path / "good.yaml"
    cfg.write_text(
        "policy: {confident_below: 0.0, ask_above: 0.0, ask_when_person: false}\n"
        "budget: {max_pushes: 3, max_seconds: 60}\n"
        "timeouts: {push_s: 1e2, retries: 0}\n"  # YAML reads 1e2 as text: still a number
        "safety: {max_force_N: 60}\n"
        "workspace: {min_world: [0.3, -0.4, 0.6], max_world: [0.9, 0.4, 1.0]}\n"
        "robot: lab-2\n"
    )
    assert main(["tree", "--config", str(cfg)]) == 0
    assert "Push or give up" in capsys.readouterr().out


# ----------------------------------------------------------------------------- the bus flags


@pytest.mark.parametrize("command", ["explore", "session"])
def test_connect_and_zenoh_config_are_not_ignored_in_embedded_mode(  # type: ignore[no-untyped-def]
    command: str, tmp_path: Path, capsys
) -> None:
    garbage = tmp_path / "zenoh.json5"
    garbage.write_text("{garbage\n")
    argv = [command, *TINY, "--report", str(tmp_path / "r")]
    refused([*argv, "--connect", "tcp/10.0.0.2:7447"], capsys, "--connect", "--no-embedded")
    refused([*argv, "--zenoh-config", str(garbage)], capsys, "--zenoh-config", "--no-embedded")


@pytest.mark.parametrize("command", [["explore", *TINY], ["viewer"], ["serve", "perception"]])
def test_a_garbage_endpoint_is_refused(command: list[str], capsys) -> None:  # type: ignore[no-untyped-def]
    refused([*command, "--connect", "garbage"], capsys, "--connect", "garbage")
    refused([*command, "--listen", "127.0.0.1"], capsys, "--listen")


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("{garbage\n", "line 1"),  # not JSON5
        ('{mode: "bogus"}\n', "unknown variant `bogus`"),  # JSON5, not a zenoh config
        ("{no_such_key: 3}\n", "unknown field `no_such_key`"),
        ('{listen: {endpoints: ["garbage"]}}\n', "garbage"),
    ],
)
@pytest.mark.parametrize("command", [["viewer"], ["serve", "dialog"], ["serve", "perception"]])
def test_a_garbage_zenoh_config_is_one_line_naming_the_flag_and_file(  # type: ignore[no-untyped-def]
    tmp_path: Path, capsys, command: list[str], text: str, says: str
) -> None:
    """What zenoh says is wrong, without the Rust source path zenoh appends to it."""
    garbage = tmp_path / "zenoh.json5"
    garbage.write_text(text)
    line = refused([*command, "--zenoh-config", str(garbage)], capsys, "--zenoh-config", says)
    assert str(garbage) in line and ".rs" not in line and "Message {" not in line, line


@pytest.mark.parametrize(
    ("config", "flags", "seconds"),
    [
        ("budget: {max_seconds: 1800}\n", [], 1800.0),  # the config's budget is kept
        ("budget: {max_seconds: 1800}\n", ["--seconds", "42"], 42.0),  # the flag wins
        ("policy: {ask_above: 0.5}\n", [], 900.0),  # neither: a session's own default
    ],
)
def test_session_keeps_the_configured_time_budget(  # type: ignore[no-untyped-def]
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, config: str, flags: list[str], seconds: float
) -> None:
    seen: list[float] = []

    def execute(args, cfg, title, **embedded) -> int:  # type: ignore[no-untyped-def]
        seen.append(cfg.budget.max_seconds)
        return 0

    monkeypatch.setattr("behaviours.commands.session.execute", execute)
    path = tmp_path / "c.yaml"
    path.write_text(config)
    scene = ["--scene", str(HERE / "tiny_scene.yaml"), "--quiet"]
    assert main(["session", *scene, "--config", str(path), *flags]) == 0
    assert seen == [seconds]


@pytest.mark.slow
def test_viewer_of_a_file_that_is_not_a_run_is_one_line() -> None:
    """`interseg viewer --run README.md`: one line naming the file, not a warning a line."""
    import subprocess
    import sys

    readme = HERE.parents[1] / "README.md"
    done = subprocess.run(
        [sys.executable, "-m", "behaviours.cli", "viewer", "--run", str(readme)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "README.md" in lines[0] and "not a run file" in lines[0]


@pytest.fixture
def busy_port() -> object:
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    yield s.getsockname()[1]
    s.close()


def test_a_viewer_port_in_use_is_one_line(tmp_path: Path, busy_port: int, capsys) -> None:  # type: ignore[no-untyped-def]
    run = tmp_path / "run.jsonl"
    run.write_text('{"kind": "tree", "nodes": [], "keys": []}\n')
    line = refused(["viewer", "--run", str(run), "--port", str(busy_port)], capsys, "--port")
    assert "in use" in line
    line = refused(["explore", *TINY, "--viewer", str(busy_port)], capsys, "--viewer")
    assert "in use" in line


def test_ranker_train_leaves_the_shipped_model_alone_by_default(  # type: ignore[no-untyped-def]
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """Without --out the model goes to ./ranker.json; the shipped one only with
    --replace-shipped; an --out that cannot be written is refused before any training."""
    from behaviours.commands import ranker

    wanted: list[Path] = []

    def stop(path: Path, flag: str) -> Path:  # where the model would go, then no training
        wanted.append(path)
        raise ranker.InputError(f"{flag} {path}: stop here")

    monkeypatch.setattr(ranker, "output_file", stop)
    monkeypatch.chdir(tmp_path)
    refused(["ranker", "train"], capsys, "--out")
    refused(["ranker", "train", "--replace-shipped"], capsys, "--out")
    from perception.ranker import DEFAULT_MODEL_PATH

    assert wanted == [Path("ranker.json"), DEFAULT_MODEL_PATH]
    refused(["ranker", "train", "--replace-shipped", "--out", "x.json"], capsys, "--out")
    monkeypatch.undo()
    refused(["ranker", "train", "--out", str(tmp_path)], capsys, "--out", "folder")


@pytest.mark.slow
@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b"[" * 3000, "nested too deeply"),
        (b"\xff\xfe\x00garbage", "not a text file"),
        (b"budget: {max_pushes: 3}\n\xff\n", "not a text file"),
    ],
)
def test_a_broken_config_file_is_one_line_naming_it(  # type: ignore[no-untyped-def]
    content: bytes, why: str, tmp_path: Path, capsys
) -> None:
    cfg = tmp_path / "broken.yaml"
    cfg.write_bytes(content)
    refused(["tree", "--config", str(cfg)], capsys, str(cfg), why)


def test_a_run_file_nested_too_deeply_is_one_line(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    run = tmp_path / "run.jsonl"
    run.write_text('{"kind":"tree","nodes":' + "[" * 5000 + "\n")
    refused(["viewer", "--run", str(run), "--port", "18731"], capsys, str(run), "not a run file")


def test_a_busy_report_folder_is_refused_before_the_twin_starts(  # type: ignore[no-untyped-def]
    tmp_path: Path, capsys
) -> None:
    from behaviours.recorder import RunFolderLock

    folder = tmp_path / "r"
    lock = RunFolderLock(folder)  # another run (this process) writes it
    try:
        line = refused(["explore", *TINY, "--report", str(folder)], capsys, "--report", "pid")
        assert "another run" in line
    finally:
        lock.release()


@pytest.mark.parametrize("bad", ["tcp/127.0.0.1:99999", "tcp/127.0.0.1:0x1", "udp/10.0.0.2:0"])
def test_a_listen_port_out_of_range_names_the_flag(bad: str, capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["explore", "--listen", bad], capsys, "--listen", "1-65535")


def test_a_gap_range_upside_down_names_the_flag(capsys) -> None:  # type: ignore[no-untyped-def]
    refused(["scene", "random", "--objects", "3", "--gap-cm", "5", "1"], capsys, "--gap-cm")


@pytest.mark.parametrize(
    ("argv", "command", "named"),
    [
        (
            ["eval", "explore", "--random", "1", "--json", "x.json", "--rendezvous", "X"],
            "interseg eval explore",
            "unrecognized arguments: --rendezvous X",
        ),
        (["serve", "perception", "--bogus"], "interseg serve perception", "--bogus"),
        (["tree", "extra"], "interseg tree", "unrecognized arguments: extra"),
        (["scene", "random", "--gap-cm", "3", "1"], "interseg scene random", "--gap-cm"),
    ],
)
def test_an_error_names_the_full_sub_command(
    argv: list[str], command: str, named: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Argument errors (argparse's and the handlers') name the sub-command they belong to,
    with its usage, not the top level's."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.strip().splitlines()[-1].startswith(f"{command}: error: "), err
    assert named in err
    if err.startswith("usage:"):
        assert err.startswith(f"usage: {command} "), err


@pytest.mark.skipif(
    not Path("/proc/self").is_dir(), reason="needs /proc (a folder nothing can be created in)"
)
@pytest.mark.parametrize(
    "argv",
    [
        ["eval", "explore", "--random", "1", "--seed", "3", "--json", "/proc/x.json"],
        ["eval", "push", "--random", "1", "--seed", "4", "--json", "/proc/x.json"],
    ],
)
def test_an_output_nothing_can_create_is_refused_before_the_work(argv: list[str], capsys) -> None:  # type: ignore[no-untyped-def]
    """/proc's permission bits say writable to root; the check tries the file itself."""
    refused(argv, capsys, "--json", "/proc/x.json")


def test_ask_log_nothing_can_create_is_refused_before_the_work(
    pcd: Path, capsys, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    if not Path("/proc/self").is_dir():
        pytest.skip("needs /proc")
    monkeypatch.setattr("sys.stdin", open(os.devnull))  # noqa: SIM115
    refused(["ask", str(pcd), "--log", "/proc/x.jsonl"], capsys, "--log", "/proc/x.jsonl")


def test_eval_of_frames_that_all_fail_prints_no_table_of_zeros(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "scene.yaml"
    bad.write_text("objects: []\n")
    assert main(["eval", str(bad)]) == 1
    out, err = capsys.readouterr()
    assert "skipped" in err and "not a .pcd file" in err, err
    assert out.strip() == "scenes: 0 (1 failed): nothing scored", out
