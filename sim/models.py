"""What the twin reads from a model itself (:class:`ModelInfo`: footprint, height, whether it
has looks of its own) and which models of a folder a random scene can use."""

from __future__ import annotations

import functools
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bus.errors import ConfigError
from sim.scene import VISIBLE_REGION_XY_M, c_stdout_silenced

log = logging.getLogger(__name__)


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
    files = sorted(folder.glob("*.urdf"))
    for f in files:
        if not f.is_file():  # a dangling link or a folder named *.urdf is a broken model
            what = "a link to nothing" if f.is_symlink() else "not a file"
            raise ConfigError(f"random scene: model {f} is {what}")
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
