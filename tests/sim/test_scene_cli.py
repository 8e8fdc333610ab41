"""``interseg scene random``: YAML on stdout or in a file, clean errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from behaviours.cli import main
from sim.scene_file import load_scene, scene_from_yaml


def test_scene_random_prints_yaml(
    capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("INTERSEG_DATA", str(tmp_path / "none"))
    assert main(["scene", "random", "--objects", "3", "--seed", "5"]) == 0
    out = capfd.readouterr().out
    scene = scene_from_yaml(out)  # stdout is nothing but the scene
    assert len(scene.objects) == 3 and scene.seed == 5


def test_scene_random_writes_a_file(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "scenes" / "r.yaml"
    assert main(["scene", "random", "--objects", "2", "--seed", "1", "--out", str(out)]) == 0
    assert len(load_scene(out).objects) == 2
    assert str(out) in capfd.readouterr().out


def test_scene_random_bad_arguments_fail_cleanly(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:  # refused when parsed
        main(["scene", "random", "--objects", "40"])
    assert info.value.code == 2
    assert "--objects" in capfd.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["scene", "random", "--models", str(tmp_path / "absent")])
    assert info.value.code == 2
    assert "--models" in capfd.readouterr().err
    with pytest.raises(SystemExit):
        main(["scene", "random", "--objects", "many"])


def test_explore_refuses_a_scene_out_of_bounds_at_once(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    scene = tmp_path / "huge.yaml"
    scene.write_text(
        "camera: {width: 100000, height: 100000}\n"
        "objects: [{urdf: 'pybullet_data:cube_small.urdf', position: [0.6, 0.05]}]\n"
    )
    assert main(["explore", "--scene", str(scene), "--report", str(tmp_path / "r")]) == 2
    err = capfd.readouterr().err
    assert f"{scene}: camera.width: " in err and "100000" in err
