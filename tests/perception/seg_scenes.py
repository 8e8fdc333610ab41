"""Tiny synthetic RGB-D scenes for the segmentation tests: boxes on a table, z-buffered.

World frame: z up, the table top is z = 0. The camera stands at ``eye`` and looks at
``target`` (x right, y down, z forward), 320 × 240 pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bus.messages import RgbdFrame

W, H = 320, 240
K = np.array([[262.5, 0.0, 159.5], [0.0, 262.5, 119.5], [0.0, 0.0, 1.0]])


@dataclass
class Box:
    """An axis-aligned box: lower corner, size (metres), RGB colour 0…1, instance label."""

    lo: tuple[float, float, float]
    size: tuple[float, float, float]
    color: tuple[float, float, float]
    label: int


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(4, 4) T_world_cam of a camera at ``eye`` looking at ``target`` (world z up)."""
    f = target - eye
    f = f / np.linalg.norm(f)
    x = np.cross(f, np.array([0.0, 0.0, 1.0]))
    x = x / np.linalg.norm(x)
    y = np.cross(f, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, f, eye
    return T


def _face_samples(box: Box, step: float) -> np.ndarray:
    lo = np.asarray(box.lo)
    hi = lo + np.asarray(box.size)
    out = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        u = np.arange(lo[others[0]], hi[others[0]] + 1e-9, step)
        v = np.arange(lo[others[1]], hi[others[1]] + 1e-9, step)
        uu, vv = np.meshgrid(u, v, indexing="ij")
        for value in (lo[axis], hi[axis]):
            if axis == 2 and value == lo[axis]:
                continue  # no bottom face
            p = np.zeros((uu.size, 3))
            p[:, others[0]], p[:, others[1]], p[:, axis] = uu.ravel(), vv.ravel(), value
            out.append(p)
    return np.concatenate(out)


def render(
    boxes: list[Box],
    eye: tuple[float, float, float] = (0.0, -0.1, 0.55),
    target: tuple[float, float, float] = (0.0, 0.45, 0.0),
    table_color: tuple[float, float, float] = (0.55, 0.45, 0.35),
    table_half_m: float = 0.35,
    step: float = 0.0015,
    with_color: bool = True,
    surroundings: list[Box] | None = None,
) -> RgbdFrame:
    """Render the boxes on a square table (z-buffer over densely sampled surfaces).

    ``surroundings`` (a floor, a wall: thin boxes) are sampled every 3 mm, enough for
    320 × 240 pixels from 0.8 m on.
    """
    T = look_at(np.asarray(eye, float), np.asarray(target, float))
    g = np.arange(-table_half_m, table_half_m + 1e-9, step * 2)
    tx, ty = np.meshgrid(g, g + 0.45, indexing="ij")
    pts = [np.stack([tx.ravel(), ty.ravel(), np.zeros(tx.size)], axis=1)]
    cols = [np.tile(table_color, (tx.size, 1))]
    labs = [np.full(tx.size, 1)]
    for b, b_step in [(b, step) for b in boxes] + [(b, 0.003) for b in surroundings or []]:
        p = _face_samples(b, b_step)
        pts.append(p)
        cols.append(np.tile(b.color, (len(p), 1)))
        labs.append(np.full(len(p), b.label))
    P = np.concatenate(pts)
    C = np.concatenate(cols)
    L = np.concatenate(labs)
    pc = (P - T[:3, 3]) @ T[:3, :3]
    z = pc[:, 2]
    ok = z > 0.05
    u = np.round(K[0, 0] * pc[ok, 0] / z[ok] + K[0, 2]).astype(int)
    v = np.round(K[1, 1] * pc[ok, 1] / z[ok] + K[1, 2]).astype(int)
    inside = (u >= 0) & (u < W) & (v >= 0) & (v < H)
    pix = (v * W + u)[inside]
    zz = z[ok][inside]
    order = np.argsort(zz, kind="stable")
    first_pix, first = np.unique(pix[order], return_index=True)
    sel = order[first]
    depth = np.zeros(H * W, np.float32)
    depth[first_pix] = zz[sel]
    rgb = np.zeros((H * W, 3), np.uint8)
    if with_color:
        rgb[first_pix] = np.round(C[ok][inside][sel] * 255).astype(np.uint8)
    labels = np.zeros(H * W, np.int32)
    labels[first_pix] = L[ok][inside][sel]
    return RgbdFrame(
        rgb=rgb.reshape(H, W, 3),
        depth=depth.reshape(H, W),
        K=K.copy(),
        T_world_cam=T,
        labels=labels.reshape(H, W),
        frame_id="synthetic",
    )


RED = (0.85, 0.1, 0.1)
BLUE = (0.1, 0.2, 0.85)
GREEN = (0.1, 0.7, 0.15)
YELLOW = (0.95, 0.85, 0.1)


def two_touching_boxes() -> RgbdFrame:
    """A red and a blue box side by side, touching (big enough to be split: 13 cm cubes)."""
    return render(
        [
            Box((-0.13, 0.36, 0.0), (0.13, 0.13, 0.13), RED, 2),
            Box((0.0, 0.36, 0.0), (0.13, 0.13, 0.13), BLUE, 3),
        ]
    )


def stacked_boxes() -> RgbdFrame:
    """A small yellow box on top of a bigger green one."""
    return render(
        [
            Box((-0.06, 0.40, 0.0), (0.12, 0.10, 0.06), GREEN, 2),
            Box((-0.04, 0.42, 0.06), (0.08, 0.06, 0.06), YELLOW, 3),
        ]
    )


def two_apart_boxes() -> RgbdFrame:
    """Two same-coloured boxes 10 cm apart."""
    return render(
        [
            Box((-0.14, 0.40, 0.0), (0.07, 0.07, 0.07), RED, 2),
            Box((0.07, 0.40, 0.0), (0.07, 0.07, 0.07), RED, 3),
        ]
    )


def empty_table() -> RgbdFrame:
    """Just the table."""
    return render([])


FLOOR_Z = -0.72  # a desk's height below its top


def floor(label: int = 9) -> Box:
    """The floor, 72 cm below the table top, 2 m × 2 m around it."""
    return Box((-1.0, -0.5, FLOOR_Z - 0.001), (2.0, 2.0, 0.001), (0.5, 0.5, 0.55), label)


def wall(y_m: float = 0.9, label: int = 8) -> Box:
    """A wall facing the camera at ``y_m``, from the floor to 0.8 m above the table top."""
    return Box((-1.0, y_m, FLOOR_Z), (2.0, 0.001, 1.52), (0.85, 0.85, 0.8), label)


def books_on_table() -> RgbdFrame:
    """Flat books and DVD cases (2–3 cm thick) covering much of the table, a box on them.

    Three of the books are 3 cm thick: their tops are one plane above the table holding
    nearly as many points as the visible table.
    """
    thin = (0.2, 0.3, 0.6)
    return render(
        [
            Box((-0.30, 0.20, 0.0), (0.22, 0.28, 0.03), thin, 2),
            Box((-0.06, 0.20, 0.0), (0.22, 0.28, 0.03), (0.6, 0.2, 0.2), 3),
            Box((0.18, 0.20, 0.0), (0.14, 0.20, 0.02), (0.2, 0.6, 0.3), 4),
            Box((-0.25, 0.52, 0.0), (0.30, 0.22, 0.03), (0.7, 0.6, 0.2), 5),
            Box((-0.02, 0.26, 0.03), (0.10, 0.08, 0.08), YELLOW, 6),
        ],
        surroundings=[floor()],
        step=0.001,
    )


def box_on_table_with_floor() -> RgbdFrame:
    """A box on the table, the floor in view below and around it (a camera farther back)."""
    return render(
        [Box((-0.05, 0.40, 0.0), (0.10, 0.10, 0.10), RED, 2)],
        eye=(0.0, -0.6, 0.7),
        surroundings=[floor()],
        step=0.001,
    )


def thin_pads_with_floor() -> RgbdFrame:
    """Sponge-like pads 1.5 cm thick beside a box, the floor in view (a camera farther back).

    The pads' tops are a plane barely above the table, the floor one far below it.
    """
    return render(
        [
            Box((-0.30, 0.30, 0.0), (0.20, 0.20, 0.015), (0.8, 0.7, 0.1), 2),
            Box((0.05, 0.30, 0.0), (0.20, 0.20, 0.015), (0.1, 0.6, 0.7), 3),
            Box((-0.10, 0.55, 0.0), (0.10, 0.10, 0.10), RED, 4),
        ],
        eye=(0.0, -0.6, 0.7),
        surroundings=[floor()],
        step=0.001,
    )


def wall_behind_table() -> RgbdFrame:
    """A box on the table seen from the side, a wall (more pixels than the table) behind it."""
    return render(
        [Box((-0.05, 0.40, 0.0), (0.10, 0.10, 0.10), RED, 2)],
        eye=(0.35, -0.15, 0.45),
        target=(-0.05, 0.6, 0.1),
        surroundings=[floor(), wall(0.8)],
        step=0.001,
    )


def bar_across_table() -> RgbdFrame:
    """A long bar across the whole table cuts it in two; a box stands on the far piece."""
    return render(
        [
            Box((-0.40, 0.50, 0.0), (0.80, 0.10, 0.06), GREEN, 2),
            Box((-0.04, 0.66, 0.0), (0.08, 0.08, 0.08), BLUE, 3),
        ],
    )


def slab_at_the_edge_of_view() -> RgbdFrame:
    """A 15 mm slab lying where the view's left edge cuts the table, a box and a second slab.

    The table (1.6 m square) reaches beyond the view on every side; the first slab covers
    the table at the left edge of the image, so much of its footprint lies beyond the hull
    of the table that is seen.
    """
    return render(
        [
            Box((-0.60, 0.0, 0.0), (0.42, 0.30, 0.015), (0.2, 0.3, 0.6), 2),
            Box((0.05, 0.35, 0.0), (0.08, 0.08, 0.08), RED, 3),
            Box((0.02, 0.62, 0.0), (0.25, 0.18, 0.015), GREEN, 4),
        ],
        table_half_m=0.8,
    )


def with_depth_noise(frame: RgbdFrame, sigma_m: float, seed: int = 0) -> RgbdFrame:
    """The same frame with Gaussian noise of ``sigma_m`` (metres) on every valid depth."""
    rng = np.random.default_rng(seed)
    depth = frame.depth.copy()
    valid = depth > 0
    depth[valid] += rng.normal(0.0, sigma_m, int(valid.sum())).astype(np.float32)
    return RgbdFrame(
        rgb=frame.rgb,
        depth=depth,
        K=frame.K,
        T_world_cam=frame.T_world_cam,
        labels=frame.labels,
        frame_id=frame.frame_id,
    )


def as_bare_recording(frame: RgbdFrame) -> RgbdFrame:
    """The same frame with identity ``T_world_cam``: points in the camera frame, no gravity."""
    return RgbdFrame(
        rgb=frame.rgb,
        depth=frame.depth,
        K=frame.K,
        T_world_cam=np.eye(4),
        labels=frame.labels,
        frame_id=frame.frame_id,
    )
