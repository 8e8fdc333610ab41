"""One config story: every ``interseg serve`` node, the eval commands, ``segment``, ``ask``,
``capture`` and ``ranker`` take ``--config``, the application's YAML file; each node takes its
section, and a bad value is one error line naming the file and the field, before anything
starts."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import pytest

from behaviours.cli import main
from behaviours.config import load_config
from bus.errors import ConfigError

HERE = Path(__file__).parent


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "interseg.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str], *named: str) -> None:
    """``argv`` exits 2 with one error line naming each of ``named``, no traceback."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and ": error: " in lines[0], err
    for name in named:
        assert name in lines[0], lines[0]


@pytest.fixture
def started(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """``interseg serve`` runs its node and returns at once instead of waiting for Ctrl-C;
    what the services were made with is recorded here."""
    import behaviours.commands.serve
    import manipulation.service
    import perception.service

    seen: dict[str, Any] = {}
    monkeypatch.setattr(behaviours.commands.serve, "wait_for_interrupt", lambda: None)
    monkeypatch.setattr(
        perception.service, "run_perception_service", lambda node, svc: seen.update(p=svc)
    )
    monkeypatch.setattr(
        manipulation.service, "run_manipulation_service", lambda node, c: seen.update(m=c)
    )
    return seen


BAD = {
    "sim": ("sim:\n  physics_hz: 0\n", "sim.physics_hz"),
    "perception": ("perception:\n  segment:\n    min_segment_points: many\n", "min_segment_points"),
    "manipulation": ("manipulation:\n  tool_offset_m: -1\n", "manipulation.tool_offset_m"),
    "dialog": ("dialog:\n  word_delay_s: 5\n", "dialog.word_delay_s"),
}


@pytest.mark.parametrize("node", sorted(BAD))
def test_a_bad_value_of_a_nodes_section_is_one_line_naming_file_and_field(
    node: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, field = BAD[node]
    path = _write(tmp_path, text)
    _refused(["serve", node, "--config", str(path)], capsys, str(path), field)


@pytest.mark.parametrize(
    "command",
    [
        ["eval", "push", "--random", "1"],
        ["eval", "explore", "--random", "1", "--json", "o.json"],
        ["eval", "o.json"],
    ],
)
def test_the_eval_commands_refuse_a_bad_section_too(
    command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, "sim:\n  renderer: opengl\n")
    if command[1] == "o.json":  # eval DATA: its section is perception.segment
        path = _write(tmp_path, "perception:\n  segment:\n    use_background: 2\n")
    argv = [*command, "--config", str(path)]
    if "o.json" in argv:
        argv[argv.index("o.json")] = str(tmp_path / "o.json")
    named = ("use_background",) if command[1] == "o.json" else ("sim.renderer", "tiny, egl")
    _refused(argv, capsys, str(path), *named)


def test_a_number_out_of_its_sections_range_names_the_nested_field(tmp_path: Path) -> None:
    path = _write(tmp_path, "perception:\n  tracking:\n    pixel_stride: 0\n")
    with pytest.raises(ConfigError, match=r"interseg\.yaml: perception\.tracking\.pixel_stride"):
        load_config(path)
    path = _write(tmp_path, "sim:\n  speed_factor: fast\n")
    with pytest.raises(ConfigError, match=r"sim\.speed_factor must be a number, got 'fast'"):
        load_config(path)
    path = _write(tmp_path, "manipulation:\n  planner:\n    standoff_m: .nan\n")
    with pytest.raises(ConfigError, match=r"manipulation\.planner\.standoff_m must be a finite"):
        load_config(path)


def test_serve_perception_takes_its_section(
    tmp_path: Path, started: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    text = "perception:\n  segment:\n    min_segment_points: 40\n  tracking:\n    learn: false\n"
    assert main(["serve", "perception", "--config", str(_write(tmp_path, text))]) == 0, (
        capsys.readouterr().err
    )
    svc = started["p"]
    assert svc.segment_config.min_segment_points == 40
    assert svc.push_config.learn is False


def test_serve_manipulation_takes_its_section(
    tmp_path: Path, started: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    text = (
        "manipulation:\n  planner:\n    standoff_m: 0.03\n  retry:\n    tries: 2\n"
        "  move_timeout_s: 12\n"
        "safety:\n  wrench_max_age_s: 0.5\n"
    )
    assert main(["serve", "manipulation", "--config", str(_write(tmp_path, text))]) == 0, (
        capsys.readouterr().err
    )
    cfg = started["m"]
    assert cfg.push.standoff_m == 0.03
    assert cfg.retry.tries == 2
    assert cfg.move_timeout_s == 12.0
    assert cfg.wrench_max_age_s == 0.5


def test_serve_dialog_takes_its_section(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import behaviours.commands.serve
    import dialog.service

    channels: list[Any] = []

    class Recorded:
        def __init__(self, channel: Any, session: Any) -> None:
            channels.append(channel)

        def serve(self, session: Any, robot: str) -> Any:
            return io.StringIO()  # something to close

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr(behaviours.commands.serve, "wait_for_interrupt", lambda: None)
    monkeypatch.setattr(dialog.service, "DialogService", Recorded)
    monkeypatch.setattr("sys.stdin", Terminal())
    path = _write(tmp_path, "dialog:\n  word_delay_s: 0.2\n")
    assert main(["serve", "dialog", "--config", str(path)]) == 0, capsys.readouterr().err
    assert [c.word_delay_s for c in channels] == [0.2]


@pytest.mark.slow
def test_serve_sim_takes_its_section(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import behaviours.commands.serve
    import sim.twin

    made: list[Any] = []

    class Recorded(sim.twin.Twin):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(behaviours.commands.serve, "wait_for_interrupt", lambda: None)
    monkeypatch.setattr(sim.twin, "Twin", Recorded)
    path = _write(tmp_path, "sim:\n  object_friction: 0.7\n  settle_s: 0.1\n")
    scene = str(HERE / "tiny_scene.yaml")
    assert main(["serve", "sim", "--scene", scene, "--config", str(path)]) == 0, (
        capsys.readouterr().err
    )
    assert [(t.config.object_friction, t.config.settle_s) for t in made] == [(0.7, 0.1)]


def test_the_documented_example_loads_as_the_defaults(tmp_path: Path) -> None:
    from behaviours.config import AppConfig

    doc = (HERE.parents[1] / "docs" / "config.md").read_text(encoding="utf-8")
    example = doc.split("## Example", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    assert load_config(_write(tmp_path, example)) == AppConfig()


def _doc_value(cell: str) -> Any:
    """A table cell's leading value: ``null`` → None, else the number."""
    word = cell.strip().split()[0].rstrip(";")
    return None if word == "null" else float(word)


def test_the_documented_per_command_defaults_are_the_commands(tmp_path: Path) -> None:
    """docs/config.md's 'Defaults that depend on the command' table, and the numbers its
    example's comments give, are what the commands use."""
    import re

    from behaviours.cli import build_parser
    from behaviours.commands.explore import app_config
    from behaviours.commands.session import session_config
    from behaviours.config import AppConfig

    doc = (HERE.parents[1] / "docs" / "config.md").read_text(encoding="utf-8")
    table = doc.split("## Defaults that depend on the command", 1)[1]
    rows = [r.split("|")[1:-1] for r in table.splitlines() if r.startswith("| `")]
    assert {r[0].strip() for r in rows} == {"`budget.max_seconds`", "`budget.max_pushes`"}
    parser = build_parser()
    explore = app_config(parser.parse_args(["explore"]), person=False)
    session = session_config(parser.parse_args(["session"]))
    replay = tmp_path / "frames"
    replay.mkdir()
    on_replay = session_config(parser.parse_args(["session", "--replay", str(replay)]))
    for field, builtin, in_session, _flag in rows:
        section, name = field.strip().strip("`").split(".")
        assert getattr(getattr(AppConfig(), section), name) == _doc_value(builtin), field
        assert getattr(getattr(explore, section), name) == _doc_value(builtin), field
        assert getattr(getattr(session, section), name) == _doc_value(in_session), field
        if "--replay" in in_session:
            said = re.search(r"(\d+) with `--replay`", in_session)
            assert said is not None
            assert getattr(getattr(on_replay, section), name) == float(said.group(1))
    budget = AppConfig().budget
    for text in (table, doc.split("## Example", 1)[1]):
        for per in re.findall(r"(\d+) per segment", text):
            assert int(per) == budget.pushes_per_segment
        for cap in re.findall(r"at most (?:push_cap \()?(\d+)", text):
            assert int(cap) == budget.push_cap


@pytest.mark.parametrize(
    ("command", "text", "field"),
    [
        (["segment", "f.pcd", "--out", "o"], "perception:\n  segment:\n    mrf: 3\n", "mrf"),
        (["ask", "f.pcd", "--out", "o"], "dialog:\n  voice: maybe\n", "dialog.voice"),
        (["capture", "--out", "o"], "sim:\n  renderer: opengl\n", "sim.renderer"),
        (["ranker", "train", "d", "--out", "m.json"], "sim:\n  physics_hz: 0\n", "physics_hz"),
        (["ranker", "eval", "d"], "perception:\n  segment:\n    min_segment_points: x\n", "min"),
    ],
)
def test_segment_ask_capture_and_ranker_refuse_a_bad_section_before_any_work(
    command: list[str], text: str, field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The file is checked before the input is read (``f.pcd`` and ``d`` do not exist)."""
    path = _write(tmp_path, text)
    argv = [str(tmp_path / a) if a in ("f.pcd", "o", "d", "m.json") else a for a in command]
    _refused([*argv, "--config", str(path)], capsys, str(path), field)
    assert not (tmp_path / "o").exists() and not (tmp_path / "m.json").exists()


class _Stop(Exception):
    """Raised by a stand-in to end a command once it has shown what it was given."""


@pytest.mark.parametrize("command", ["segment", "ask"])
def test_segment_and_ask_segment_with_the_files_section(
    command: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hw.replay
    import perception.segment

    given: list[Any] = []

    def segment_frame(frame: object, cfg: object = None) -> None:
        given.append(cfg)
        raise _Stop

    monkeypatch.setattr(hw.replay, "load_frame", lambda path, intr=None: object())
    monkeypatch.setattr(perception.segment, "segment_frame", segment_frame)
    path = _write(tmp_path, "perception:\n  segment:\n    min_segment_points: 40\n")
    argv = [command, str(tmp_path / "f.pcd"), "--out", str(tmp_path / "o"), "--config", str(path)]
    with pytest.raises(_Stop):
        main(argv)
    assert [c.min_segment_points for c in given] == [40]  # type: ignore[attr-defined]


def test_capture_runs_the_twin_of_the_files_sim_section(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sim.twin

    given: list[Any] = []

    def twin(scene: object, gui: bool = False, config: object = None) -> None:
        given.append(config)
        raise _Stop

    monkeypatch.setattr(sim.twin, "Twin", twin)
    path = _write(tmp_path, "sim:\n  object_friction: 0.7\n")
    with pytest.raises(_Stop):
        main(["capture", "--out", str(tmp_path / "o"), "--config", str(path)])
    assert [c.object_friction for c in given] == [0.7]  # type: ignore[attr-defined]


def test_the_rankers_examples_follow_the_files_sections(tmp_path: Path) -> None:
    """``ranker train|eval --config``: the examples come from its segmenter and twin, and a
    cache made with other settings is not reused (the defaults keep the old caches' key)."""
    from behaviours.cli import build_parser
    from behaviours.commands.ranker import Settings

    path = _write(tmp_path, "perception:\n  segment:\n    min_segment_points: 40\n")
    for action in ("train", "eval"):
        args = build_parser("ranker").parse_args(["ranker", action, "d", "--config", str(path)])
        settings = Settings.of(args)
        assert settings.segment is not None and settings.segment.min_segment_points == 40
        assert set(settings.cache_key()) == {"segment"}
    plain = build_parser("ranker").parse_args(["ranker", "eval", "d"])
    assert Settings.of(plain).cache_key() == {}
