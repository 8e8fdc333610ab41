"""Scene files of the twin: YAML in, frozen dataclasses out, and random hard-case scenes.

A scene file looks like this (every field but ``objects`` has a default; inside an object
``urdf`` and ``position`` are required)::

    name: two-boxes
    seed: 7
    camera: {position: [0.0, -0.1, 1.25], target: [0.55, 0.0, 0.62], fov_deg: 58,
             width: 640, height: 480}
    objects:
      - urdf: pybullet_data:cube_small.urdf   # or ycb:NAME, or a path relative to the file
        position: [0.55, 0.05]                # x, y on the table, metres (z: dropped onto it)
        yaw_deg: 30
        tilt_xyzw: [0.707, 0.0, 0.0, 0.707]   # optional: lying on its side (before the yaw)
        scale: 1.5
        rgba: [0.9, 0.1, 0.1, 1.0]            # optional recolour
        mass_kg: 0.3                          # optional

Model references:

- ``pybullet_data:NAME`` — a URDF shipped with pybullet (``pybullet_data.getDataPath()``).
- ``ycb:NAME`` — ``<models dir>/NAME.urdf`` where the models dir is ``$INTERSEG_DATA/ycb``
  (default ``<repo>/../shared/data/ycb``).
- anything else — a path, relative to the scene file's folder unless absolute.

Every value is checked against physical bounds (the constants of the parsing section: an
image no larger than a 4K sensor, objects on the table, masses and scales of tabletop objects,
a camera near the table). Errors are :class:`bus.errors.ConfigError` naming the file, the field
and the problem.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import math
import os
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bus.errors import ConfigError
from bus.messages import MAX_SCENE_YAML_CHARS, unit_quaternions

log = logging.getLogger(__name__)

PYBULLET_DATA_PREFIX = "pybullet_data:"
YCB_PREFIX = "ycb:"

#: Height of the twin's table top above the floor, metres (world z).
TABLE_TOP_Z_M = 0.62
#: The twin's table top, (x_min, x_max, y_min, y_max), metres, world frame: 1.35 x 1.4 m with
#: the arm's base near its -x edge.
TABLE_TOP_XY_M = (-0.25, 1.1, -0.7, 0.7)


def default_data_dir() -> Path:
    """The shared data folder: ``$INTERSEG_DATA`` or ``<repo>/../shared/data``."""
    env = os.environ.get("INTERSEG_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parent.parent.parent / "shared" / "data"


@contextlib.contextmanager
def c_stdout_silenced() -> Iterator[None]:
    """Send the C-level stdout to /dev/null meanwhile (pybullet prints loader chatter there).

    Only the file descriptor is redirected, for the duration of a model load; Python's
    ``sys.stdout`` buffer is flushed first so nothing written before is lost.
    """
    fd = 1  # the C library writes to file descriptor 1, whatever sys.stdout is
    sys.stdout.flush()
    try:
        saved = os.dup(fd)
    except OSError:  # no file descriptor 1 at all
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def default_scene_path() -> Path:
    """The scene shipped with the package: ``sim/scenes/default.yaml``."""
    return Path(__file__).resolve().parent / "scenes" / "default.yaml"


def default_models_dir() -> Path:
    """The folder of YCB URDFs (``<data>/ycb``); it may not exist."""
    return default_data_dir() / "ycb"


@dataclass(frozen=True)
class CameraSpec:
    """The head camera of a scene.

    Attributes:
        position: (x, y, z) eye position, metres, world frame.
        target: (x, y, z) point looked at, metres, world frame.
        fov_deg: vertical field of view, degrees.
        width: image width, pixels.
        height: image height, pixels.
    """

    position: tuple[float, float, float] = (0.0, -0.1, 1.25)
    target: tuple[float, float, float] = (0.55, 0.0, TABLE_TOP_Z_M)
    fov_deg: float = 58.0
    width: int = 640
    height: int = 480


@dataclass(frozen=True)
class ObjectSpec:
    """One object on the table.

    Attributes:
        urdf: model reference (``pybullet_data:NAME``, ``ycb:NAME`` or a path).
        position: (x, y) on the table, metres, world frame; z comes from dropping it.
        yaw_deg: rotation about world z, degrees.
        tilt_xyzw: optional unit quaternion (x, y, z, w) of how the model lies before the yaw
            turns it (world orientation ``Rz(yaw) · tilt``); ``None``: upright as modelled.
        scale: uniform scale of the model.
        rgba: optional colour, each in [0, 1]; ``None`` keeps the model's (or picks one for
            an untextured model).
        mass_kg: optional mass; ``None`` uses the known mass or volume × density.
    """

    urdf: str
    position: tuple[float, float]
    yaw_deg: float = 0.0
    scale: float = 1.0
    rgba: tuple[float, float, float, float] | None = None
    mass_kg: float | None = None
    tilt_xyzw: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class Scene:
    """A twin scene.

    Attributes:
        objects: the objects, in label order (label = index + 1).
        name: a human name.
        seed: seeds everything random in the twin.
        camera: the head camera.
        base_dir: folder that relative model paths are resolved against ("" = cwd).
        source: where the scene came from (a file name), for error messages.
    """

    objects: tuple[ObjectSpec, ...]
    name: str = "scene"
    seed: int = 0
    camera: CameraSpec = field(default_factory=CameraSpec)
    base_dir: str = ""
    source: str = "<scene>"

    def resolve_urdf(self, index: int, models_dir: Path | None = None) -> Path:
        """The absolute URDF path of object ``index``.

        Raises:
            ConfigError: the model does not exist or its path cannot be looked up (naming the
                file, object and reference).
        """
        ref = self.objects[index].urdf
        path = resolve_model(ref, self.base_dir, models_dir)
        try:
            found = path.is_file()
        except (OSError, ValueError) as exc:  # a name too long for the file system, a NUL
            raise ConfigError(
                f"{self.source}: objects[{index}].urdf: model {ref!r:.80} cannot be looked up: "
                f"{exc.__class__.__name__}: {exc!s:.120}"
            ) from exc
        if not found:
            raise ConfigError(
                f"{self.source}: objects[{index}].urdf: model {ref!r} not found (looked for {path})"
            )
        return path


def resolve_model(ref: str, base_dir: str = "", models_dir: Path | None = None) -> Path:
    """Turn a model reference into a path (which may not exist)."""
    if ref.startswith(PYBULLET_DATA_PREFIX):
        import pybullet_data

        return Path(pybullet_data.getDataPath()) / ref[len(PYBULLET_DATA_PREFIX) :]
    if ref.startswith(YCB_PREFIX):
        name = ref[len(YCB_PREFIX) :]
        if not name.endswith(".urdf"):
            name += ".urdf"
        return (models_dir or default_models_dir()) / name
    path = Path(ref)
    if not path.is_absolute():
        path = Path(base_dir or os.getcwd()) / path
    return path


# --------------------------------------------------------------------------------------------
# Parsing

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


# --------------------------------------------------------------------------------------------
# Random scenes

#: Distinct, saturated colours for untextured or recoloured objects.
PALETTE: tuple[tuple[float, float, float, float], ...] = (
    (0.85, 0.15, 0.12, 1.0),
    (0.12, 0.45, 0.85, 1.0),
    (0.15, 0.7, 0.25, 1.0),
    (0.95, 0.75, 0.1, 1.0),
    (0.6, 0.2, 0.75, 1.0),
    (0.95, 0.45, 0.1, 1.0),
    (0.1, 0.7, 0.7, 1.0),
    (0.9, 0.4, 0.6, 1.0),
)

# Models for random scenes: reference, scale range, recolour. YCB models are only used
# when the models folder exists; boxes and cans dominate, like the papers' hard cases.
_PYBULLET_POOL: tuple[tuple[str, tuple[float, float]], ...] = (
    ("pybullet_data:cube_small.urdf", (1.2, 2.0)),
    ("pybullet_data:cube_small.urdf", (1.0, 1.6)),
    ("pybullet_data:cube_small.urdf", (1.4, 2.2)),
)
_YCB_POOL: tuple[str, ...] = (
    "004_sugar_box",
    "005_tomato_soup_can",
    "010_potted_meat_can",
    "036_wood_block",
    "061_foam_brick",
    "077_rubiks_cube",
    "026_sponge",
    "025_mug",
    "013_apple",
    "011_banana",
)

#: Region of the table the default camera sees well, (x_min, x_max, y_min, y_max), metres.
VISIBLE_REGION_XY_M = (0.42, 0.72, -0.2, 0.2)


def _rect_corners(cx: float, cy: float, hx: float, hy: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(local @ rot.T + np.array([cx, cy]))


def _rects_overlap(a: np.ndarray, b: np.ndarray, margin_m: float) -> bool:
    """Separating-axis test of two convex quads (4, 2); True when closer than margin."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            axis /= np.linalg.norm(axis)
            pa, pb = a @ axis, b @ axis
            if pa.max() + margin_m <= pb.min() or pb.max() + margin_m <= pa.min():
                return False
    return True


