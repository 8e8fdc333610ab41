"""The supporting plane: which of a scene's planes is the table, and how far it extends.

Steps: fit up to ``max_planes`` planes one after another with Open3D's RANSAC
(``segment_plane``) on a voxel grid of the points (so a plane's inlier count measures its
area, not how near the camera it is); drop the planes that are walls or object sides (normal
farther than ``up_cone_deg`` from up) or too small to be a table; drop the planes that lie on
another plane — their inliers stand less than ``object_top_max_m`` above it, inside its extent
(the tops of books, DVD cases and boxes lying on the desk); of the planes left (the table, and
the floor or a chair seat when in view) the table is the highest. Of the steep planes, those
reaching below the table or higher above it than any object are walls (objects stand on the
table and are lower than ``object_max_m``): their points are not objects.

"Up" is the world's +z for a posed frame and the camera's −y (the image's up) for a bare
recording whose ``T_world_cam`` is identity. The table's extent is the convex hull of every
patch of table points joined in the image by the pixels of the objects on it, not only the
largest patch: objects split a cluttered desk into many pieces. Beyond that extent, where the
desk under books and DVD cases lying flat is not seen, a thin layer joined to the table or to
the objects on it is kept too (:func:`thin_layer_beyond`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import cv2
import numpy as np

from perception.rows import column_max, column_min, in_box


@dataclass(frozen=True)
class TableConfig:
    """Parameters of :func:`find_table`, :func:`table_pixels` and :func:`table_extent_mask`.

    Attributes:
        plane_distance_m: points nearer a plane than this are on it (its inliers, the
            table's points, a wall's points), metres; 1 cm holds a real table's noise (a few
            mm at 1 m) without taking in flat objects 2 cm thick.
        fit_distance_m: RANSAC inlier distance while planes are fitted, metres; about three
            times a depth camera's noise at 1 m after the voxel grid's averaging. Tighter
            than ``plane_distance_m`` so that a plane tilted through the table and the tops
            of flat objects a few cm high holds fewer points than the table itself.
        plane_voxel_m: voxel edge of the grid the planes are fitted on, metres; 1 cm keeps
            a 640 × 480 frame to about 20 000 points.
        ransac_iterations: plane hypotheses per plane.
        ransac_points: grid points the hypotheses are scored on, at most (a random sample;
            the inliers are then taken from every grid point); 2000 estimate a plane's share
            to about 1 %, as fine as the choice between planes needs (a larger sample costs
            every fit in proportion).
        max_planes: planes fitted before the choice, at most; enough for a desk, its floor,
            a wall and the tops of the larger flat objects.
        up_cone_deg: a plane whose normal is farther than this from up is a wall or an
            object's side, degrees; 75° admits a camera pitched down up to 75° (bare
            recordings measure up from the camera's −y) and rejects walls (≥ 90°).
        min_table_area_m2: planes of fewer inliers than this area over ``plane_voxel_m²``
            are not tables, m²; 0.04 m² is a 20 cm × 20 cm patch of visible table.
        object_top_max_m: a plane whose inliers stand less than this above another plane,
            inside its extent, is the top of something on it, metres; 0.3 m is above a stack
            of books or boxes on a desk and below a coffee table's height over the floor.
        wall_drop_m: a steep plane whose points reach this far below the table is a wall or
            a piece of furniture, not an object's side (objects stand on the table), metres;
            5 cm is well beyond depth noise.
        table_cell_m: grid cell of the table's extent, metres.
        min_patch_cells: table patches of fewer cells are left out of the extent (isolated
            specks of object points that cross the plane).
        gap_px: gaps in the image narrower than this between table and object pixels are
            bridged, pixels; 7 bridges the band of invalid depth a structured-light camera
            leaves along object edges.
        thin_max_m: beyond the table's extent, points whose column over the table (the
            points above one ``table_cell_m`` cell) spans less than this height are a thin
            layer lying on the table, metres; 5 cm holds a book or DVD case lying flat and
            no wall or object side standing up.
        join_m: a thin layer beyond the extent is kept when it comes this near the table's
            points or the objects inside its extent, metres; 2 cm bridges a slab's 15 mm
            step down to the table and the sides the camera does not see.
        seed: random seed of RANSAC (results are deterministic).
    """

    plane_distance_m: float = 0.01
    fit_distance_m: float = 0.004
    plane_voxel_m: float = 0.01
    ransac_iterations: int = 500
    ransac_points: int = 2000
    max_planes: int = 8
    up_cone_deg: float = 75.0
    min_table_area_m2: float = 0.04
    object_top_max_m: float = 0.3
    wall_drop_m: float = 0.05
    table_cell_m: float = 0.01
    min_patch_cells: int = 4
    gap_px: int = 7
    thin_max_m: float = 0.05
    join_m: float = 0.02
    seed: int = 0


@dataclass(frozen=True)
class _Plane:
    plane: np.ndarray  # (4,) unit normal towards the camera
    inliers: np.ndarray  # (K, 3) grid points on it


def up_direction(T_world_cam: np.ndarray) -> np.ndarray:
    """(3,) unit "up" in the world frame: +z for a posed frame, the camera's −y otherwise."""
    if np.allclose(T_world_cam, np.eye(4)):
        return np.asarray(-T_world_cam[:3, 1], dtype=np.float64)
    return np.array([0.0, 0.0, 1.0])


