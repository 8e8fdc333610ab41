"""Random scenes from a folder of URDFs nothing in the code knows: sizes, colours, gaps, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from behaviours.cli import main
from bus.errors import ConfigError
from sim.models import inspect_model
from sim.random_scenes import random_scene, rect_corners, rects_overlap
from sim.scene import VISIBLE_REGION_XY_M, ObjectSpec
from sim.scene_file import load_scene, scene_from_yaml, scene_to_yaml

_INERTIAL = (
    '<inertial><mass value="{m}"/>'
    '<inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>'
)


def urdf(geometry: str, colour: str = "", offset_x_m: float = 0.0, mass_kg: float = 0.2) -> str:
    """A one-link URDF of ``geometry`` (collision and visual), optionally coloured and with
    the geometry off the link's origin along x."""
    origin = f'<origin xyz="{offset_x_m} 0 0"/>'
    material = f'<material name="c"><color rgba="{colour}"/></material>' if colour else ""
    return (
        f'<?xml version="1.0"?><robot name="m"><link name="base">{_INERTIAL.format(m=mass_kg)}'
        f"<visual>{origin}<geometry>{geometry}</geometry>{material}</visual>"
        f"<collision>{origin}<geometry>{geometry}</geometry></collision></link></robot>"
    )


def write_models(folder: Path) -> Path:
    """A plain box, a red cylinder and a box whose geometry sits 5 cm off its origin."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "plain_box.urdf").write_text(urdf('<box size="0.07 0.045 0.05"/>'))
    (folder / "red_tin.urdf").write_text(
        urdf('<cylinder radius="0.03" length="0.08"/>', colour="0.8 0.2 0.2 1")
    )
    (folder / "off_centre.urdf").write_text(urdf('<box size="0.05 0.05 0.06"/>', offset_x_m=0.05))
    return folder


def footprint(o: ObjectSpec) -> np.ndarray:
    """The (4, 2) corners of an object's footprint as the twin will place it, metres."""
    info = inspect_model(o.urdf)
    yaw = math.radians(o.yaw_deg)
    (ox, oy), (hx, hy) = info.centre_xy, info.half_extents_xy
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = o.position
    return rect_corners(px + c * ox - s * oy, py + s * ox + c * oy, hx, hy, yaw)


def test_models_are_read_from_the_files(tmp_path: Path) -> None:
    folder = write_models(tmp_path / "m")
    box = inspect_model(folder / "plain_box.urdf")
    assert box.half_extents_xy == pytest.approx((0.035, 0.0225), abs=1e-3)
    assert box.centre_xy == pytest.approx((0.0, 0.0), abs=1e-6) and not box.own_looks
    assert inspect_model(folder / "red_tin.urdf").own_looks
    assert inspect_model(folder / "off_centre.urdf").centre_xy[0] == pytest.approx(0.05, abs=1e-3)


def test_a_folder_it_has_never_seen_gives_scenes_of_its_models(tmp_path: Path) -> None:
    folder = write_models(tmp_path / "m")
    names = {"plain_box", "red_tin", "off_centre"}
    for seed in range(6):
        scene = random_scene(5, seed, folder, gap_m=(0.0, 0.008))
        assert scene == random_scene(5, seed, folder, gap_m=(0.0, 0.008))
        stems = [Path(o.urdf).stem for o in scene.objects]
        assert set(stems) <= names and set(stems[:3]) == names  # each once, then again
        assert all(Path(o.urdf).is_absolute() for o in scene.objects)
        for o in scene.objects:
            assert o.scale == 1.0 and o.mass_kg is None
            # the model without looks of its own gets a colour; the red one keeps its own
            assert (o.rgba is not None) == (Path(o.urdf).stem != "red_tin")
        x0, x1, y0, y1 = VISIBLE_REGION_XY_M
        corners = [footprint(o) for o in scene.objects]
        for k, ck in enumerate(corners):
            centre = ck.mean(axis=0)
            assert x0 <= centre[0] <= x1 and y0 <= centre[1] <= y1
            for cj in corners[:k]:  # real footprints (off-centre one included) are apart
                assert not rects_overlap(ck, cj, 0.0005)
        again = scene_from_yaml(scene_to_yaml(scene))
        assert again.objects == scene.objects


def test_the_gap_sets_how_far_apart_objects_are(tmp_path: Path) -> None:
    folder = write_models(tmp_path / "m")
    for seed in range(5):
        scene = random_scene(4, seed, folder, gap_m=(0.02, 0.04))
        corners = [footprint(o) for o in scene.objects]
        for k in range(1, len(corners)):
            others = corners[:k]
            # put against an earlier one 2-4 cm (+ 2 mm clearance) away, no closer to any
            assert any(rects_overlap(corners[k], c, 0.046) for c in others)
            assert not any(rects_overlap(corners[k], c, 0.019) for c in others)
    with pytest.raises(ConfigError, match="gap"):
        random_scene(2, 1, folder, gap_m=(0.03, 0.01))


def test_no_usable_model_is_an_error_naming_the_folder(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.txt").write_text("no models here")
    with pytest.raises(ConfigError, match=f"no URDF models.*{empty}"):
        random_scene(2, 1, empty)
    huge = tmp_path / "huge"
    huge.mkdir()
    (huge / "table.urdf").write_text(urdf('<box size="1.2 0.8 0.7"/>'))
    with pytest.raises(ConfigError, match=f"no usable model in {huge}.*table.urdf.*does not fit"):
        random_scene(2, 1, huge)
    with pytest.raises(ConfigError, match="does not exist"):
        random_scene(2, 1, tmp_path / "absent")


def test_a_urdf_that_fails_to_load_is_an_error_naming_it(tmp_path: Path) -> None:
    folder = write_models(tmp_path / "m")
    broken = folder / "zz_broken.urdf"
    broken.write_text("<robot name='x'><link name='a'><visual><geometry><mesh filename='no.obj'/>")
    with pytest.raises(ConfigError, match=f"{broken}.*failed to load"):
        random_scene(2, 1, folder)
    broken.unlink()
    dangling = folder / "zz_dangling.urdf"
    dangling.symlink_to(tmp_path / "nowhere.urdf")
    with pytest.raises(ConfigError, match=f"{dangling} is a link to nothing"):
        random_scene(2, 1, folder)


def test_the_cli_takes_a_folder_and_a_gap(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    folder = write_models(tmp_path / "m")
    out = tmp_path / "s.yaml"
    args = ["scene", "random", "--models", str(folder), "--objects", "3", "--seed", "2"]
    assert main([*args, "--gap-cm", "1", "3", "--out", str(out)]) == 0
    scene = load_scene(out)
    assert {Path(o.urdf).stem for o in scene.objects} == {"plain_box", "red_tin", "off_centre"}
    assert scene.objects == random_scene(3, 2, folder, gap_m=(0.01, 0.03)).objects
    capfd.readouterr()
    (folder / "broken.urdf").write_text("<robot")
    assert main(args) == 2
    assert str(folder / "broken.urdf") in capfd.readouterr().err