@dataclass(frozen=True)
class ModelInfo:
    """What a random scene reads from a model itself (at scale 1, upright as modelled, yaw 0).

    Attributes:
        urdf: the URDF file.
        half_extents_xy: (x, y) half extents of the axis-aligned bounds of its collision
            geometry (every link), metres.
        centre_xy: (x, y) centre of those bounds relative to the model's origin, metres.
        own_looks: it shows a texture image or a colour other than white of its own; a
            model without either gets a colour in random scenes.
    """

    urdf: Path
    half_extents_xy: tuple[float, float]
    centre_xy: tuple[float, float]
    own_looks: bool


def inspect_model(urdf: str | os.PathLike[str]) -> ModelInfo:
    """Load a model (once per file) in a throw-away DIRECT pybullet client and read it.

    Raises:
        ConfigError: pybullet cannot load the model (naming the file).
    """
    return _inspect_model(str(Path(urdf).resolve()))


@functools.lru_cache(maxsize=256)
def _inspect_model(urdf: str) -> ModelInfo:
    with c_stdout_silenced():
        import pybullet as p
        from pybullet_utils import bullet_client

        client = bullet_client.BulletClient(p.DIRECT)
        try:
            try:
                body = client.loadURDF(urdf)
            except Exception as exc:  # pybullet raises plain `error`
                raise ConfigError(f"model {urdf} failed to load in pybullet: {exc}") from exc
            boxes = [client.getAABB(body, j) for j in range(-1, client.getNumJoints(body))]
            lo = np.min([b[0] for b in boxes], axis=0).astype(np.float64)
            hi = np.max([b[1] for b in boxes], axis=0).astype(np.float64)
            shapes = client.getVisualShapeData(body, flags=p.VISUAL_SHAPE_DATA_TEXTURE_UNIQUE_IDS)
        finally:
            client.disconnect()
    # (…, rgbaColor, textureUniqueId): -1 when no texture image was found
    own_looks = any(
        (len(s) > 8 and int(s[8]) >= 0) or tuple(s[7][:3]) != (1.0, 1.0, 1.0) for s in shapes
    )
    half, centre = (hi - lo) / 2.0, (hi + lo) / 2.0
    return ModelInfo(
        urdf=Path(urdf),
        half_extents_xy=(float(half[0]), float(half[1])),
        centre_xy=(float(centre[0]), float(centre[1])),
        own_looks=own_looks,
    )