@contextmanager
def open3d_seeded(seed: int) -> Iterator[None]:
    """Open3D on one thread with its random generator seeded inside the block, its previous
    thread limit restored after.

    Open3D's RANSAC draws its hypotheses from one seeded generator shared by its TBB
    threads, so which thread draws which sample, and the plane it returns, change run to
    run; on one thread the seed fixes the result.
    """
    import open3d as o3d

    before = int(o3d.utility.get_max_threads())
    o3d.utility.set_max_threads(1)
    o3d.utility.random.seed(seed)
    try:
        yield
    finally:
        o3d.utility.set_max_threads(before)


def ransac_plane(
    points: np.ndarray, distance_m: float, iterations: int, camera: np.ndarray
) -> np.ndarray:
    """The plane with the most inliers among ``points`` (M, 3), by Open3D's RANSAC
    (``segment_plane``, three-point hypotheses): the one plane fitter of the perception.

    Call it inside :func:`open3d_seeded` for a result fixed by the seed.

    Args:
        points: (M, 3) float64 points, metres, M ≥ 3.
        distance_m: inlier distance, metres.
        iterations: hypotheses.
        camera: (3,) the camera's position; the normal points towards it.

    Returns:
        (4,) float64 ``a, b, c, d`` with a unit normal.
    """
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
    model, _ = pcd.segment_plane(distance_m, 3, iterations)
    plane = np.asarray(model, dtype=np.float64)
    plane /= np.linalg.norm(plane[:3])
    if plane[:3] @ camera + plane[3] < 0:
        plane = -plane
    return plane


def _fit_planes(points: np.ndarray, camera: np.ndarray, cfg: TableConfig) -> list[_Plane]:
    """Planes of ``points`` (M, 3) found one after another, largest first (deterministic)."""
    import open3d as o3d

    with open3d_seeded(cfg.seed):
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        rest = np.asarray(pcd.voxel_down_sample(cfg.plane_voxel_m).points)
        min_inliers = max(3, int(cfg.min_table_area_m2 / cfg.plane_voxel_m**2))
        planes: list[_Plane] = []
        rng = np.random.default_rng(cfg.seed)
        while len(planes) < cfg.max_planes and len(rest) >= min_inliers:
            sample = rest
            if len(rest) > cfg.ransac_points:
                sample = rest[rng.choice(len(rest), cfg.ransac_points, replace=False)]
            plane = ransac_plane(sample, cfg.fit_distance_m, cfg.ransac_iterations, camera)
            on = np.abs(rest @ plane[:3] + plane[3]) < cfg.plane_distance_m
            if np.count_nonzero(on) < min_inliers:
                break
            planes.append(_Plane(plane, rest[on]))
            rest = rest[~on]
    return planes


