"""How the twin simulates (:class:`TwinConfig`): physics rate, renderer, depth source, friction,
the arm's contact pads."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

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