def model_half_extents_xy(urdf: Path, scale: float) -> tuple[float, float]:
    """Half extents (x, y) of a model's AABB at yaw 0, metres (see :func:`inspect_model`).

    Raises:
        ConfigError: pybullet cannot load the model.
    """
    hx, hy = inspect_model(urdf).half_extents_xy
    return (hx * scale, hy * scale)


#: A model narrower than this across its footprint, metres, is left out of random scenes:
#: the default camera sees it as a few pixels (about 1.3 mm per pixel on the table).
MIN_FOOTPRINT_M = 0.01


def _unusable(info: ModelInfo) -> str:
    """Why a model cannot be placed in a random scene ("" when it can)."""
    hx, hy = info.half_extents_xy
    x0, x1, y0, y1 = VISIBLE_REGION_XY_M
    if 2 * min(hx, hy) < MIN_FOOTPRINT_M:
        return (
            f"footprint {2 * hx:.3f} x {2 * hy:.3f} m (of its collision geometry) is under "
            f"{MIN_FOOTPRINT_M} m across"
        )
    if 2 * math.hypot(hx, hy) > min(x1 - x0, y1 - y0):
        return (
            f"footprint {2 * hx:.3f} x {2 * hy:.3f} m does not fit, turned, in the "
            f"{x1 - x0:.2f} x {y1 - y0:.2f} m region the camera sees"
        )
    return ""


def models_in(models_dir: str | os.PathLike[str]) -> list[ModelInfo]:
    """Every usable model (``*.urdf``) directly in a folder, in file-name order.

    Each file is loaded (:func:`inspect_model`); models too small to see or too large for the
    camera's view are left out with a warning.

    Raises:
        ConfigError: the folder is missing or holds no URDF, a URDF fails to load (naming
            the file), or no model is usable (naming the folder and why).
    """
    folder = Path(models_dir)
    if not folder.is_dir():
        raise ConfigError(f"random scene: models dir {folder} does not exist")
    files = sorted(f for f in folder.glob("*.urdf") if f.is_file())
    if not files:
        raise ConfigError(f"random scene: no URDF models (*.urdf) in {folder}")
    usable: list[ModelInfo] = []
    reasons: list[str] = []
    for f in files:
        try:
            info = inspect_model(f)
        except ConfigError as exc:
            raise ConfigError(f"random scene: {exc}") from exc
        why = _unusable(info)
        if why:
            log.warning("random scene: %s left out: %s", f, why)
            reasons.append(f"{f.name}: {why}")
        else:
            usable.append(info)
    if not usable:
        raise ConfigError(f"random scene: no usable model in {folder} ({'; '.join(reasons)})")
    return usable