def _plane_axes(normal: np.ndarray) -> np.ndarray:
    """(2, 3) two unit vectors spanning the plane of ``normal``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = np.cross(normal, helper)
    a /= np.linalg.norm(a)
    return np.stack([a, np.cross(normal, a)])


def _patch_grid(
    uv: np.ndarray, cell_m: float, min_cells: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """The filled convex hull of the patches of ``uv`` (K, 2): (grid, origin), or None."""
    lo = column_min(uv) - 2 * cell_m
    ij = np.floor((uv - lo) / cell_m).astype(np.int64)
    shape = column_max(ij) + 3
    grid: np.ndarray = np.zeros((int(shape[1]), int(shape[0])), dtype=np.uint8)
    grid[ij[:, 1], ij[:, 0]] = 1
    grid = cv2.morphologyEx(grid, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    n, comp, stats, _ = cv2.connectedComponentsWithStats(grid, connectivity=8)
    big = 1 + np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= min_cells)
    if n <= 1 or len(big) == 0:
        return None
    ys, xs = np.nonzero(np.isin(comp, big))
    hull = cv2.convexHull(np.stack([xs, ys], axis=1).astype(np.int32))
    filled = np.zeros_like(grid)
    cv2.fillConvexPoly(filled, hull, 1)
    return filled, lo


def _inside(uv: np.ndarray, grid: np.ndarray, lo: np.ndarray, cell_m: float) -> np.ndarray:
    """(M,) bool: which of ``uv`` (M, 2) fall on a set cell of ``grid``."""
    q = np.floor((uv - lo) / cell_m).astype(np.int64)
    ok = (q[:, 0] >= 0) & (q[:, 1] >= 0) & (q[:, 0] < grid.shape[1]) & (q[:, 1] < grid.shape[0])
    out = np.zeros(len(uv), dtype=bool)
    out[ok] = grid[q[ok, 1], q[ok, 0]] > 0
    return out


def _lies_on(top: _Plane, base: _Plane, cfg: TableConfig) -> bool:
    """Whether ``top``'s inliers stand on ``base``: low above it and inside its extent."""
    height = float(np.median(top.inliers @ base.plane[:3] + base.plane[3]))
    if not 0.0 < height < cfg.object_top_max_m:
        return False
    axes = _plane_axes(base.plane[:3])
    cell = 2 * cfg.plane_voxel_m
    extent = _patch_grid(base.inliers @ axes.T, cell, cfg.min_patch_cells)
    if extent is None:
        return False
    return bool(np.mean(_inside(top.inliers @ axes.T, extent[0], extent[1], cell)) > 0.5)


@dataclass(frozen=True)
class TableFit:
    """The table and the walls around it.

    Attributes:
        plane: (4,) float64 ``a, b, c, d`` of the table's plane ``a x + b y + c z + d = 0``,
            unit normal pointing towards the camera, world frame.
        walls: (K, 4) float64 planes of the walls (or furniture sides) beside the table,
            same convention; their points are not objects.
    """

    plane: np.ndarray
    walls: np.ndarray


def find_table(
    points_world: np.ndarray,
    T_world_cam: np.ndarray,
    object_max_m: float,
    cfg: TableConfig | None = None,
) -> TableFit:
    """The table's plane among the planes of a scene, and the walls.

    Args:
        points_world: (M, 3) float64 points, metres, world frame.
        T_world_cam: (4, 4) camera pose (identity for a bare recording in the camera frame).
        object_max_m: objects are lower than this above the table, metres; a steep plane
            whose points rise higher (or reach ``wall_drop_m`` below the table) is a wall.
        cfg: parameters; defaults to :class:`TableConfig`.

    Returns:
        The table's plane, least-squares fitted to its points within ``plane_distance_m``
        (when no plane qualifies, a wall filling the view, the largest plane found), and
        the walls.
    """
    cfg = cfg or TableConfig()
    up = up_direction(T_world_cam)
    planes = _fit_planes(points_world, T_world_cam[:3, 3], cfg)
    if not planes:
        plane = _refine(np.array([*up, 0.0]), points_world, cfg)
        return TableFit(plane, np.zeros((0, 4)))
    cos_cone = np.cos(np.deg2rad(cfg.up_cone_deg))
    level = [p for p in planes if p.plane[:3] @ up > cos_cone]
    roots = [p for p in level if not any(_lies_on(p, q, cfg) for q in level if q is not p)]
    if roots:
        ref = roots[0].plane
        heights = [float(np.median(p.inliers @ ref[:3] + ref[3])) for p in roots]
        plane = _refine(roots[int(np.argmax(heights))].plane, points_world, cfg)
    else:
        plane = _refine(planes[0].plane, points_world, cfg)
    walls = []
    for p in planes:
        if p.plane[:3] @ up <= cos_cone:
            low, high = np.percentile(p.inliers @ plane[:3] + plane[3], [5, 99])
            if low < -cfg.wall_drop_m or high > object_max_m:
                walls.append(p.plane)
    return TableFit(plane, np.array(walls, dtype=np.float64).reshape(-1, 4))


