"""Small ray-cast RGB-D scenes of boxes on a textured table (pure numpy).

Used by the tests and the benchmark to exercise the push pipeline without the twin: render a
scene, move one box rigidly, render again, and the ground-truth labels tell which pixels belong
to which box.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from bus.messages import RgbdFrame


@dataclass(frozen=True)
class SyntheticBox:
    """An upright box resting on the table plane z = 0.

    Attributes:
        center_xy: (x, y) of its footprint centre, metres, world frame.
        size_m: (sx, sy, sz) edge lengths, metres.
        yaw_rad: rotation about world z.
        colour: RGB 0…255.
        striped: paint stripes of a second colour (a textured object).
        stripe_colour: RGB 0…255 of the stripes.
    """

    center_xy: tuple[float, float]
    size_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    colour: tuple[int, int, int] = (200, 40, 40)
    striped: bool = False
    stripe_colour: tuple[int, int, int] = (240, 230, 60)

    def moved(self, dx_m: float, dy_m: float, dyaw_rad: float) -> SyntheticBox:
        """The same box translated in the table plane and turned about z."""
        return replace(
            self,
            center_xy=(self.center_xy[0] + dx_m, self.center_xy[1] + dy_m),
            yaw_rad=self.yaw_rad + dyaw_rad,
        )

    def pose(self) -> np.ndarray:
        """(4, 4) float64 pose of its centre in the world."""
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        T = np.eye(4)
        T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        T[:3, 3] = [self.center_xy[0], self.center_xy[1], self.size_m[2] / 2.0]
        return T


def look_at(eye_world: np.ndarray, target_world: np.ndarray) -> np.ndarray:
    """(4, 4) T_world_cam of a camera (x right, y down, z forward) at ``eye`` facing ``target``."""
    f = target_world - eye_world
    f = f / np.linalg.norm(f)
    r = np.cross(f, np.array([0.0, 0.0, 1.0]))
    r = r / np.linalg.norm(r)
    d = np.cross(f, r)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = r, d, f
    T[:3, 3] = eye_world
    return T


def default_camera(width: int = 320, height: int = 240) -> tuple[np.ndarray, np.ndarray]:
    """Intrinsics (≈ 58° horizontal field of view) and a pose looking down at the table."""
    f = 0.9 * width
    K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    T = look_at(np.array([0.0, -0.42, 0.45]), np.array([0.0, 0.0, 0.0]))
    return K, T


def _table_colour(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    base = np.array([150.0, 120.0, 90.0])
    w = 0.5 + 0.25 * np.sin(x * 37.0 + 3.0 * np.sin(y * 11.0)) + 0.25 * np.sin(y * 53.0)
    tile = ((np.floor(x / 0.07) + np.floor(y / 0.07)) % 2).astype(np.float64)
    out = base[None, :] * (0.6 + 0.3 * w[:, None]) + tile[:, None] * np.array([10.0, 25.0, 45.0])
    return np.asarray(out, dtype=np.float64)


#: Direction of the light the boxes' faces are shaded by (world frame).
_LIGHT = np.array([0.3, -0.4, 0.87])


def _cast_box(
    box: SyntheticBox,
    label_id: int,
    origin: np.ndarray,
    d_world: np.ndarray,
    t_best: np.ndarray,
    label: np.ndarray,
    rgb: np.ndarray,
) -> None:
    """Ray-cast one box (slab test in its own frame) into the rays ``origin + t·d_world``
    (N, 3): where it is the nearest hit so far, ``t_best``, ``label`` and the shaded (striped)
    colour ``rgb`` are updated in place."""
    Tb = box.pose()
    R, c = Tb[:3, :3], Tb[:3, 3]
    ob = (origin - c) @ R
    db = d_world @ R
    half = np.asarray(box.size_m) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half[None, :] - ob[None, :]) / db
        t2 = (half[None, :] - ob[None, :]) / db
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    ok = (tmax >= tmin) & (tmin > 0) & (tmin < t_best)
    if not ok.any():
        return
    t_best[ok] = tmin[ok]
    label[ok] = label_id
    q = ob[None, :] + tmin[ok, None] * db[ok]
    axis = np.argmax(np.abs(q) / half[None, :], axis=1)
    normal_b = np.zeros_like(q)
    normal_b[np.arange(len(q)), axis] = np.sign(q[np.arange(len(q)), axis])
    shade = 0.55 + 0.45 * np.clip((normal_b @ R.T) @ _LIGHT, 0.0, 1.0)
    col = np.tile(np.asarray(box.colour, dtype=np.float64), (len(q), 1))
    if box.striped:
        stripe = (np.floor((q[:, 0] + q[:, 1] + q[:, 2]) / 0.02) % 2) == 1
        col[stripe] = box.stripe_colour
    rgb[ok] = col * shade[:, None]


def render(
    boxes: list[SyntheticBox],
    width: int = 320,
    height: int = 240,
    K: np.ndarray | None = None,
    T_world_cam: np.ndarray | None = None,
    depth_noise_m: float = 0.0,
    seed: int = 0,
) -> RgbdFrame:
    """Ray-cast the boxes and the table into an RGB-D frame with instance labels 1…n.

    Args:
        boxes: the boxes; label ``i + 1`` is ``boxes[i]``.
        width, height: image size, pixels.
        K, T_world_cam: camera; :func:`default_camera` when omitted.
        depth_noise_m: standard deviation of Gaussian depth noise, metres.
        seed: noise seed.
    """
    K0, T0 = default_camera(width, height)
    K = K0 if K is None else K
    T = T0 if T_world_cam is None else T_world_cam
    cols, rows = np.meshgrid(
        np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64)
    )
    d_cam = np.stack(
        [(cols - K[0, 2]) / K[0, 0], (rows - K[1, 2]) / K[1, 1], np.ones_like(cols)], axis=-1
    ).reshape(-1, 3)
    d_world = d_cam @ T[:3, :3].T
    o = T[:3, 3]
    n = d_world.shape[0]
    t_best = np.full(n, np.inf)
    label = np.zeros(n, dtype=np.int32)
    rgb = np.zeros((n, 3))
    # table z = 0
    with np.errstate(divide="ignore", invalid="ignore"):
        t_tab = -o[2] / d_world[:, 2]
    hit = t_tab > 0
    t_best[hit] = t_tab[hit]
    p = o + t_tab[:, None] * d_world
    rgb[hit] = _table_colour(p[hit, 0], p[hit, 1])
    for i, box in enumerate(boxes):
        _cast_box(box, i + 1, o, d_world, t_best, label, rgb)
    depth = np.zeros(n, dtype=np.float64)
    finite = np.isfinite(t_best)
    depth[finite] = t_best[finite]  # d_cam has z = 1, so t is the depth
    if depth_noise_m > 0:
        rng = np.random.default_rng(seed)
        depth[finite] += rng.normal(0.0, depth_noise_m, int(finite.sum()))
    return RgbdFrame(
        rgb=np.clip(rgb, 0, 255).astype(np.uint8).reshape(height, width, 3),
        depth=depth.astype(np.float32).reshape(height, width),
        K=np.asarray(K, dtype=np.float64),
        T_world_cam=np.asarray(T, dtype=np.float64),
        labels=label.reshape(height, width),
        frame_id="synthetic",
    )
