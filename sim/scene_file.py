"""Scene files: YAML text in (:func:`load_scene`, :func:`scene_from_yaml`), checked against
physical bounds (:func:`validate_scene`), and out again (:func:`scene_to_yaml`). The format
is described in :mod:`sim.scene`; errors are :class:`bus.errors.ConfigError` naming the file,
the field and the problem."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bus.errors import ConfigError
from bus.messages import MAX_SCENE_YAML_CHARS, unit_quaternions
from sim.scene import TABLE_TOP_XY_M, TABLE_TOP_Z_M, CameraSpec, ObjectSpec, Scene

_SCENE_FIELDS = {"name", "seed", "camera", "objects"}
_CAMERA_FIELDS = {"position", "target", "fov_deg", "width", "height"}
_OBJECT_FIELDS = {"urdf", "position", "yaw_deg", "scale", "rgba", "mass_kg", "tilt_xyzw"}

#: Most objects in a scene: the table holds a few dozen tabletop objects, and each costs a
#: model load on every reset.
MAX_OBJECTS = 64
#: Camera image width and height, pixels: 16 is the smallest image worth segmenting, 4096 the
#: widest 4K sensor.
CAMERA_SIDE_PX = (16, 4096)
#: Most pixels of a camera image, a 4K (4096 x 2160) sensor: one twin capture of it takes about
#: 5 s and 1 GB.
CAMERA_MAX_PIXELS = 4096 * 2160
#: Vertical field of view, degrees: 10 sees 0.2 m of table from the default head; beyond 120 a
#: pinhole stretches its edge pixels more than 4 times (1 / cos^2 60), a fisheye's job.
CAMERA_FOV_DEG = (10.0, 120.0)
#: Farthest a camera position or target may be from the centre of the table top, metres: from
#: 3 m a 5 cm object spans 7 pixels of a 640 x 480, 58-degree image.
CAMERA_MAX_DISTANCE_M = 3.0
#: Nearest a camera target may be to the camera, metres: closer, millimetre errors set the view.
CAMERA_MIN_LOOK_M = 0.01
#: Object scale: 0.001 turns a millimetre mesh into metres; 10 makes pybullet's 5 cm cube 0.5 m,
#: larger than the arm can push.
OBJECT_SCALE = (0.001, 10.0)
#: Object mass, kg: from a gram (a YCB die is 5 g) to 10 kg, which needs 39 N to slide on
#: friction 0.4, more than the hardest push (30 N).
OBJECT_MASS_KG = (0.001, 10.0)
#: Largest |yaw_deg|: a turn either way says every yaw; more is a unit mix-up.
MAX_YAW_DEG = 360.0
#: Largest seed: 32 bits, what every random generator here takes.
MAX_SEED = 2**32 - 1
#: Longest scene name, characters (it titles reports).
MAX_NAME_CHARS = 200
#: Longest model reference, characters: Linux's PATH_MAX (4096 with the terminating NUL).
MAX_URDF_CHARS = 4095


def _table_centre() -> np.ndarray:
    x0, x1, y0, y1 = TABLE_TOP_XY_M
    return np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0, TABLE_TOP_Z_M])


def _camera_point_problem(point: Any) -> str:
    """Why ``point`` (3,) metres, world frame, cannot place a camera or its target ("": it can)."""
    pt = np.asarray(point, dtype=np.float64)
    if pt.shape != (3,) or not np.all(np.isfinite(pt)):
        return f"must be 3 finite numbers, got {pt.tolist()}"
    offset = pt - _table_centre()
    if np.max(np.abs(offset)) > CAMERA_MAX_DISTANCE_M or (
        float(np.linalg.norm(offset)) > CAMERA_MAX_DISTANCE_M
    ):
        shown, centre = (", ".join(f"{v:.4g}" for v in a) for a in (pt, _table_centre()))
        return (
            f"[{shown}] is too far from the table: more than {CAMERA_MAX_DISTANCE_M:g} m "
            f"from the centre of its top [{centre}]"
        )
    return ""


def look_at_problem(eye: Any, target: Any) -> str:
    """Why a camera at ``eye`` cannot look at ``target`` ("" when it can).

    Both are (3,) metres, world frame; the target must be finite, within
    :data:`CAMERA_MAX_DISTANCE_M` of the table top's centre and at least
    :data:`CAMERA_MIN_LOOK_M` from the eye.
    """
    problem = _camera_point_problem(target)
    if problem:
        return problem
    gap = float(np.linalg.norm(np.asarray(target, np.float64) - np.asarray(eye, np.float64)))
    if not gap >= CAMERA_MIN_LOOK_M:
        return f"is {gap:.3g} m from the camera position (must be at least {CAMERA_MIN_LOOK_M:g} m)"
    return ""


def _fail(source: str, where: str, problem: str) -> ConfigError:
    return ConfigError(f"{source}: {where}: {problem}")


def _check_keys(source: str, where: str, data: Mapping[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(map(str, data)) - allowed)
    if unknown:
        raise _fail(
            source,
            f"{where}.{unknown[0]}" if where else unknown[0],
            f"unknown field (allowed: {', '.join(sorted(allowed))})",
        )


def _number(source: str, where: str, value: Any, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(source, where, f"must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise _fail(source, where, f"must be finite, got {value!r}")
    if positive and out <= 0:
        raise _fail(source, where, f"must be > 0, got {value!r}")
    return out


def _integer(source: str, where: str, value: Any, *, positive: bool = False) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(source, where, f"must be an integer, got {value!r}")
    if positive and value <= 0:
        raise _fail(source, where, f"must be > 0, got {value!r}")
    return int(value)


def _vector(source: str, where: str, value: Any, n: int) -> tuple[float, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != n:
        raise _fail(source, where, f"must be a list of {n} numbers, got {value!r:.80}")
    return tuple(_number(source, f"{where}[{i}]", v) for i, v in enumerate(value))


def _in_range(source: str, where: str, value: Any, bounds: tuple[float, float], unit: str) -> None:
    lo, hi = bounds
    if not lo <= value <= hi:  # NaN fails too
        raise _fail(source, where, f"must be in [{lo:g}, {hi:g}]{unit}, got {value!r}")


def _unit_quaternion(source: str, where: str, q: Any) -> tuple[float, float, float, float]:
    try:
        (unit,) = unit_quaternions(where, np.asarray(q, dtype=np.float64).reshape(1, 4))
    except ValueError as exc:
        raise _fail(source, where, f"must be a non-zero quaternion, got {list(q)}") from exc
    x, y, z, w = (float(v) for v in unit)
    return (x, y, z, w)


def check_camera(spec: CameraSpec, source: str = "<camera>") -> None:
    """Check a camera against the bounds of a head at the twin's table.

    Raises:
        ConfigError: naming ``source``, the ``camera.*`` field and the problem.
    """
    lo, hi = CAMERA_SIDE_PX
    for key in ("width", "height"):
        n = getattr(spec, key)
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not lo <= n <= hi:
            raise _fail(
                source, f"camera.{key}", f"must be an integer in {lo}..{hi} pixels, got {n!r}"
            )
    if spec.width * spec.height > CAMERA_MAX_PIXELS:
        raise _fail(
            source,
            "camera.height",
            f"{spec.width} x {spec.height} pixels is more than a 4K sensor "
            f"({CAMERA_MAX_PIXELS} pixels)",
        )
    _in_range(source, "camera.fov_deg", spec.fov_deg, CAMERA_FOV_DEG, " degrees")
    for key in ("position", "target"):
        problem = _camera_point_problem(getattr(spec, key))
        if problem:
            raise _fail(source, f"camera.{key}", problem)
    problem = look_at_problem(spec.position, spec.target)
    if problem:
        raise _fail(source, "camera.target", problem)


def _check_object(source: str, i: int, obj: ObjectSpec) -> None:
    """Check one object against the table and the bounds of tabletop objects."""
    where = f"objects[{i}]"
    if not isinstance(obj.urdf, str) or not obj.urdf.strip() or "\x00" in obj.urdf:
        raise _fail(source, f"{where}.urdf", f"must be a non-empty string, got {obj.urdf!r:.80}")
    if len(obj.urdf) > MAX_URDF_CHARS:
        raise _fail(
            source,
            f"{where}.urdf",
            f"is too long ({len(obj.urdf)} characters, at most {MAX_URDF_CHARS})",
        )
    x0, x1, y0, y1 = TABLE_TOP_XY_M
    x, y = obj.position
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise _fail(
            source,
            f"{where}.position",
            f"{[x, y]} is off the table top (x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}] m)",
        )
    _in_range(source, f"{where}.yaw_deg", obj.yaw_deg, (-MAX_YAW_DEG, MAX_YAW_DEG), " degrees")
    _in_range(source, f"{where}.scale", obj.scale, OBJECT_SCALE, "")
    if obj.rgba is not None and (len(obj.rgba) != 4 or any(not 0.0 <= c <= 1.0 for c in obj.rgba)):
        raise _fail(source, f"{where}.rgba", f"values must be in [0, 1], got {list(obj.rgba)}")
    if obj.mass_kg is not None:
        _in_range(source, f"{where}.mass_kg", obj.mass_kg, OBJECT_MASS_KG, " kg")
    if obj.tilt_xyzw is not None:
        _unit_quaternion(source, f"{where}.tilt_xyzw", obj.tilt_xyzw)


def _check_scene_fields(source: str, name: Any, seed: Any, n_objects: int) -> None:
    if n_objects > MAX_OBJECTS:
        raise _fail(source, "objects", f"must hold at most {MAX_OBJECTS} objects, got {n_objects}")
    if not isinstance(name, str):
        raise _fail(source, "name", f"must be a string, got {name!r:.80}")
    if len(name) > MAX_NAME_CHARS:
        raise _fail(source, "name", f"must be at most {MAX_NAME_CHARS} characters, got {len(name)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise _fail(source, "seed", f"must be an integer, got {seed!r:.80}")
    if not 0 <= seed <= MAX_SEED:
        raise _fail(source, "seed", f"must be >= 0 and < 2**32, got {seed}")


def validate_scene(scene: Scene) -> None:
    """Check every field of a scene against the bounds above.

    Parsing checks the types, then calls it; :class:`sim.twin.Twin` calls it on every scene it
    is given, parsed or built in code.

    Raises:
        ConfigError: naming ``scene.source``, the field and the problem.
    """
    source = scene.source
    _check_scene_fields(source, scene.name, scene.seed, len(scene.objects))
    check_camera(scene.camera, source)
    for i, obj in enumerate(scene.objects):
        _check_object(source, i, obj)


def _parse_camera(source: str, data: Any) -> CameraSpec:
    if not isinstance(data, Mapping):
        raise _fail(source, "camera", f"must be a mapping, got {data!r:.80}")
    _check_keys(source, "camera", data, _CAMERA_FIELDS)
    cam = CameraSpec()
    kw: dict[str, Any] = {}
    if "position" in data:
        kw["position"] = _vector(source, "camera.position", data["position"], 3)
    if "target" in data:
        kw["target"] = _vector(source, "camera.target", data["target"], 3)
    if "fov_deg" in data:
        kw["fov_deg"] = _number(source, "camera.fov_deg", data["fov_deg"], positive=True)
    for key in ("width", "height"):
        if key in data:
            kw[key] = _integer(source, f"camera.{key}", data[key], positive=True)
    return replace(cam, **kw)


def _parse_object(source: str, i: int, data: Any) -> ObjectSpec:
    where = f"objects[{i}]"
    if not isinstance(data, Mapping):
        raise _fail(source, where, f"must be a mapping, got {data!r:.80}")
    _check_keys(source, where, data, _OBJECT_FIELDS)
    for key in ("urdf", "position"):
        if key not in data:
            raise _fail(source, f"{where}.{key}", "missing (required)")
    urdf = data["urdf"]
    if not isinstance(urdf, str) or not urdf.strip():
        raise _fail(source, f"{where}.urdf", f"must be a non-empty string, got {urdf!r:.80}")
    pos = _vector(source, f"{where}.position", data["position"], 2)
    kw: dict[str, Any] = {}
    if "yaw_deg" in data:
        kw["yaw_deg"] = _number(source, f"{where}.yaw_deg", data["yaw_deg"])
    if "scale" in data:
        kw["scale"] = _number(source, f"{where}.scale", data["scale"], positive=True)
    if data.get("rgba") is not None:
        kw["rgba"] = _vector(source, f"{where}.rgba", data["rgba"], 4)
    if data.get("mass_kg") is not None:
        kw["mass_kg"] = _number(source, f"{where}.mass_kg", data["mass_kg"], positive=True)
    if data.get("tilt_xyzw") is not None:
        q = _vector(source, f"{where}.tilt_xyzw", data["tilt_xyzw"], 4)
        kw["tilt_xyzw"] = _unit_quaternion(source, f"{where}.tilt_xyzw", q)
    return ObjectSpec(urdf=urdf.strip(), position=(pos[0], pos[1]), **kw)


def parse_scene(data: Any, source: str = "<scene>", base_dir: str = "") -> Scene:
    """Build a :class:`Scene` from parsed YAML (a mapping).

    Args:
        data: the parsed document.
        source: the file name (or ``<string>``) used in error messages.
        base_dir: folder relative model paths are resolved against.

    Raises:
        ConfigError: naming ``source``, the field and the problem.
    """
    if not isinstance(data, Mapping):
        raise _fail(source, "<top>", f"must be a mapping of scene fields, got {data!r}")
    _check_keys(source, "", data, _SCENE_FIELDS)
    if "objects" not in data:
        raise _fail(source, "objects", "missing (required)")
    objs = data["objects"]
    if not isinstance(objs, Sequence) or isinstance(objs, str):
        raise _fail(source, "objects", f"must be a list, got {objs!r:.80}")
    if len(objs) > MAX_OBJECTS:
        raise _fail(source, "objects", f"must hold at most {MAX_OBJECTS} objects, got {len(objs)}")
    objects = tuple(_parse_object(source, i, o) for i, o in enumerate(objs))
    kw: dict[str, Any] = {}
    if "name" in data:
        if not isinstance(data["name"], str):
            raise _fail(source, "name", f"must be a string, got {data['name']!r}")
        kw["name"] = data["name"]
    if "seed" in data:
        kw["seed"] = _integer(source, "seed", data["seed"])
    if "camera" in data:
        kw["camera"] = _parse_camera(source, data["camera"])
    scene = Scene(objects=objects, base_dir=base_dir, source=source, **kw)
    validate_scene(scene)
    return scene


def scene_from_yaml(text: str, source: str = "<string>", base_dir: str = "") -> Scene:
    """Parse a scene from YAML text.

    Raises:
        ConfigError: malformed YAML, a text longer than ``MAX_SCENE_YAML_CHARS``, nesting too
            deep to parse, or an invalid field.
    """
    if len(text) > MAX_SCENE_YAML_CHARS:
        raise ConfigError(
            f"{source}: a scene must be at most {MAX_SCENE_YAML_CHARS} characters, got {len(text)}"
        )
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: not valid YAML: {exc}") from exc
    except RecursionError as exc:
        raise ConfigError(f"{source}: nested too deeply to be a scene") from exc
    return parse_scene(data, source=source, base_dir=base_dir)


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a scene file; relative model paths resolve against its folder.

    Raises:
        ConfigError: the file is missing, unreadable or invalid.
    """
    p = Path(path)
    try:
        with p.open(encoding="utf-8") as f:
            text = f.read(MAX_SCENE_YAML_CHARS + 1)  # one more: too long is an error, not cut
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read scene file: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not a UTF-8 text file: {exc}") from exc
    return scene_from_yaml(text, source=str(p), base_dir=str(p.resolve().parent))


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """The scene as plain YAML-ready data (the inverse of :func:`parse_scene`)."""
    objects: list[dict[str, Any]] = []
    for o in scene.objects:
        d: dict[str, Any] = {
            "urdf": o.urdf,
            "position": [round(float(v), 4) for v in o.position],
            "yaw_deg": round(float(o.yaw_deg), 2),
            "scale": round(float(o.scale), 4),
        }
        if o.rgba is not None:
            d["rgba"] = [round(float(v), 3) for v in o.rgba]
        if o.mass_kg is not None:
            d["mass_kg"] = round(float(o.mass_kg), 4)
        if o.tilt_xyzw is not None:
            d["tilt_xyzw"] = [round(float(v), 6) for v in o.tilt_xyzw]
        objects.append(d)
    cam = scene.camera
    return {
        "name": scene.name,
        "seed": int(scene.seed),
        "camera": {
            "position": [float(v) for v in cam.position],
            "target": [float(v) for v in cam.target],
            "fov_deg": float(cam.fov_deg),
            "width": int(cam.width),
            "height": int(cam.height),
        },
        "objects": objects,
    }


def scene_to_yaml(scene: Scene) -> str:
    """The scene as YAML text that :func:`scene_from_yaml` reads back."""
    return yaml.safe_dump(scene_to_dict(scene), sort_keys=False, default_flow_style=None)
