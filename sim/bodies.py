"""The bodies on the twin's table: masses of the YCB models, volumes of meshes, whether a
model carries placeholder inertia or a missing texture."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pybullet as p
from pybullet_utils import bullet_client
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from bus.errors import ConfigError
from sim.scene import PALETTE, ObjectSpec, Scene, c_stdout_silenced, default_models_dir
from sim.twin_config import TwinConfig

log = logging.getLogger(__name__)


#: Approximate real masses of the YCB models, kg (from the YCB set).
YCB_MASSES_KG: dict[str, float] = {
    "003_cracker_box": 0.41,
    "004_sugar_box": 0.51,
    "005_tomato_soup_can": 0.35,
    "006_mustard_bottle": 0.60,
    "010_potted_meat_can": 0.37,
    "011_banana": 0.07,
    "013_apple": 0.07,
    "014_lemon": 0.03,
    "017_orange": 0.05,
    "024_bowl": 0.15,
    "025_mug": 0.12,
    "026_sponge": 0.006,
    "036_wood_block": 0.73,
    "037_scissors": 0.08,
    "056_tennis_ball": 0.06,
    "061_foam_brick": 0.03,
    "062_dice": 0.005,
    "077_rubiks_cube": 0.09,
}


def mesh_volume_m3(path: Path, scale: np.ndarray) -> float:
    """Sum of the convex-hull volumes of the parts (``o`` groups) of an OBJ mesh."""
    vertices: list[list[float]] = []
    parts: list[set[int]] = [set()]
    with path.open(encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith("v "):
                vertices.append([float(v) for v in line.split()[1:4]])
            elif line.startswith("o ") and parts[-1]:
                parts.append(set())
            elif line.startswith("f "):
                for tok in line.split()[1:]:
                    idx = int(tok.split("/")[0])
                    parts[-1].add(idx - 1 if idx > 0 else len(vertices) + idx)
    pts = np.asarray(vertices) * scale
    total = 0.0
    for part in parts:
        if len(part) >= 4:
            try:
                total += float(ConvexHull(pts[sorted(part)]).volume)
            except Exception:
                continue
    return total


def has_placeholder_inertial(urdf: Path) -> bool:
    """True when the URDF's first link has the 1 kg / unit-inertia placeholder of exporters."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError):
        return False
    inertial = root.find("link/inertial")
    if inertial is None:
        return False
    mass, inertia = inertial.find("mass"), inertial.find("inertia")
    try:
        m = float(mass.get("value", "nan")) if mass is not None else math.nan
        ixx = float(inertia.get("ixx", "nan")) if inertia is not None else math.nan
    except ValueError:
        return False
    return m == 1.0 and ixx == 1.0


def is_untextured(urdf: Path) -> bool:
    """True when the model's visual mesh names a texture image that does not exist."""
    try:
        text = urdf.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    import re

    for mesh in re.findall(r'<mesh\s+filename="([^"]+\.obj)"', text):
        mtl = (urdf.parent / mesh).with_suffix(".mtl")
        if not mtl.is_file():
            continue
        for line in mtl.read_text(encoding="utf-8", errors="replace").splitlines():
            parts = line.split()
            if parts and parts[0] == "map_Kd" and len(parts) > 1:
                return not (mtl.parent / parts[-1]).is_file()
    return False


def texture_table(c: bullet_client.BulletClient, table: int, seed: int, tmp_dir: Path) -> None:
    """Give the ``table`` body a fine random texture (stereo matching needs texture); the image
    is written to ``tmp_dir``."""
    import cv2

    rng = np.random.default_rng(seed)
    noise: np.ndarray = rng.normal(0.0, 1.0, (512, 512)).astype(np.float32)
    noise = cv2.GaussianBlur(noise, (0, 0), 1.2)
    noise = (noise - noise.min()) / (np.ptp(noise) + 1e-9)
    base = np.array([184, 158, 128], dtype=np.float32)
    img = np.clip(base[None, None, :] * (0.75 + 0.5 * noise[..., None]), 0, 255)
    path = tmp_dir / f"table-{seed}.png"
    cv2.imwrite(str(path), cv2.cvtColor(img.astype(np.uint8), cv2.COLOR_RGB2BGR))
    tex = c.loadTexture(str(path))
    c.changeVisualShape(table, -1, textureUniqueId=tex, rgbaColor=(1, 1, 1, 1))


