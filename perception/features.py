"""Features of a segment for the uncertainty ranker (dialog paper §V-B, eq. (2) and more).

The six features of eq. (2) are Shannon entropies of normalised histograms divided by the
maximum entropy ``ln M`` of their ``M`` bins, so they lie in 0…1:

- ``hue``: 30-bin histogram of the segment's colour hue;
- ``scene_occupancy``: points per 10 mm voxel of a grid over the whole scene;
- ``box_occupancy``: points per 10 mm voxel inside the segment's oriented box;
- ``slice_0``, ``slice_1``, ``slice_2``: points per 10 mm slice along each box axis.

The oriented box is gravity-aligned: its third axis is the supporting plane's normal, the
first two are the principal directions of the points projected on the plane, the longer first.
The scene grid is aligned with the table frame (:meth:`SceneCloud.table_axes`), so it is the
same for camera-frame recordings (mOSD) and the twin's z-up world.

The others, each for what it tells apart (the ROC AUC evidence is in docs/tuning.md):

- ``adjacency``: share of the points within 10 mm of another segment (fragments touch others);
- ``log_points``: natural log of the number of points (fragments are small);
- ``planarity``: smallest eigenvalue of the point covariance over their sum (a single face of
  a box is flat);
- ``neighbour_color_dist``: CIE Lab distance between the mean colours of the segment and of
  the segment it borders most (100 when it borders none; a like-coloured neighbour is likely
  the same object);
- ``top_height_m``: 95th percentile of the height above the table, metres;
- ``elongation``: middle over largest covariance eigenvalue (a sliver of an object is thin);
- ``near_color_dist``: Lab distance between the mean colours of the segment and of the most
  similar segment whose closest point is within 5 cm (100 if none) — the parts of an object
  split by a gap in the depth (cylinders, occlusions) are not adjacent but close and alike;
- ``top_spread``: spread of the per-cell top heights over the segment's height (two objects
  of different heights in one segment), see :func:`footprint_features`;
- ``footprint_solidity``: occupied share of the convex hull of the footprint on the table
  (two objects in one segment leave a hollow hull);
- ``inner_valley_share``, ``convex_share``, ``smooth_seam_share``, ``valley_seam_share``: the
  creases inside the segment and along its seams (:mod:`perception.crease_features`): two
  objects in one segment meet in a valley, a fragment continues smoothly into its neighbour.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np
from scipy.spatial import cKDTree

from perception.convexity import ConvexityConfig, cloud_normals
from perception.crease_features import CREASE_FEATURES, crease_features
from perception.types import SceneCloud

#: Names of the entries of :func:`segment_features`, in order.
FEATURE_NAMES: tuple[str, ...] = (
    "hue",
    "scene_occupancy",
    "box_occupancy",
    "slice_0",
    "slice_1",
    "slice_2",
    "adjacency",
    "log_points",
    "planarity",
    "neighbour_color_dist",
    "top_height_m",
    "elongation",
    "near_color_dist",
    "top_spread",
    "footprint_solidity",
    *CREASE_FEATURES,
)
#: Bumped whenever a feature changes meaning; saved models of another version are refused.
FEATURE_VERSION = 5
#: The entries of eq. (2); the others were added because they raised the AUC (module doc).
PAPER_FEATURES: tuple[str, ...] = FEATURE_NAMES[:6]

HUE_BINS = 30
VOXEL_M = 0.01
ADJACENT_M = 0.01
NO_NEIGHBOUR_COLOR_DIST = 100.0
#: Segments whose closest points are at most this far apart count as near each other.
NEAR_M = 0.05
#: Side of the table-plane cells of the footprint features, metres.
FOOTPRINT_CELL_M = 0.01
#: At most this many points of a segment are used to measure its gap to another.
GAP_SAMPLES = 400


class LabelledCloud(Protocol):
    """What the features need of a segmentation: its cloud and per-point labels."""

    cloud: SceneCloud
    labels: np.ndarray


def normalised_entropy(counts: np.ndarray, n_bins: int) -> float:
    """Entropy of a histogram divided by ``ln n_bins`` (0 when ``n_bins`` ≤ 1 or empty).

    Args:
        counts: non-negative counts of the occupied bins (empty bins may be left out).
        n_bins: the number of bins M of the histogram, occupied or not.
    """
    c = np.asarray(counts, dtype=np.float64)
    c = c[c > 0]
    total = c.sum()
    if n_bins <= 1 or total <= 0:
        return 0.0
    p = c / total
    h = float(-(p * np.log(p)).sum())
    return min(max(h / float(np.log(n_bins)), 0.0), 1.0)


def hue_of(colors: np.ndarray) -> np.ndarray:
    """(N,) float64 hue in degrees 0…360 of (N, 3) RGB colours in 0…1."""
    rgb = np.ascontiguousarray(np.clip(colors, 0.0, 1.0), dtype=np.float32).reshape(-1, 1, 3)
    if rgb.shape[0] == 0:
        return np.zeros(0, dtype=np.float64)
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    return np.asarray(hsv[:, 0, 0], dtype=np.float64)


def gravity_box_axes(points: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(3, 3) rows = box axes: longer horizontal, shorter horizontal, ``up``.

    Args:
        points: (N, 3) float64 segment points, metres.
        up: (3,) unit normal of the supporting plane.
    """
    up = np.asarray(up, dtype=np.float64)
    up = up / max(float(np.linalg.norm(up)), 1e-12)
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(up, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    if points.shape[0] >= 3:
        flat = np.stack([points @ e1, points @ e2], axis=1)
        flat = flat - flat.mean(axis=0)
        _, vecs = np.linalg.eigh(flat.T @ flat)
        major = vecs[:, 1]
        a1 = major[0] * e1 + major[1] * e2
        a1 /= np.linalg.norm(a1)
    else:
        a1 = e1
    a2 = np.cross(up, a1)
    return np.stack([a1, a2, up])


def _voxel_counts(coords: np.ndarray, origin: np.ndarray, size_m: float) -> np.ndarray:
    idx = np.floor((coords - origin) / size_m).astype(np.int64)
    idx -= idx.min(axis=0)
    dims = idx.max(axis=0) + 1
    flat = (idx[:, 0] * dims[1] + idx[:, 1]) * dims[2] + idx[:, 2]
    _, counts = np.unique(flat, return_counts=True)
    return counts


def _n_cells(extent: np.ndarray, size_m: float) -> np.ndarray:
    return np.asarray(np.maximum(np.floor(extent / size_m).astype(np.int64) + 1, 1))


def entropy_features(
    points: np.ndarray,
    colors: np.ndarray,
    scene_min: np.ndarray,
    scene_max: np.ndarray,
    up: np.ndarray,
    scene_axes: np.ndarray | None = None,
) -> np.ndarray:
    """The six normalised entropies of eq. (2) of one segment.

    Args:
        points: (N, 3) float64 positions of the segment's points, metres.
        colors: (N, 3) RGB in 0…1 of the same points.
        scene_min: (3,) lower corner of the scene grid (all points of the cloud), metres,
            in the frame of ``scene_axes``.
        scene_max: (3,) upper corner of the scene grid, metres, same frame.
        up: (3,) unit normal of the supporting plane.
        scene_axes: (3, 3) rows = axes of the scene grid (the table frame,
            :meth:`SceneCloud.table_axes`, so the grid does not depend on whether the input
            frame is the camera's or a z-up world); ``None``: the input frame's axes.

    Returns:
        (6,) float64 in 0…1: hue, scene occupancy, box occupancy, slices along the 3 box axes.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[0] == 0:
        return np.zeros(6, dtype=np.float64)
    hue_counts, _ = np.histogram(hue_of(colors), bins=HUE_BINS, range=(0.0, 360.0))
    f_hue = normalised_entropy(hue_counts, HUE_BINS)
    scene_cells = int(np.prod(_n_cells(np.asarray(scene_max) - np.asarray(scene_min), VOXEL_M)))
    in_scene = pts if scene_axes is None else pts @ np.asarray(scene_axes, dtype=np.float64).T
    f_scene = normalised_entropy(
        _voxel_counts(in_scene, np.asarray(scene_min), VOXEL_M), scene_cells
    )
    axes = gravity_box_axes(pts, up)
    local = pts @ axes.T
    lo = local.min(axis=0)
    cells = _n_cells(local.max(axis=0) - lo, VOXEL_M)
    f_box = normalised_entropy(_voxel_counts(local, lo, VOXEL_M), int(np.prod(cells)))
    slices = []
    for k in range(3):
        idx = np.floor((local[:, k] - lo[k]) / VOXEL_M).astype(np.int64)
        slices.append(normalised_entropy(np.bincount(idx), int(cells[k])))
    return np.array([f_hue, f_scene, f_box, *slices], dtype=np.float64)


def shape_features(points: np.ndarray) -> tuple[float, float]:
    """``(planarity, elongation)`` of (N, 3) points from their covariance eigenvalues."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 3:
        return 0.0, 0.0
    x = pts - pts.mean(axis=0)
    ev = np.clip(np.linalg.eigvalsh(x.T @ x / len(pts)), 0.0, None)
    total = float(ev.sum())
    if total <= 1e-18:
        return 0.0, 0.0
    return float(ev[0] / total), float(ev[1] / max(float(ev[2]), 1e-18))


def lab_of(colors: np.ndarray) -> np.ndarray:
    """(N, 3) float64 CIE Lab of (N, 3) RGB colours in 0…1."""
    rgb = np.ascontiguousarray(np.clip(colors, 0.0, 1.0), dtype=np.float32).reshape(-1, 1, 3)
    if rgb.shape[0] == 0:
        return np.zeros((0, 3), dtype=np.float64)
    return np.asarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab).reshape(-1, 3), dtype=np.float64)