@functools.cache
def _warn_no_models(where: Path) -> None:
    """Say once that random scenes fall back to pybullet_data cubes."""
    log.warning(
        "no YCB models at %s: random scenes use pybullet_data cubes only "
        "(set INTERSEG_DATA to the data folder or pass --models)",
        where,
    )


@dataclass(frozen=True)
class _Candidate:
    """A model a random scene may place: reference, footprint, scales, recolour."""

    ref: str
    info: ModelInfo
    scale_range: tuple[float, float]
    recolour: bool


def _folder_pool(folder: Path) -> list[_Candidate]:
    """Every usable model of ``folder`` as modelled (scale 1); those without looks of their
    own are recoloured. References are ``ycb:NAME`` in the default models folder (a scene
    file that works on any machine with the data), absolute paths elsewhere."""
    is_default = folder.resolve() == default_models_dir().resolve()
    return [
        _Candidate(
            f"{YCB_PREFIX}{info.urdf.stem}" if is_default else str(info.urdf),
            info,
            (1.0, 1.0),
            not info.own_looks,
        )
        for info in models_in(folder)
    ]


def _development_pool(mdir: Path | None) -> list[_Candidate]:
    """The development mix: pybullet_data cubes (recoloured) and, when the models folder
    exists, a set of its boxes and cans. Footprints are taken as centred on each model's
    origin, so that these scenes stay as they were generated before."""
    refs: list[tuple[str, tuple[float, float]]] = list(_PYBULLET_POOL)
    if mdir is not None:
        refs += [
            (f"{YCB_PREFIX}{n}", (1.0, 1.0)) for n in _YCB_POOL if (mdir / f"{n}.urdf").is_file()
        ]
    out = []
    for ref, scales in refs:
        info = inspect_model(resolve_model(ref, "", mdir))
        out.append(
            _Candidate(
                ref,
                replace(info, centre_xy=(0.0, 0.0)),
                scales,
                ref.startswith(PYBULLET_DATA_PREFIX),
            )
        )
    return out


#: Default range of the gap between an object and the one it is put against, metres.
DEFAULT_GAP_M = (0.0, 0.008)


def random_scene(
    n_objects: int,
    seed: int,
    models_dir: str | os.PathLike[str] | None = None,
    camera: CameraSpec | None = None,
    gap_m: tuple[float, float] = DEFAULT_GAP_M,
) -> Scene:
    """A random scene of ``n_objects`` touching or nearly touching objects in view.

    The first object is placed in the camera's view; each next one is put against a random
    earlier one (side by side, aligned within a few degrees, ``gap_m`` apart), the hard case
    of the papers; placements that would overlap anything are retried. Footprints are the
    models' own bounds (:func:`inspect_model`).

    With ``models_dir``, every usable URDF directly in it is a candidate (see
    :func:`models_in`), as modelled (scale 1), each used once before any is used twice; a
    model without a texture or colour of its own gets a colour of :data:`PALETTE`, and the
    twin gives a model without a real mass one from its volume. Without it, the development
    mix: pybullet_data cubes and, when the default models folder exists, some of its boxes
    and cans.

    Args:
        n_objects: how many objects (1–12).
        seed: random seed; the same seed gives the same scene.
        models_dir: folder of URDFs; ``None`` for the development mix.
        camera: the camera; ``None`` for the default.
        gap_m: (min, max) gap between an object and the one it is put against, metres,
            drawn uniformly; 0 ≤ min ≤ max ≤ 0.1.

    Raises:
        ConfigError: bad ``n_objects`` or ``gap_m``, a missing or unusable ``models_dir`` or
            a model in it that fails to load (see :func:`models_in`); :class:`NoLayout`: no
            placement found for this seed.
    """
    if not 1 <= n_objects <= 12:
        raise ConfigError(f"random scene: n_objects must be in 1..12, got {n_objects}")
    gap_lo, gap_hi = (float(g) for g in gap_m)
    if not 0.0 <= gap_lo <= gap_hi <= 0.1:
        raise ConfigError(
            f"random scene: the gap must be 0 <= min <= max <= 0.1 m, got {gap_lo}..{gap_hi}"
        )
    rng = np.random.default_rng(seed)
    if models_dir is not None:
        pool = _folder_pool(Path(models_dir))
    else:
        mdir = default_models_dir() if default_models_dir().is_dir() else None
        if mdir is None:
            _warn_no_models(default_models_dir())
        pool = _development_pool(mdir)
    try:
        objects = _place(pool, n_objects, rng, (gap_lo, gap_hi), once_each=models_dir is not None)
    except _NoPlace as exc:
        raise NoLayout(
            f"random scene: no free place for object {exc.k} of {n_objects} (seed {seed})"
        ) from None
    return Scene(
        objects=objects,
        name=f"random-{n_objects}-seed{seed}",
        seed=seed,
        camera=camera or CameraSpec(),
        source=f"<random scene seed {seed}>",
    )