def _refine(plane: np.ndarray, points: np.ndarray, cfg: TableConfig) -> np.ndarray:
    """``plane`` least-squares fitted to its inliers among ``points``, normal kept."""
    inl = points[np.abs(points @ plane[:3] + plane[3]) < cfg.plane_distance_m]
    inl = inl[:: max(1, len(inl) // 20000)]  # 20 000 points fix a plane to well below 1 mm
    if len(inl) < 3:
        return plane
    centre = inl.mean(axis=0)
    _, _, vt = np.linalg.svd(inl - centre, full_matrices=False)
    normal = vt[2] if vt[2] @ plane[:3] >= 0 else -vt[2]
    return np.append(normal, -normal @ centre)


def table_pixels(
    height_m: np.ndarray,
    pixel_index: np.ndarray,
    image_shape: tuple[int, int],
    object_max_m: float,
    cfg: TableConfig,
) -> np.ndarray:
    """Which points are the table: (M,) bool over ``height_m``.

    Args:
        height_m: (M,) float64 height of every valid point above the table's plane, metres.
        pixel_index: (M,) int64 flat pixel of every point, ``row * W + col``.
        image_shape: ``(H, W)`` of the frame.
        object_max_m: points from ``2 * plane_distance_m`` to this high are objects, metres.
        cfg: parameters (``plane_distance_m``, ``gap_px``).

    The table is one region of the image: its pixels on the plane and the pixels of what
    stands on it (objects split a cluttered desk into pieces, and occlude the desk behind
    them, but their pixels join the pieces). Of the regions of plane and object pixels the
    table is the one with the most plane pixels; plane pixels elsewhere (the line where a
    wall crosses the plane's extension, another surface at the same height) are not table.
    """
    h, w = image_shape
    on: np.ndarray = np.abs(height_m) < cfg.plane_distance_m
    above = (height_m >= 2 * cfg.plane_distance_m) & (height_m < object_max_m)
    mask = np.zeros(h * w, dtype=np.uint8)
    mask[pixel_index[on | above]] = 1
    k = max(1, cfg.gap_px)
    mask2d = cv2.morphologyEx(mask.reshape(h, w), cv2.MORPH_CLOSE, np.ones((k, k), np.uint8))
    n, comp = cv2.connectedComponents(mask2d, connectivity=8)
    if n <= 1 or not np.any(on):
        return on
    comp_of = np.asarray(comp).reshape(-1)[pixel_index]
    best = int(np.argmax(np.bincount(comp_of[on], minlength=n)[1:])) + 1
    table: np.ndarray = on & (comp_of == best)
    return table


def table_extent_mask(uv: np.ndarray, table_uv: np.ndarray, cfg: TableConfig) -> np.ndarray:
    """Which of ``uv`` (M, 2) fall inside the table's extent, (M,) bool.

    Args:
        uv: (M, 2) float64 points projected on the table, metres, table frame.
        table_uv: (K, 2) float64 the table's own points, projected the same way.
        cfg: parameters (``table_cell_m``, ``min_patch_cells``).

    The extent is the convex hull of every patch of grid cells holding table points (after
    closing one-cell gaps) that holds at least ``min_patch_cells`` cells.
    """
    extent = _patch_grid(table_uv, cfg.table_cell_m, cfg.min_patch_cells)
    if extent is None:
        return np.zeros(len(uv), dtype=bool)
    return _inside(uv, extent[0], extent[1], cfg.table_cell_m)


def thin_layer_beyond(
    beyond_uv: np.ndarray,
    beyond_height_m: np.ndarray,
    beyond_points: np.ndarray,
    anchor_points: np.ndarray,
    cfg: TableConfig,
) -> np.ndarray:
    """Which points beyond the table's extent are a thin layer lying on the table, (M,) bool.

    The table's extent is the hull of the table that is *seen*; books and DVD cases lying
    flat at the edge of the view or of a pile cover the table under them, so their footprint
    reaches beyond it. A point beyond the extent is kept when the column of beyond points
    over its ``table_cell_m`` cell spans less than ``thin_max_m`` in height (a level layer,
    not a wall or an object's side standing up) and its layer joins, through points no
    farther than ``join_m`` apart (Open3D's DBSCAN), the anchors: the table's points and
    the objects inside its extent.

    Args:
        beyond_uv: (M, 2) float64 the beyond points projected on the table, metres.
        beyond_height_m: (M,) float64 their heights above the table, metres.
        beyond_points: (M, 3) float64 the same points, metres, world frame.
        anchor_points: (A, 3) float64 the table's points and the objects inside its extent.
        cfg: parameters (``table_cell_m``, ``thin_max_m``, ``join_m``).
    """
    m = len(beyond_points)
    if m == 0 or len(anchor_points) == 0:
        return np.zeros(m, dtype=bool)
    _, col = np.unique(_cell_keys(beyond_uv, cfg.table_cell_m), return_inverse=True)
    col = col.reshape(-1)
    low = np.full(int(col.max()) + 1, np.inf)
    high = np.full(int(col.max()) + 1, -np.inf)
    np.minimum.at(low, col, beyond_height_m)
    np.maximum.at(high, col, beyond_height_m)
    thin: np.ndarray = (high - low)[col] < cfg.thin_max_m
    layer = np.flatnonzero(thin)
    near = (
        in_box(
            anchor_points,
            column_min(beyond_points[layer]) - cfg.join_m,
            column_max(beyond_points[layer]) + cfg.join_m,
        )
        if len(layer)
        else np.zeros(0, dtype=bool)
    )
    if not np.any(near):
        return np.zeros(m, dtype=bool)
    import open3d as o3d

    # the layer and the nearby anchors on a grid of half the joining distance: DBSCAN over
    # the voxel centres; a cluster holding an anchor voxel is joined to the table
    step = cfg.join_m / 2
    both = np.concatenate([beyond_points[layer], anchor_points[near]])
    uniq, first, vox = np.unique(_cell_keys(both, step), return_index=True, return_inverse=True)
    vox = vox.reshape(-1)
    is_anchor = np.zeros(len(uniq), dtype=bool)
    is_anchor[vox[len(layer) :]] = True
    centres = (np.floor(both[first] / step) + 0.5) * step
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centres))
    with open3d_seeded(cfg.seed):
        cluster = np.asarray(pcd.cluster_dbscan(eps=cfg.join_m, min_points=1))
    joined = np.zeros(int(cluster.max()) + 1, dtype=bool)
    joined[cluster[is_anchor]] = True
    out = np.zeros(m, dtype=bool)
    out[layer] = joined[cluster[vox[: len(layer)]]]
    return out


