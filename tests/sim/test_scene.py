"""Scene files: parsing, defaults, errors naming file and field, random scenes, round trips."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from bus.errors import ConfigError
from sim.random_scenes import random_scene
from sim.scene import CameraSpec, ObjectSpec, Scene, default_scene_path, resolve_model
from sim.scene_file import load_scene, scene_from_yaml, scene_to_yaml

ISSUE_EXAMPLE = """
name: two-boxes
seed: 7
camera: {position: [0.0, -0.1, 1.25], target: [0.55, 0.0, 0.62],
         fov_deg: 58, width: 640, height: 480}
objects:
  - urdf: pybullet_data:cube_small.urdf     # or a path relative to the scene file
    position: [0.55, 0.05]                  # x, y on the table (z: dropped onto it), metres
    yaw_deg: 30
    scale: 1.5
    rgba: [0.9, 0.1, 0.1, 1.0]              # optional recolour
    mass_kg: 0.3                            # optional
"""


def test_the_issue_example_parses() -> None:
    scene = scene_from_yaml(ISSUE_EXAMPLE)
    assert scene.name == "two-boxes" and scene.seed == 7
    assert scene.camera == CameraSpec((0.0, -0.1, 1.25), (0.55, 0.0, 0.62), 58.0, 640, 480)
    (obj,) = scene.objects
    assert obj == ObjectSpec(
        "pybullet_data:cube_small.urdf", (0.55, 0.05), 30.0, 1.5, (0.9, 0.1, 0.1, 1.0), 0.3
    )
    assert resolve_model(obj.urdf).is_file()


def test_everything_but_objects_has_a_default() -> None:
    scene = scene_from_yaml("objects: [{urdf: pybullet_data:cube_small.urdf, position: [0.5, 0]}]")
    assert scene.camera == CameraSpec()
    assert scene.objects[0].rgba is None and scene.objects[0].mass_kg is None
    assert scene.objects[0].scale == 1.0 and scene.objects[0].yaw_deg == 0.0


@pytest.mark.parametrize(
    ("text", "field", "problem"),
    [
        ("name: x", "objects", "missing"),
        (
            "objects: [{urdf: a.urdf, position: [0.5, 0], colour: red}]",
            "objects[0].colour",
            "unknown",
        ),
        ("objects: [{urdf: a.urdf}]", "objects[0].position", "missing"),
        ("objects: [{urdf: a.urdf, position: [0.5]}]", "objects[0].position", "2 numbers"),
        ("objects: [{urdf: a.urdf, position: [0.5, x]}]", "objects[0].position[1]", "number"),
        ("objects: [{urdf: a.urdf, position: [0, 0], scale: -1}]", "objects[0].scale", "> 0"),
        (
            "objects: [{urdf: a.urdf, position: [0, 0], rgba: [2, 0, 0, 1]}]",
            "objects[0].rgba",
            "[0, 1]",
        ),
        ("objects: []\ncamera: {fov: 50}", "camera.fov", "unknown"),
        ("objects: []\ncamera: {width: 0}", "camera.width", "> 0"),
        ("objects: []\nseed: 1.5", "seed", "integer"),
        ("objects: []\nlights: on", "lights", "unknown"),
    ],
)
def test_errors_name_the_file_and_the_field(
    tmp_path: Path, text: str, field: str, problem: str
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_scene(path)
    msg = str(info.value)
    assert str(path) in msg and f"{field}:" in msg and problem in msg


def test_malformed_yaml_and_missing_file_are_config_errors(tmp_path: Path) -> None:
    (tmp_path / "bad.yaml").write_text("objects: [unclosed")
    with pytest.raises(ConfigError, match=r"bad\.yaml: not valid YAML"):
        load_scene(tmp_path / "bad.yaml")
    with pytest.raises(ConfigError, match="cannot read"):
        load_scene(tmp_path / "absent.yaml")


def test_relative_models_resolve_against_the_scene_file(tmp_path: Path) -> None:
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "m.urdf").write_text("<robot name='m'/>")
    (tmp_path / "s.yaml").write_text("objects: [{urdf: models/m.urdf, position: [0.5, 0]}]")
    scene = load_scene(tmp_path / "s.yaml")
    assert scene.resolve_urdf(0) == tmp_path / "models" / "m.urdf"
    missing = Scene(
        (ObjectSpec("nowhere.urdf", (0.5, 0.0)),), source="s.yaml", base_dir=str(tmp_path)
    )
    with pytest.raises(
        ConfigError, match=r"s.yaml: objects\[0\].urdf: model 'nowhere.urdf' not found"
    ):
        missing.resolve_urdf(0)


def test_shipped_scenes_parse() -> None:
    folder = default_scene_path().parent
    names = sorted(p.name for p in folder.glob("*.yaml"))
    assert "default.yaml" in names and len(names) >= 3
    for path in folder.glob("*.yaml"):
        assert load_scene(path).objects
    default = load_scene(default_scene_path())
    assert 3 <= len(default.objects) <= 4
    assert all(o.rgba is not None for o in default.objects)


def test_yaml_round_trip() -> None:
    scene = load_scene(default_scene_path())
    again = scene_from_yaml(scene_to_yaml(scene))
    assert again.objects == scene.objects and again.camera == scene.camera
    assert again.name == scene.name and again.seed == scene.seed


def test_a_tilt_is_read_normalised_written_back_and_checked() -> None:
    text = "objects: [{urdf: a.urdf, position: [0.5, 0], yaw_deg: 10, tilt_xyzw: [1, 0, 0, 1]}]"
    (obj,) = scene_from_yaml(text).objects
    assert obj.tilt_xyzw == pytest.approx((2**-0.5, 0.0, 0.0, 2**-0.5))
    again = scene_from_yaml(scene_to_yaml(Scene((obj,))))
    assert again.objects[0].tilt_xyzw == pytest.approx(obj.tilt_xyzw)
    assert (
        scene_from_yaml("objects: [{urdf: a.urdf, position: [0.5, 0]}]").objects[0].tilt_xyzw
        is None
    )
    with pytest.raises(ConfigError, match=r"objects\[0\]\.tilt_xyzw: must be a non-zero"):
        scene_from_yaml("objects: [{urdf: a.urdf, position: [0, 0], tilt_xyzw: [0, 0, 0, 0]}]")
    with pytest.raises(ConfigError, match=r"objects\[0\]\.tilt_xyzw: must be a list of 4"):
        scene_from_yaml("objects: [{urdf: a.urdf, position: [0, 0], tilt_xyzw: [0, 0, 1]}]")


def _touching_pairs(scene: Scene, gap_m: float) -> int:
    import numpy as np

    pts = np.array([o.position for o in scene.objects])
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    return int((d[np.triu_indices(len(pts), 1)] < gap_m).sum())


def test_random_scene_is_seeded_in_view_close_and_round_trips(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setenv("INTERSEG_DATA", str(tmp_path / "no-data"))  # pybullet_data only
    with caplog.at_level(logging.WARNING, logger="sim.random_scenes"):
        a = random_scene(4, seed=11)
    assert "no YCB models at" in caplog.text and "no-data" in caplog.text
    assert a == random_scene(4, seed=11)
    assert a.objects != random_scene(4, seed=12).objects
    assert len(a.objects) == 4
    for o in a.objects:
        assert o.urdf.startswith("pybullet_data:")
        assert 0.4 <= o.position[0] <= 0.75 and abs(o.position[1]) <= 0.2
    # every object has a neighbour within 2.5 side lengths (touching or a few mm apart)
    assert _touching_pairs(a, 0.13) >= 3
    assert scene_from_yaml(scene_to_yaml(a)).objects == a.objects


@pytest.mark.slow
def test_random_scene_uses_ycb_models_when_given(data_root: Path) -> None:
    scene = random_scene(6, seed=5, models_dir=data_root / "ycb")
    assert any(not o.urdf.startswith("pybullet_data:") for o in scene.objects)
    for i in range(len(scene.objects)):
        assert scene.resolve_urdf(i, data_root / "ycb").is_file()


def test_random_scene_rejects_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="n_objects"):
        random_scene(0, seed=1)
    with pytest.raises(ConfigError, match="does not exist"):
        random_scene(2, seed=1, models_dir=tmp_path / "absent")


HUGE_CAMERA = "camera: {width: 100000, height: 100000}\nobjects: []"


@pytest.mark.parametrize(
    ("text", "field", "problem"),
    [
        (HUGE_CAMERA, "camera.width", "16..4096"),
        ("camera: {width: 4096, height: 4096}\nobjects: []", "camera.height", "pixels"),
        ("camera: {height: 8}\nobjects: []", "camera.height", "16..4096"),
        ("camera: {fov_deg: 170}\nobjects: []", "camera.fov_deg", "[10, 120]"),
        ("camera: {fov_deg: 2}\nobjects: []", "camera.fov_deg", "[10, 120]"),
        ("camera: {position: [.nan, 0, 1]}\nobjects: []", "camera.position[0]", "finite"),
        ("camera: {position: [1.0e+308, 0, 1]}\nobjects: []", "camera.position", "table"),
        ("camera: {target: [0, -1.0e+308, 1]}\nobjects: []", "camera.target", "table"),
        ("camera: {target: [0.0, -0.1, 1.25]}\nobjects: []", "camera.target", "position"),
        ("objects: [{urdf: a.urdf, position: [3.0, 0]}]", "objects[0].position", "table"),
        ("objects: [{urdf: a.urdf, position: [0.5, -1.0e+9]}]", "objects[0].position", "table"),
        ("objects: [{urdf: a.urdf, position: [0.5, 0], mass_kg: -1}]", "objects[0].mass_kg", ""),
        (
            "objects: [{urdf: a.urdf, position: [0.5, 0], mass_kg: 1.0e+6}]",
            "objects[0].mass_kg",
            "",
        ),
        ("objects: [{urdf: a.urdf, position: [0.5, 0], scale: 1.0e+6}]", "objects[0].scale", ""),
        (
            "objects: [{urdf: a.urdf, position: [0.5, 0], yaw_deg: 1.0e+300}]",
            "objects[0].yaw_deg",
            "",
        ),
        ("objects: [{urdf: a.urdf, position: [0.5, 0], rgba: [.nan, 0, 0, 1]}]", "rgba[0]", ""),
        ("objects: []\nseed: -1", "seed", ">= 0"),
        ("objects: []\nseed: 100000000000000000000000", "seed", ""),
        (f"objects: []\nname: {'n' * 1000}", "name", "characters"),
        (f"objects: [{{urdf: {'a' * 5000}, position: [0.5, 0]}}]", "objects[0].urdf", "long"),
        (
            "objects: [" + ", ".join(["{urdf: a.urdf, position: [0.5, 0]}"] * 65) + "]",
            "objects",
            "at most 64",
        ),
    ],
)
def test_values_out_of_physical_bounds_name_the_file_and_the_field(
    tmp_path: Path, text: str, field: str, problem: str
) -> None:
    path = tmp_path / "bounds.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_scene(path)
    msg = str(info.value)
    assert str(path) in msg and f"{field}:" in msg and problem in msg, msg


def test_bounds_accept_the_extremes_they_name() -> None:
    cam = "camera: {width: 4096, height: 2160, fov_deg: 120}"
    obj = "{urdf: a.urdf, position: [1.1, -0.7], mass_kg: 10, scale: 10, yaw_deg: -360}"
    scene = scene_from_yaml(f"{cam}\nseed: 0\nobjects: [{obj}]")
    assert (scene.camera.width, scene.camera.height) == (4096, 2160)


def test_a_huge_tilt_is_normalised_not_turned_to_zero() -> None:
    text = "objects: [{urdf: a.urdf, position: [0.5, 0], tilt_xyzw: [1.0e+308, 0, 0, 1.0e+308]}]"
    (obj,) = scene_from_yaml(text).objects
    assert obj.tilt_xyzw == pytest.approx((2**-0.5, 0.0, 0.0, 2**-0.5))


@pytest.mark.slow
def test_deeply_nested_yaml_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="<string>: "):
        scene_from_yaml("objects: " + "[" * 100_000 + "]" * 100_000)


def test_scenes_built_in_code_are_checked_too() -> None:
    from dataclasses import replace

    from sim.scene_file import validate_scene

    good = load_scene(default_scene_path())
    validate_scene(good)
    huge = replace(good, camera=CameraSpec(width=100_000, height=100_000))
    with pytest.raises(ConfigError, match=r"camera\.width: "):
        validate_scene(huge)
    off = replace(good, objects=(ObjectSpec("pybullet_data:cube_small.urdf", (5.0, 0.0)),))
    with pytest.raises(ConfigError, match=r"objects\[0\]\.position: "):
        validate_scene(off)
    heavy = replace(good, objects=(ObjectSpec("a.urdf", (0.5, 0.0), mass_kg=float("nan")),))
    with pytest.raises(ConfigError, match=r"objects\[0\]\.mass_kg: "):
        validate_scene(heavy)


def test_a_model_path_the_system_cannot_stat_is_a_config_error() -> None:
    scene = Scene((ObjectSpec("a" * 300 + ".urdf", (0.5, 0.0)),), source="s.yaml")
    with pytest.raises(ConfigError, match=r"s\.yaml: objects\[0\]\.urdf: "):
        scene.resolve_urdf(0)
