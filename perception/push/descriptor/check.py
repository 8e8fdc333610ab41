"""How well a learned object, moved by a candidate motion, explains a frame (:func:`check_match`)
and whether that is a match (:func:`accepted`, :func:`clean`, :func:`retry_accepted`).

The distance is taken over the learned points the camera can see after the motion (not those
turned away or behind an occluder), most of them must be inliers, and the depth-continuous
surface of the object's colours that the match lies on must fit the learned object's box."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.spatial import cKDTree

from perception.push.cloud import OrganisedCloud, axis_depth
from perception.push.colour_icp import ColourTree, IcpConfig, chroma_histogram, transform
from perception.push.descriptor.config import DescriptorConfig
from perception.push.descriptor.rfch import LearnedView


@dataclass(frozen=True)
class Check:
    """How well a learned object, moved by a candidate motion, explains a frame.

    Each moved learned point is projected into the frame and compared with the surface the
    camera saw there: it is *hidden* when it lies behind that surface (turned away or covered
    by something in front) or outside the image, a *violation* when it lies in front of it
    (the camera would have seen it there) and *seen* otherwise.

    Attributes:
        visible: share of the learned points that are seen or violations.
        score_m: mean 6-D distance (position + weighted colour, truncated at the ICP
            correspondence limit) of the visible points to the frame, metres.
        inliers: share of the visible points closer than the inlier distance (6-D).
        violations: share of the visible points in front of the seen surface.
        extent: area of the depth-continuous surfaces of the object's colours that the
            matched image region belongs to, over the region's area: about 1 for the object,
            more when it was fitted into part of a larger blob of its colour (or turned).
        outside: share of those surfaces' points that, moved back to where the object was
            learned, fall outside the learned points' box (plus a margin): a blob larger
            than the object.
        colour_violations: share of the visible points that are violations in front of a
            surface of their own colour (see ``DescriptorConfig.max_colour_violations``).
        lift_m: how much higher the moved points' lowest part (5th percentile of their
            height, world z) lies than the learned points' (where the object stood), metres.
        sunk: share of the moved points more than ``DescriptorConfig.sink_tolerance_m``
            under the supporting plane (0 when no plane was given).
    """

    visible: float
    score_m: float
    inliers: float
    violations: float
    extent: float
    outside: float
    colour_violations: float = 0.0
    lift_m: float = 0.0
    sunk: float = 0.0


def same_colour(
    cloud: OrganisedCloud, idx: np.ndarray, chroma: np.ndarray, tol: float
) -> np.ndarray:
    """(N,) bool: the frame's pixel ``idx`` of each point is of the point's colour (within
    ``tol`` in normalised RGB; never at a pixel without colour)."""
    frame_chroma = np.nan_to_num(cloud.chroma[idx], nan=np.inf)
    return np.asarray(np.linalg.norm(frame_chroma - chroma, axis=1) < tol)


def visibility(
    moved: np.ndarray, cloud: OrganisedCloud, tol_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat pixel index of each moved point, and whether it is *seen* (within ``tol_m`` of
    the surface the camera saw there along the ray) or a *violation* (in front of it); the
    rest are hidden (behind that surface, or outside the image or valid depth)."""
    idx, inside = cloud.project(moved)
    Tc = cloud.T_world_cam
    z = axis_depth(moved, Tc)
    z_seen = np.nan_to_num(axis_depth(cloud.points_world[idx], Tc), nan=np.inf)
    ok_px = inside & cloud.valid[idx]
    violation = ok_px & (z < z_seen - tol_m)
    seen = ok_px & (np.abs(z - z_seen) <= tol_m)
    return idx, seen, violation