def neighbour_labels(
    points: np.ndarray, labels: np.ndarray, radius_m: float = ADJACENT_M, k: int = 8
) -> np.ndarray:
    """(N, k) int64: labels of each point's ``k`` nearest neighbours within ``radius_m``.

    Background points (label 0) are neither queried nor returned; missing entries are -1.
    """
    pts = np.asarray(points, dtype=np.float64)
    lab = np.asarray(labels).astype(np.int64)
    out = np.full((len(lab), k), -1, dtype=np.int64)
    fg = np.flatnonzero(lab > 0)
    if len(fg) < 2:
        return out
    kk = min(k, len(fg))
    dist, idx = cKDTree(pts[fg]).query(pts[fg], k=kk, distance_upper_bound=radius_m)
    dist = dist.reshape(len(fg), kk)
    idx = idx.reshape(len(fg), kk)
    valid = np.isfinite(dist)
    nl = np.where(valid, lab[fg][np.where(valid, idx, 0)], -1)
    out[fg, :kk] = nl
    return out


def segment_gaps(
    points: np.ndarray, labels: np.ndarray, samples: int = GAP_SAMPLES
) -> dict[tuple[int, int], float]:
    """Distance between the closest points of every pair of segments, metres.

    Args:
        points: (N, 3) float64 positions, metres.
        labels: (N,) int segment labels, 0 = background (left out).
        samples: at most this many evenly spaced points of one segment of each pair are
            queried against a KD-tree of the other's (the gap is then an upper bound, within
            about a point spacing of the exact one).

    Returns:
        ``{(a, b): gap}`` for every ordered pair ``a != b`` of segment ids.
    """
    pts = np.asarray(points, dtype=np.float64)
    lab = np.asarray(labels)
    ids = [int(i) for i in np.unique(lab) if i > 0]
    members = {i: pts[lab == i] for i in ids}
    trees = {i: cKDTree(members[i]) for i in ids}
    out: dict[tuple[int, int], float] = {}
    for k, a in enumerate(ids):
        for b in ids[k + 1 :]:
            pb = members[b]
            step = max(1, len(pb) // max(samples, 1))
            gap = float(trees[a].query(pb[::step], k=1)[0].min())
            out[(a, b)] = out[(b, a)] = gap
    return out


def footprint_features(
    points_table: np.ndarray, cell_m: float = FOOTPRINT_CELL_M
) -> tuple[float, float]:
    """``(top_spread, footprint_solidity)`` of a segment's points in the table frame.

    The points are binned into ``cell_m`` cells of the table plane. ``top_spread`` is the
    standard deviation of the highest point of each cell over the segment's height range
    (two objects of different heights in one segment spread their tops); the solidity is
    the share of the footprint's convex hull (cells, plus half its perimeter for the cells'
    own extent) that holds points (two objects side by side leave notches).

    Args:
        points_table: (N, 3) float64 points in the table frame (z up from the plane), metres.
        cell_m: cell side, metres.
    """
    pts = np.asarray(points_table, dtype=np.float64)
    if len(pts) < 3:
        return 0.0, 1.0
    cell = np.floor(pts[:, :2] / cell_m).astype(np.int64)
    cell -= cell.min(axis=0)
    span = int(cell[:, 1].max()) + 1
    keys, inverse = np.unique(cell[:, 0] * span + cell[:, 1], return_inverse=True)
    inverse = inverse.reshape(-1)
    cells = np.stack([keys // span, keys % span], axis=1)
    top = np.full(len(cells), -np.inf)
    np.maximum.at(top, inverse, pts[:, 2])
    spread = float(np.std(top) / max(float(top.max() - pts[:, 2].min()), 1e-3))
    solidity = 1.0
    if len(cells) >= 3:
        hull = cv2.convexHull(cells.astype(np.float32))
        area = cv2.contourArea(hull) + 0.5 * cv2.arcLength(hull, True) + 1.0
        solidity = min(len(cells) / area, 1.0)
    return spread, solidity


@dataclass
class _Context:
    """Scene-wide values shared by the features of every segment."""

    scene_min: np.ndarray
    scene_max: np.ndarray
    up: np.ndarray
    table_axes: np.ndarray
    height: np.ndarray
    lab: np.ndarray
    neighbours: np.ndarray
    mean_lab: dict[int, np.ndarray]
    gaps: dict[tuple[int, int], float]
    creases: dict[int, np.ndarray]


def _context(seg: LabelledCloud) -> _Context:
    pts = np.asarray(seg.cloud.points_world, dtype=np.float64)
    labels = np.asarray(seg.labels)
    lab = lab_of(np.asarray(seg.cloud.colors))
    mean_lab = {int(i): lab[labels == i].mean(axis=0) for i in np.unique(labels) if i > 0}
    axes = seg.cloud.table_axes()
    in_table = pts @ axes.T
    # the creases' supervoxel grid in the table frame from just below the cloud's corner:
    # the same for any frame the cloud comes in
    corner = (in_table.min(axis=0) if len(pts) else np.zeros(3)) - 1e-6
    return _Context(
        scene_min=in_table.min(axis=0) if len(pts) else np.zeros(3),
        scene_max=in_table.max(axis=0) if len(pts) else np.zeros(3),
        up=np.asarray(seg.cloud.plane[:3], dtype=np.float64),
        table_axes=axes,
        height=seg.cloud.height_above_plane(),
        lab=lab,
        neighbours=neighbour_labels(pts, labels),
        mean_lab=mean_lab,
        gaps=segment_gaps(pts, labels),
        creases=crease_features(
            in_table - corner,
            np.asarray(seg.cloud.colors),
            labels,
            seg.cloud.camera_world @ axes.T - corner,
            normals=cloud_normals(seg.cloud, ConvexityConfig().normal_radius_m) @ axes.T,
        ),
    )


def _features(seg: LabelledCloud, segment_id: int, ctx: _Context) -> np.ndarray:
    mask = np.asarray(seg.labels) == segment_id
    n = int(np.count_nonzero(mask))
    if n == 0:
        return np.zeros(len(FEATURE_NAMES), dtype=np.float64)
    pts = np.asarray(seg.cloud.points_world, dtype=np.float64)[mask]
    ent = entropy_features(
        pts,
        np.asarray(seg.cloud.colors)[mask],
        ctx.scene_min,
        ctx.scene_max,
        ctx.up,
        scene_axes=ctx.table_axes,
    )
    nb = ctx.neighbours[mask]
    other = (nb > 0) & (nb != segment_id)
    adjacency = float(other.any(axis=1).mean())
    color_dist = NO_NEIGHBOUR_COLOR_DIST
    if other.any():
        vals, counts = np.unique(nb[other], return_counts=True)
        main = int(vals[int(np.argmax(counts))])
        color_dist = float(np.linalg.norm(ctx.mean_lab[segment_id] - ctx.mean_lab[main]))
    planarity, elongation = shape_features(pts)
    top = float(np.percentile(ctx.height[mask], 95))
    near = [
        float(np.linalg.norm(ctx.mean_lab[segment_id] - ctx.mean_lab[b]))
        for (a, b), gap in ctx.gaps.items()
        if a == segment_id and gap <= NEAR_M
    ]
    near_dist = min(near, default=NO_NEIGHBOUR_COLOR_DIST)
    in_table = pts @ ctx.table_axes.T
    in_table[:, 2] = ctx.height[mask]
    spread, solidity = footprint_features(in_table)
    return np.array(
        [
            *ent,
            adjacency,
            float(np.log(n)),
            planarity,
            color_dist,
            top,
            elongation,
            near_dist,
            spread,
            solidity,
            *ctx.creases[segment_id],
        ],
        dtype=np.float64,
    )


def segment_features(seg: LabelledCloud, segment_id: int) -> np.ndarray:
    """Feature vector (:data:`FEATURE_NAMES`) of one segment of a segmentation.

    Args:
        seg: a segmentation (``cloud`` and ``labels`` (N,) int32, 0 = background).
        segment_id: the label of the segment (≥ 1).

    Returns:
        (len(FEATURE_NAMES),) float64; zeros for a segment without points.
    """
    if len(seg.cloud.points_world) == 0:
        return np.zeros(len(FEATURE_NAMES), dtype=np.float64)
    return _features(seg, segment_id, _context(seg))


def all_segment_features(seg: LabelledCloud) -> tuple[list[int], np.ndarray]:
    """Features of every segment: (sorted segment ids, (S, F) float64)."""
    labels = np.asarray(seg.labels)
    ids = [int(i) for i in np.unique(labels) if i > 0]
    if not ids:
        return [], np.zeros((0, len(FEATURE_NAMES)), dtype=np.float64)
    ctx = _context(seg)
    return ids, np.stack([_features(seg, i, ctx) for i in ids])