def _cell_keys(points: np.ndarray, cell_m: float) -> np.ndarray:
    """(N,) int64 one key per grid cell of edge ``cell_m`` of ``points`` (N, D)."""
    ij = np.floor(points / cell_m).astype(np.int64)
    ij -= column_min(ij)
    span = column_max(ij) + 1
    key: np.ndarray = ij[:, 0]
    for d in range(1, ij.shape[1]):
        key = key * span[d] + ij[:, d]
    return key


def noise_height_threshold(
    heights_m: np.ndarray, ceiling_m: float, floor_m: float, noise_factor: float
) -> float:
    """Height above the table (metres) a point needs to be an object's rather than the table's.

    ``noise_factor`` × the table's depth noise, estimated robustly as 1.4826 × the median
    absolute height of the points within ``ceiling_m`` of the plane, kept within
    ``floor_m`` … ``ceiling_m``: noisy depth keeps the full margin, clean depth keeps the
    lowest millimetres of the objects (the blades of scissors, the inside of a bowl, the
    bottom of every object's side). Fewer than 100 points near the plane: ``ceiling_m``.

    Args:
        heights_m: (N,) signed heights of the valid points above the table's plane, metres.
        ceiling_m: the margin noisy depth needs, metres.
        floor_m: the least margin, metres.
        noise_factor: margin in units of the noise's standard deviation.
    """
    h = np.asarray(heights_m, dtype=np.float64)
    near = np.abs(h[np.isfinite(h)])
    near = near[near < ceiling_m]
    if len(near) < 100:
        return float(ceiling_m)
    sigma = 1.4826 * float(np.median(near))
    return float(np.clip(noise_factor * sigma, floor_m, ceiling_m))