def check_match(
    points: np.ndarray,
    chroma: np.ndarray,
    T: np.ndarray,
    cloud: OrganisedCloud,
    tree: ColourTree,
    usable: np.ndarray,
    config: DescriptorConfig,
    icp: IcpConfig,
    view: LearnedView | None = None,
    plane: np.ndarray | None = None,
) -> Check:
    """Measure a candidate motion of the learned points against a frame (see :class:`Check`).

    Args:
        points: (N, 3) learned points, world frame.
        chroma: (N, 3) their normalised RGB.
        T: (4, 4) candidate motion.
        cloud: the frame's cloud.
        tree: colour KD-tree of the frame's usable points.
        usable: (H*W,) bool, valid and above the table.
        config: descriptor parameters (tolerances).
        icp: colour weight and correspondence limit.
        view: the learned object's view (with ``box_learned_view``, what lies outside the
            learned box where the camera could not see then does not count).
        plane: (4,) the frame's supporting plane (unit normal up), for ``Check.sunk``.
    """
    h, w = cloud.image_shape
    moved = transform(T, points)
    idx, seen, violation = visibility(moved, cloud, config.depth_tolerance_m)
    vis = seen | violation
    n = max(1, len(points))
    if vis.sum() < 10:
        return Check(float(vis.sum() / n), icp.max_correspondence_m, 0.0, 1.0, np.inf, 1.0)
    dmax = icp.max_correspondence_m
    d, _ = tree.query(moved[vis], chroma[vis], dmax)
    trunc = np.minimum(d, dmax)
    seen_sil = np.zeros((h, w), np.uint8)
    srows, scols = np.divmod(idx[seen], w)
    seen_sil[srows, scols] = 1
    closed = cv2.morphologyEx(seen_sil, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    bins = config.colour_bins
    main = main_colours(chroma, bins, config.box_colour_mass)[colour_bin(chroma, bins)]
    ext, comp = _extent(closed > 0, chroma[main], cloud, usable, config)
    outside = 1.0
    if len(comp):
        # the surface found, taken back to where the object was learned, must fit its box
        back = transform(np.linalg.inv(T), cloud.points_world[comp])
        lo = points.min(axis=0) - config.box_margin_m
        hi = points.max(axis=0) + config.box_margin_m
        off_box = np.any((back < lo) | (back > hi), axis=1)
        if view is not None and config.box_learned_view:
            # the object may extend where the camera could not see it when it was learned,
            # but not below the table it stood on (hidden too; world z is up)
            floor = lo[2]
            if config.box_hidden_to_table and view.table_z is not None:
                floor = min(floor, view.table_z)
            above = back[:, 2] >= floor
            off_box &= ~(above & view.hidden(back, config.depth_tolerance_m))
        outside = float(np.mean(off_box))
    own = violation & same_colour(cloud, idx, chroma, config.colour_tolerance)
    sunk = 0.0
    if plane is not None:
        sunk = float(np.mean(moved @ plane[:3] + plane[3] < -config.sink_tolerance_m))
    return Check(
        visible=float(vis.sum() / n),
        score_m=float(np.mean(trunc)),
        inliers=float(np.mean(d < icp.inlier_m)),
        violations=float(violation.sum() / vis.sum()),
        extent=ext,
        outside=outside,
        colour_violations=float(own.sum() / vis.sum()),
        lift_m=float(np.percentile(moved[:, 2], 5) - np.percentile(points[:, 2], 5)),
        sunk=sunk,
    )


def _extent(
    region: np.ndarray,
    chroma: np.ndarray,
    cloud: OrganisedCloud,
    usable: np.ndarray,
    config: DescriptorConfig,
) -> tuple[float, np.ndarray]:
    """Area of the depth-continuous (with ``box_colour_edges``, also colour-continuous)
    surfaces of the object's colours touching ``region``.

    Over the area of ``region`` itself (both counted on pixels of the object's colours),
    within a window three times the region's size; and the flat pixel indices of those
    surfaces.
    """
    h, w = cloud.image_shape
    rows, cols = np.nonzero(region)
    none = np.zeros(0, dtype=np.int64)
    if not len(rows):
        return float("inf"), none
    rh, rw = rows.max() - rows.min() + 1, cols.max() - cols.min() + 1
    r0, r1 = max(0, rows.min() - rh), min(h, rows.max() + rh + 1)
    c0, c1 = max(0, cols.min() - rw), min(w, cols.max() + rw + 1)
    sub = np.zeros((h, w), dtype=bool)
    sub[r0:r1, c0:c1] = True
    flat = np.flatnonzero(sub.reshape(-1) & usable)
    ok = np.zeros(h * w, dtype=bool)
    if len(flat):
        d, _ = cKDTree(chroma).query(
            cloud.chroma[flat], distance_upper_bound=config.colour_tolerance
        )
        ok[flat[np.isfinite(d)]] = True
    zz = camera_depth(cloud)[r0:r1, c0:c1]
    jump = _edge_pixels(
        np.abs(np.diff(zz, axis=1)), np.abs(np.diff(zz, axis=0)), config.depth_jump_m
    )
    if config.box_colour_edges:
        # and where the colour changes: a many-coloured object's faces are joined only
        # through the object itself, not through a neighbour of one of its colours
        cc = np.nan_to_num(cloud.chroma.reshape(h, w, 3)[r0:r1, c0:c1], nan=0.0)
        dc_r = np.linalg.norm(np.diff(cc, axis=1), axis=2)
        dc_d = np.linalg.norm(np.diff(cc, axis=0), axis=2)
        jump |= _edge_pixels(dc_r, dc_d, config.colour_tolerance)
    if config.box_crease_deg > 0.0:
        jump |= concave_creases(
            cloud.points_world.reshape(h, w, 3)[r0:r1, c0:c1],
            cloud.T_world_cam[:3, 3],
            config.box_crease_deg,
        )
    mask = ok.reshape(h, w)[r0:r1, c0:c1] & ~jump
    _n, lab = cv2.connectedComponents(mask.astype(np.uint8), connectivity=4)
    reg = region[r0:r1, c0:c1] & mask
    if not reg.any():
        return float("inf"), none
    touched = np.unique(lab[reg])
    touched = touched[touched > 0]
    comp = np.isin(lab, touched)
    rr, cc = np.nonzero(comp)
    return float(comp.sum() / reg.sum()), (rr + r0) * w + (cc + c0)


def concave_creases(points: np.ndarray, camera: np.ndarray, max_deg: float) -> np.ndarray:
    """(H, W) bool: pixels of an organised (H, W, 3) cloud on either side of a concave
    crease, where the surface normals (of each pixel's forward differences, turned towards
    ``camera``, (3,)) of neighbouring pixels differ by more than ``max_deg`` and turn towards
    each other across the step (``(n_b - n_a) . (p_b - p_a) < 0``: on the whole each pixel
    lies in front of the other's tangent plane): an inner corner, where one surface meets
    another that rises behind it. An object's own edges seen from outside are convex and
    not cut. Pixels without a normal (an invalid neighbour) are not cut."""
    h, w = points.shape[:2]
    normals = np.full((h, w, 3), np.nan)
    if h >= 2 and w >= 2:
        p = points[:-1, :-1]
        n = np.cross(points[:-1, 1:] - p, points[1:, :-1] - p)
        with np.errstate(invalid="ignore", divide="ignore"):
            n = n / np.linalg.norm(n, axis=2, keepdims=True)
            towards = np.sum(n * (np.asarray(camera, dtype=np.float64) - p), axis=2)
        normals[:-1, :-1] = np.where(towards[..., None] < 0.0, -n, n)
    cos_max = np.cos(np.radians(max_deg))

    def step(na: np.ndarray, nb: np.ndarray, pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            bent = np.sum(na * nb, axis=2) < cos_max
            concave = np.sum((nb - na) * (pb - pa), axis=2) < 0.0
        cut: np.ndarray = (bent & concave).astype(np.float64)  # nan compares false: not cut
        return cut

    right = step(normals[:, :-1], normals[:, 1:], points[:, :-1], points[:, 1:])
    down = step(normals[:-1, :], normals[1:, :], points[:-1, :], points[1:, :])
    return _edge_pixels(right, down, 0.5)


def _edge_pixels(step_right: np.ndarray, step_down: np.ndarray, limit: float) -> np.ndarray:
    """(H, W) bool: pixels on either side of a step above ``limit`` to their right
    neighbour (``step_right``, (H, W-1)) or the one below (``step_down``, (H-1, W))."""
    h, w = step_down.shape[0] + 1, step_right.shape[1] + 1
    edge = np.zeros((h, w), dtype=bool)
    right, down = step_right > limit, step_down > limit
    edge[:, 1:] |= right
    edge[:, :-1] |= right
    edge[1:, :] |= down
    edge[:-1, :] |= down
    return edge


def camera_depth(cloud: OrganisedCloud) -> np.ndarray:
    """(H, W) depth of every pixel along the camera's axis, metres (0 where invalid)."""
    h, w = cloud.image_shape
    z = axis_depth(cloud.points_world, cloud.T_world_cam)
    return np.asarray(np.nan_to_num(z, nan=0.0).reshape(h, w))


def depth_cuts(z: np.ndarray, jump_m: float) -> np.ndarray:
    """(H, W) bool: pixels whose depth differs by more than ``jump_m`` from the pixel left
    of or above them (so that connected regions split there)."""
    cut = np.zeros(z.shape, dtype=bool)
    cut[:, 1:] |= np.abs(np.diff(z, axis=1)) > jump_m
    cut[1:, :] |= np.abs(np.diff(z, axis=0)) > jump_m
    return cut


def accepted(c: Check, config: DescriptorConfig, outside_learned: float = 0.0) -> bool:
    """Whether a candidate passes every test of :class:`DescriptorConfig` (for a model whose
    own surface left ``outside_learned`` outside its box when it was learned)."""
    allowance = 0.0
    if clean(c, config):
        # a clean fit resting as the object rested (see box_learned_extent)
        allowance = max(0.0, min(config.box_learned_extent, outside_learned))
    close = c.score_m < config.accept_distance_m or (
        c.score_m < config.clear_distance_m and c.violations <= config.clear_violations
    )
    return (
        c.visible >= config.min_visible
        and close
        and c.inliers >= config.min_inliers
        and c.outside <= config.max_outside + allowance
        and c.sunk <= config.max_sunk
        and (
            c.colour_violations <= config.max_colour_violations
            or abs(c.lift_m) <= config.rest_tolerance_m
        )
    )


def clean(c: Check, config: DescriptorConfig) -> bool:
    """Whether a fit is clean: at most ``clear_violations`` of its visible points in front of
    the seen surface, resting as the learned object did (|lift| within ``rest_tolerance_m``)."""
    return c.violations <= config.clear_violations and abs(c.lift_m) <= config.rest_tolerance_m


def retry_accepted(c: Check, config: DescriptorConfig, outside_learned: float = 0.0) -> bool:
    """Whether a fit of the visible-points retry (``visible_retry_violations``) is taken: it
    passes :func:`accepted`, has at most ``visible_retry_violations`` and rests as the
    learned object did (|lift| within ``visible_retry_rest_m``)."""
    return (
        accepted(c, config, outside_learned)
        and c.violations <= config.visible_retry_violations
        and (config.visible_retry_rest_m < 0.0 or abs(c.lift_m) <= config.visible_retry_rest_m)
    )


def colour_bin(chroma: np.ndarray, bins: int) -> np.ndarray:
    """(N,) int (r, g) chromaticity bin of each colour (as :func:`chroma_histogram` bins)."""
    cell = np.clip((chroma[:, :2] * bins).astype(np.int64), 0, bins - 1)
    return np.asarray(cell[:, 0] * bins + cell[:, 1])


def main_colours(chroma: np.ndarray, bins: int, mass: float) -> np.ndarray:
    """(bins * bins,) bool: the most frequent (r, g) bins of ``chroma`` holding ``mass`` of
    it (every occupied bin for 1)."""
    hist = chroma_histogram(chroma, bins)
    order = np.argsort(-hist)
    n_keep = int(np.searchsorted(np.cumsum(hist[order]), mass)) + 1
    colours = np.zeros(bins * bins, dtype=bool)
    colours[order[:n_keep]] = True
    return colours & (hist > 0)


def usable_pixels(cloud: OrganisedCloud, plane: np.ndarray, cfg: DescriptorConfig) -> np.ndarray:
    """(H*W,) bool: valid pixels more than ``min_height_m`` above the supporting plane."""
    height = np.nan_to_num(cloud.points_world @ plane[:3] + plane[3], nan=-1.0)
    return np.asarray(cloud.valid & (height > cfg.min_height_m))