class NoLayout(ConfigError):
    """A random scene's objects found no placement for that seed (another seed may)."""


class _NoPlace(Exception):
    """Object ``k`` (1-based) found no free place."""

    def __init__(self, k: int) -> None:
        super().__init__(k)
        self.k = k


def _place(
    pool: Sequence[_Candidate],
    n_objects: int,
    rng: np.random.Generator,
    gap_m: tuple[float, float],
    once_each: bool,
) -> tuple[ObjectSpec, ...]:
    """Place ``n_objects`` from ``pool`` (see :func:`random_scene`); ``once_each``: draw
    among the models not placed yet while there are any.

    Raises:
        _NoPlace: an object found no free place in 200 tries.
    """
    x0, x1, y0, y1 = VISIBLE_REGION_XY_M
    # each placed object: its spec, footprint corners (4, 2), footprint centre, half extents
    placed: list[tuple[ObjectSpec, np.ndarray, tuple[float, float], tuple[float, float]]] = []
    colours = list(PALETTE)
    rng.shuffle(colours)  # type: ignore[arg-type]
    for k in range(n_objects):
        for _attempt in range(200):
            choices = pool
            if once_each:
                used = {o.urdf for o, _, _, _ in placed}
                choices = [c for c in pool if c.ref not in used] or pool
            cand = choices[int(rng.integers(len(choices)))]
            s_lo, s_hi = cand.scale_range
            scale = round(float(rng.uniform(s_lo, s_hi)), 3)
            hx, hy = (h * scale for h in cand.info.half_extents_xy)
            if not placed:
                cx = float(rng.uniform(x0 + 0.08, x1 - 0.08))
                cy = float(rng.uniform(y0 + 0.08, y1 - 0.08))
                yaw = float(rng.uniform(-np.pi, np.pi))
            else:
                anchor, _, (acx, acy), (ahx, ahy) = placed[int(rng.integers(len(placed)))]
                ayaw = math.radians(anchor.yaw_deg)
                side = int(rng.integers(4))
                gap = float(rng.uniform(*gap_m))
                yaw = ayaw + math.radians(float(rng.uniform(-4.0, 4.0)))
                # along anchor x (sides 0/1) or y (sides 2/3)
                if side < 2:
                    d = ahx + hx + gap + 0.002
                    along = float(rng.uniform(-0.5, 0.5)) * max(ahy - hy, 0.0)
                    local = np.array([d if side == 0 else -d, along])
                else:
                    d = ahy + hy + gap + 0.002
                    along = float(rng.uniform(-0.5, 0.5)) * max(ahx - hx, 0.0)
                    local = np.array([along, d if side == 2 else -d])
                c, s = math.cos(ayaw), math.sin(ayaw)
                cx = acx + c * local[0] - s * local[1]
                cy = acy + s * local[0] + c * local[1]
            if not (x0 <= cx <= x1 and y0 <= cy <= y1):
                continue
            corners = _rect_corners(cx, cy, hx, hy, yaw)
            if any(_rects_overlap(corners, other, 0.001) for _, other, _, _ in placed):
                continue
            # the model's origin, from the centre of its footprint
            ox, oy = (o * scale for o in cand.info.centre_xy)
            c, s = math.cos(yaw), math.sin(yaw)
            px, py = cx - (c * ox - s * oy), cy - (s * ox + c * oy)
            spec = ObjectSpec(
                urdf=cand.ref,
                position=(round(px, 4), round(py, 4)),
                yaw_deg=round(math.degrees(math.atan2(math.sin(yaw), math.cos(yaw))), 2),
                scale=scale,
                rgba=colours[k % len(colours)] if cand.recolour else None,
            )
            placed.append((spec, corners, (round(cx, 4), round(cy, 4)), (hx, hy)))
            break
        else:
            raise _NoPlace(k + 1)
    return tuple(o for o, _, _, _ in placed)
