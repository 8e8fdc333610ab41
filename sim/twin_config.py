"""How the twin simulates (:class:`TwinConfig`): physics rate, renderer, depth source, friction,
the arm's contact pads."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from enum import Enum

from bus.errors import ConfigError
from sim.scene import TABLE_TOP_Z_M


class Renderer(str, Enum):
    """Which pybullet renderer draws the head's images."""

    TINY = "tiny"  # pybullet's CPU rasteriser: works everywhere, same images everywhere
    EGL = "egl"  # OpenGL through EGL (a GPU or Mesa llvmpipe); faster on big meshes


class DepthSource(str, Enum):
    """Where the head's depth comes from."""

    RENDER = "render"  # the renderer's z-buffer, exact
    STEREO = "stereo"  # OpenCV SGBM on a rendered stereo pair, like a real stereo head


@dataclass(frozen=True)
class TwinConfig:
    """Settings of the twin (the scene says what is on the table, this how it is simulated).

    Attributes:
        physics_hz: physics steps per simulated second.
        speed_factor: real-time multiple while the arm moves; ``None`` = as fast as possible.
        idle_speed_factor: real-time multiple while the arm is idle; ``None`` = as fast as
            possible (burns a core); 0 = paused (lockstep: simulated time only passes
            during moves and :meth:`Twin.run_for`, so episodes replay exactly).
        table_top_z_m: height of the table top, metres.
        table_friction: lateral friction of the table top.
        object_friction: lateral friction of the objects.
        default_density_kg_m3: density for models without a known mass, kg/m³.
        settle_s: simulated time objects get to come to rest after loading, seconds.
        depth_source: rendered depth or stereo (SGBM) depth for ``head.capture()``.
        renderer: the tiny CPU renderer, or EGL (falls back to tiny, with a warning, when
            the EGL plugin does not load). The GUI always renders with OpenGL.
        stereo_baseline_m: baseline of the stereo pair, metres.
        near_m: near clipping plane of the camera, metres.
        far_m: far clipping plane of the camera, metres.
        max_speed_mps: Cartesian speed limit of the arm, m/s.
        acceleration_mps2: Cartesian acceleration of the speed profile, m/s².
        models_dir: YCB models folder for ``ycb:`` references (``None``: default).
        pad_stiffness_N_per_m: contact stiffness of the hand and finger pads, N/m (a stiff
            contact makes the force jump by tens of newtons per step; real pads and a
            compliant controller give a few N/mm).
        pad_damping_Ns_per_m: contact damping of the hand and finger pads, N·s/m.
        ik_finish: when pybullet's IK stalls outside ``IK_TOLERANCE`` of a reachable pose,
            finish it by damped least squares (off: such a move fails, 'IK misses … by 0.6 cm');
            a move whose every sample pybullet reaches follows the same joint path either way.
    """

    physics_hz: float = 240.0
    speed_factor: float | None = None
    idle_speed_factor: float | None = 1.0
    table_top_z_m: float = TABLE_TOP_Z_M
    table_friction: float = 0.4
    object_friction: float = 0.4
    default_density_kg_m3: float = 400.0
    settle_s: float = 0.4
    depth_source: DepthSource = DepthSource.RENDER
    renderer: Renderer = Renderer.TINY
    stereo_baseline_m: float = 0.075
    near_m: float = 0.05
    far_m: float = 5.0
    max_speed_mps: float = 0.5
    acceleration_mps2: float = 0.5
    models_dir: str | None = None
    pad_stiffness_N_per_m: float = 4000.0
    pad_damping_Ns_per_m: float = 80.0
    ik_finish: bool = True

    def __post_init__(self) -> None:
        positive = (
            "physics_hz",
            "default_density_kg_m3",
            "stereo_baseline_m",
            "near_m",
            "max_speed_mps",
            "acceleration_mps2",
            "pad_stiffness_N_per_m",
        )
        nonnegative = ("table_friction", "object_friction", "settle_s", "pad_damping_Ns_per_m")
        for name in positive:
            _check(_number(getattr(self, name)) and getattr(self, name) > 0, name, "> 0", self)
        for name in nonnegative:
            _check(_number(getattr(self, name)) and getattr(self, name) >= 0, name, "≥ 0", self)
        z = self.table_top_z_m
        _check(
            _number(z) and 0 <= z <= MAX_TABLE_TOP_Z_M,
            "table_top_z_m",
            f"metres in [0, {MAX_TABLE_TOP_Z_M:g}]",
            self,
        )
        _check(_number(self.far_m) and self.far_m > self.near_m, "far_m", "> near_m", self)
        s = self.speed_factor
        _check(s is None or (_number(s) and s > 0), "speed_factor", "> 0 or null", self)
        s = self.idle_speed_factor
        _check(s is None or (_number(s) and s >= 0), "idle_speed_factor", "≥ 0 or null", self)
        _check(
            self.models_dir is None or isinstance(self.models_dir, str),
            "models_dir",
            "a folder or null",
            self,
        )
        _check(isinstance(self.ik_finish, bool), "ik_finish", "true or false", self)
        for name, kind in (("depth_source", DepthSource), ("renderer", Renderer)):
            _check(isinstance(getattr(self, name), kind), name, f"a {kind.__name__}", self)


#: Highest table top, metres: a table, not a shelf.
MAX_TABLE_TOP_Z_M = 2.0


def _number(value: object) -> bool:
    """A finite real number (not a bool)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _check(ok: bool, name: str, rule: str, cfg: TwinConfig) -> None:
    """Raise a ConfigError naming the field ``sim.<name>`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"sim.{name} must be {rule}, got {getattr(cfg, name)!r}")
