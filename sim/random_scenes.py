"""Random hard-case scenes (:func:`random_scene`): objects from the models folder (or
pybullet's cubes) laid out close together in the part of the table the camera sees."""

from __future__ import annotations

import functools
import logging
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bus.errors import ConfigError
from sim.models import ModelInfo, inspect_model, models_in
from sim.scene import (
    PALETTE,
    PYBULLET_DATA_PREFIX,
    VISIBLE_REGION_XY_M,
    YCB_PREFIX,
    CameraSpec,
    ObjectSpec,
    Scene,
    default_models_dir,
    resolve_model,
)

log = logging.getLogger(__name__)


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


def rect_corners(cx: float, cy: float, hx: float, hy: float, yaw: float) -> np.ndarray:
    """(4, 2) corners of a rectangle centred at ``cx``, ``cy`` with half sides ``hx``, ``hy``
    (metres), turned by ``yaw`` (radians)."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(local @ rot.T + np.array([cx, cy]))


def rects_overlap(a: np.ndarray, b: np.ndarray, margin_m: float) -> bool:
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
            corners = rect_corners(cx, cy, hx, hy, yaw)
            if any(rects_overlap(corners, other, 0.001) for _, other, _, _ in placed):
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