def load_object(
    c: bullet_client.BulletClient,
    cfg: TwinConfig,
    scene: Scene,
    i: int,
    spec: ObjectSpec,
    placed: list[int],
) -> int:
    """Load object ``i`` of ``scene`` (its ``spec``) with its mass, inertia and friction, and
    drop it onto the table or onto the ``placed`` bodies below it; its body id.

    Raises:
        ConfigError: the model fails to load (naming the scene and the object's field).
    """
    models = Path(cfg.models_dir) if cfg.models_dir else default_models_dir()
    path = scene.resolve_urdf(i, models)
    try:
        with c_stdout_silenced():
            body = int(c.loadURDF(str(path), (0.0, 0.0, 2.0), globalScaling=spec.scale))
    except Exception as exc:  # pybullet raises its own bare `error`
        raise ConfigError(
            f"{scene.source}: objects[{i}].urdf: model {spec.urdf!r} ({path}) failed to "
            f"load in pybullet: {exc}"
        ) from exc
    lo, hi = (np.asarray(v) for v in c.getAABB(body))
    extents = hi - lo
    name = path.stem
    mass = spec.mass_kg
    if mass is None:
        mass = YCB_MASSES_KG.get(name)
    if mass is None:
        urdf_mass = float(c.getDynamicsInfo(body, -1)[0])
        if urdf_mass > 0 and not has_placeholder_inertial(path):
            mass = urdf_mass * spec.scale**3
        else:
            mass = shape_volume_m3(c, body, extents) * cfg.default_density_kg_m3
    mass = max(float(mass), 1e-3)
    a, b, h = (float(e) for e in extents)
    inertia = (
        mass * (b * b + h * h) / 12,
        mass * (a * a + h * h) / 12,
        mass * (a * a + b * b) / 12,
    )
    c.changeDynamics(
        body,
        -1,
        mass=mass,
        localInertiaDiagonal=inertia,
        lateralFriction=cfg.object_friction,
        spinningFriction=0.002,
        rollingFriction=0.0005,
        restitution=0.0,
        # at rest it sleeps until touched: a step costs the objects in motion, not all
        activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING,
    )
    rgba = spec.rgba
    if rgba is None and is_untextured(path):
        rgba = PALETTE[i % len(PALETTE)]
    if rgba is None and spec.urdf.endswith("cube_small.urdf"):
        rgba = PALETTE[i % len(PALETTE)]
    if rgba is not None:
        for shape in c.getVisualShapeData(body):
            c.changeVisualShape(body, shape[1], rgbaColor=rgba)
    pos, _ = c.getBasePositionAndOrientation(body)
    yaw = Rotation.from_euler("z", math.radians(spec.yaw_deg))
    quat = (yaw if spec.tilt_xyzw is None else yaw * Rotation.from_quat(spec.tilt_xyzw)).as_quat()
    # Drop it onto whatever is below: the table, or objects loaded before it (stacks).
    c.resetBasePositionAndOrientation(body, (spec.position[0], spec.position[1], 2.0), quat)
    lo2, hi2 = (np.asarray(v) for v in c.getAABB(body))
    support = cfg.table_top_z_m
    for other in placed:
        olo, ohi = (np.asarray(v) for v in c.getAABB(other))
        if np.all(olo[:2] < hi2[:2] - 0.003) and np.all(lo2[:2] + 0.003 < ohi[:2]):
            support = max(support, float(ohi[2]))
    # the lowest point as it lies (a tilt changes it; the yaw alone does not)
    bottom = (pos[2] - lo[2]) if spec.tilt_xyzw is None else (2.0 - lo2[2])
    z = support + bottom + 0.001
    c.resetBasePositionAndOrientation(body, (spec.position[0], spec.position[1], z), quat)
    log.debug("object %d %s mass %.3f kg extents %s", i + 1, name, mass, extents)
    return body


def shape_volume_m3(c: bullet_client.BulletClient, body: int, extents: np.ndarray) -> float:
    """Volume of ``body``'s collision shapes, m³ (60 % of its ``extents`` box when unknown)."""
    total = 0.0
    for shape in c.getCollisionShapeData(body, -1):
        geom, dims, fname = shape[2], np.asarray(shape[3], float), shape[4]
        if geom == p.GEOM_BOX:
            total += float(np.prod(dims))
        elif geom == p.GEOM_SPHERE:
            total += 4.0 / 3.0 * math.pi * dims[0] ** 3
        elif geom == p.GEOM_MESH and fname:
            mesh = Path(fname.decode() if isinstance(fname, bytes) else fname)
            if mesh.is_file():
                total += mesh_volume_m3(mesh, dims)
    if total <= 0:
        total = float(np.prod(extents)) * 0.6
    return total


# ---------------------------------------------------------------- physics thread
