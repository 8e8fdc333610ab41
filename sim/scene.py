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

This module holds the scene's types and where its models are. Reading, checking and writing
scene files is :mod:`sim.scene_file`: every value is checked against physical bounds (its
constants: an image no larger than a 4K sensor, objects on the table, masses and scales of
tabletop objects, a camera near the table), errors are :class:`bus.errors.ConfigError` naming
the file, the field and the problem. Random scenes are :mod:`sim.random_scenes`, what is read
from a model itself :mod:`sim.models`.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from bus.errors import ConfigError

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


#: Region of the table the default camera sees well, (x_min, x_max, y_min, y_max), metres.
VISIBLE_REGION_XY_M = (0.42, 0.72, -0.2, 0.2)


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
