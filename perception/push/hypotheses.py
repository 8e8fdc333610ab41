"""Initial object hypotheses (paper §III-A).

Three generators, then a filter:

- unicoloured image regions of plausible object size (5–50 cm), connected in space (a
  jump in depth between neighbouring pixels separates them);
- ORB features grouped on common planes, upright cylinders or spheres (RANSAC) and by
  proximity;
- surfaces connected in space that those leave uncovered;
- difference-of-Gaussians saliency ``Σ_c |G(σ1) * I_c − G(σN) * I_c|`` (σ1 = 80 px,
  σN = 10 px) for regions not yet covered;
- the relative local height map keeps hypotheses higher than their surroundings.

Every hypothesis is a set of coloured points of the frame above the table.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from perception.push.cloud import OrganisedCloud
from perception.push.heightmap import relative_height_map
from perception.push.types import Hypothesis

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class HypothesisConfig:
    """Parameters of hypothesis generation.

    Attributes:
        min_size_m, max_size_m: plausible object diameter, metres.
        min_points: smallest hypothesis, points.
        min_height_m: points closer to the table are not part of any hypothesis, metres.
        chroma_bins: quantisation of normalised (r, g) for unicoloured regions.
        intensity_bins: quantisation of brightness for unicoloured regions.
        max_step_m: neighbouring pixels farther apart than this in space do not join one
            unicoloured region or surface (an object seen in front of another of its
            colour), metres.
        surface_regions: also propose surfaces connected in space (whatever their colour)
            that the unicoloured regions and feature groups leave mostly uncovered (a dark
            object whose colour noise spreads over many colour bins).
        orb_features: ORB keypoints detected.
        ransac_distance_m: inlier distance of plane/cylinder/sphere fits, metres.
        min_group_features: features a geometric group needs.
        proximity_m: features farther apart than this are split into separate groups, metres.
        sigma_coarse_px, sigma_fine_px: the saliency DoG, pixels (paper: 80 and 10).
        saliency_sigmas: a region is salient above mean + this × std of the saliency map.
        max_covered: saliency regions covered more than this by other hypotheses are dropped.
        height_bins_px: bin sizes of the relative height map, pixels.
        min_relative_height_m: hypotheses whose mean relative height is below this are dropped
            unless they rise from the table on part of their outline: on at least
            ``min_rim_share`` of a ``rim_px`` ring around them the height is ``min_step_m``
            below theirs.
        rim_level_out: the ring's pixels level with the region (within ``min_step_m``: the
            rest of its own surface, e.g. a face split over two colour bins) are left out of
            that share; it is taken over the ring's pixels above or below it.
        max_hypotheses: at most this many are kept (largest first).
        seed: random seed of the RANSAC fits.
    """

    min_size_m: float = 0.04
    max_size_m: float = 0.5
    min_points: int = 40
    min_height_m: float = 0.008
    chroma_bins: int = 8
    intensity_bins: int = 3
    max_step_m: float = 0.03
    surface_regions: bool = True
    orb_features: int = 600
    ransac_distance_m: float = 0.006
    min_group_features: int = 8
    proximity_m: float = 0.04
    sigma_coarse_px: float = 80.0
    sigma_fine_px: float = 10.0
    saliency_sigmas: float = 1.5
    max_covered: float = 0.5
    height_bins_px: tuple[int, ...] = (8, 16, 32)
    min_relative_height_m: float = 0.0
    rim_px: int = 4
    min_step_m: float = 0.01
    min_rim_share: float = 0.3
    rim_level_out: bool = True
    max_hypotheses: int = 40
    seed: int = 0


def hypothesis_from_pixels(
    cloud: OrganisedCloud,
    pixel_index: np.ndarray,
    source: str,
    hyp_id: int,
    confirmations: np.ndarray | None = None,
) -> Hypothesis:
    """Build a hypothesis from flat pixel indices of valid points of a cloud."""
    pix = np.asarray(pixel_index, dtype=np.int64)
    conf = np.zeros(len(pix), dtype=np.int32) if confirmations is None else confirmations
    return Hypothesis(
        id=hyp_id,
        points_world=cloud.points_world[pix].copy(),
        rgb=cloud.rgb[pix].copy(),
        chroma=cloud.chroma[pix].copy(),
        pixel_index=pix,
        confirmations=np.asarray(conf, dtype=np.int32),
        source=source,
    )


def _extent_m(points: np.ndarray) -> float:
    lo, hi = np.percentile(points, [5, 95], axis=0)
    return float(np.linalg.norm(hi - lo))


def saliency_map(rgb: np.ndarray, sigma_coarse_px: float, sigma_fine_px: float) -> np.ndarray:
    """``Σ_c |G(σ_coarse) * I_c − G(σ_fine) * I_c|`` of an (H, W, 3) float image."""
    img = rgb.astype(np.float32)
    # blur a quarter-size image: identical up to resampling, 16× cheaper for σ = 80 px
    h, w = img.shape[:2]
    small = cv2.resize(img, (max(1, w // 4), max(1, h // 4)), interpolation=cv2.INTER_AREA)
    coarse = cv2.GaussianBlur(small, (0, 0), sigma_coarse_px / 4.0, borderType=cv2.BORDER_REFLECT)
    fine = cv2.GaussianBlur(small, (0, 0), sigma_fine_px / 4.0, borderType=cv2.BORDER_REFLECT)
    s = np.abs(coarse - fine).sum(axis=2)
    return np.asarray(cv2.resize(s, (w, h), interpolation=cv2.INTER_LINEAR), dtype=np.float64)


def _quantised_colours(rgb: np.ndarray, cfg: HypothesisConfig) -> np.ndarray:
    """Colour bin of every pixel of an (H, W, 3) image: normalised (r, g) and brightness."""
    chroma = rgb / np.maximum(rgb.sum(axis=2, keepdims=True), 1e-3)
    b = cfg.chroma_bins
    qr = np.clip((chroma[..., 0] * b).astype(np.int32), 0, b - 1)
    qg = np.clip((chroma[..., 1] * b).astype(np.int32), 0, b - 1)
    n_i = cfg.intensity_bins
    qi = np.clip((rgb.mean(axis=2) * n_i).astype(np.int32), 0, n_i - 1)
    return np.asarray((qr * b + qg) * n_i + qi, dtype=np.int64)


def _connected_in_space(
    q: np.ndarray, points: np.ndarray, max_step_m: float, min_points: int
) -> list[np.ndarray]:
    """Regions of equal ``q`` (>= 0) connected by 8-neighbours closer than ``max_step_m`` in
    space: two objects of one colour that only meet in the image (one seen behind or on top
    of the other) are separate regions. Flat pixel indices of each region of at least
    ``min_points`` pixels."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    h, w = q.shape
    idx = np.arange(h * w).reshape(h, w)
    pts = points.reshape(h, w, 3)
    rows, cols = [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        ys = slice(0, h - dy)
        yd = slice(dy, h)
        xs = slice(max(0, -dx), w - max(0, dx))
        xd = slice(max(0, dx), w - max(0, -dx))
        a, b = q[ys, xs], q[yd, xd]
        step = np.linalg.norm(pts[ys, xs] - pts[yd, xd], axis=2)
        join = (a >= 0) & (a == b) & (step < max_step_m)
        rows.append(idx[ys, xs][join])
        cols.append(idx[yd, xd][join])
    r, c = np.concatenate(rows), np.concatenate(cols)
    g = coo_matrix((np.ones(len(r), dtype=np.int8), (r, c)), shape=(h * w, h * w))
    _, comp = connected_components(g, directed=False)
    comp = np.where(q.reshape(-1) >= 0, comp, -1)
    order = np.argsort(comp, kind="stable")
    ids, starts, counts = np.unique(comp[order], return_index=True, return_counts=True)
    return [
        np.sort(order[s : s + n])
        for cid, s, n in zip(ids, starts, counts, strict=True)
        if cid >= 0 and n >= min_points
    ]


def _unicolour_regions(
    cloud: OrganisedCloud, usable: np.ndarray, cfg: HypothesisConfig
) -> list[np.ndarray]:
    """Unicoloured regions, connected in space (:func:`_connected_in_space`)."""
    h, w = cloud.image_shape
    rgb = cv2.GaussianBlur(cloud.rgb.reshape(h, w, 3), (5, 5), 1.0)
    q = np.where(usable.reshape(h, w), _quantised_colours(rgb, cfg), -1)
    pts = np.nan_to_num(cloud.points_world, nan=1e3)
    return _connected_in_space(q, pts, cfg.max_step_m, cfg.min_points)


def _ransac(
    pts: np.ndarray,
    model: str,
    dist: float,
    rng: np.random.Generator,
    iters: int = 150,
) -> np.ndarray:
    """Inlier mask of the best plane / sphere / upright cylinder (z up) through ``pts``."""
    n = len(pts)
    best = np.zeros(n, dtype=bool)
    need = {"plane": 3, "sphere": 4, "cylinder": 3}[model]
    if n < need + 2:
        return best
    for _ in range(iters):
        s = pts[rng.choice(n, need, replace=False)]
        if model == "plane":
            nrm = np.cross(s[1] - s[0], s[2] - s[0])
            if np.linalg.norm(nrm) < 1e-9:
                continue
            nrm /= np.linalg.norm(nrm)
            r = np.abs((pts - s[0]) @ nrm)
        else:
            dims = 3 if model == "sphere" else 2
            A = np.hstack([2 * s[:, :dims], np.ones((need, 1))])
            bb = (s[:, :dims] ** 2).sum(axis=1)
            try:
                sol = np.linalg.solve(A[: dims + 1], bb[: dims + 1])
            except np.linalg.LinAlgError:
                continue
            c = sol[:dims]
            rad2 = sol[dims] + c @ c
            if rad2 <= 0:
                continue
            rad = np.sqrt(rad2)
            if not 0.015 < rad < 0.25:
                continue
            r = np.abs(np.linalg.norm(pts[:, :dims] - c, axis=1) - rad)
        inl = r < dist
        if inl.sum() > best.sum():
            best = inl
    return best


def _feature_groups(
    cloud: OrganisedCloud, usable: np.ndarray, cfg: HypothesisConfig
) -> list[np.ndarray]:
    """ORB keypoints on common planes/cylinders/spheres, split by proximity → pixel sets."""
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    h, w = cloud.image_shape
    grey = (cloud.rgb.reshape(h, w, 3).mean(axis=2) * 255).astype(np.uint8)
    orb = cv2.ORB_create(  # type: ignore[attr-defined]
        nfeatures=cfg.orb_features, fastThreshold=10
    )
    kps = orb.detect(grey, usable.reshape(h, w).astype(np.uint8))
    if len(kps) < cfg.min_group_features:
        return []
    uv = np.array([kp.pt for kp in kps])
    pix = np.round(uv[:, 1]).astype(np.int64) * w + np.round(uv[:, 0]).astype(np.int64)
    pix = np.unique(pix[usable[pix]])
    rng = np.random.default_rng(cfg.seed)
    remaining = np.ones(len(pix), dtype=bool)
    out = []
    for model in ("plane", "plane", "plane", "cylinder", "sphere", "plane", "plane"):
        idx = np.flatnonzero(remaining)
        if len(idx) < cfg.min_group_features:
            break
        pts = cloud.points_world[pix[idx]]
        inl = _ransac(pts, model, cfg.ransac_distance_m, rng)
        if inl.sum() < cfg.min_group_features:
            continue
        members = idx[inl]
        remaining[members] = False
        tree = cKDTree(cloud.points_world[pix[members]])
        pairs = tree.query_pairs(cfg.proximity_m, output_type="ndarray")
        from scipy.sparse import coo_matrix

        g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(members),) * 2)
        ncomp, lab = connected_components(g, directed=False)
        for c in range(ncomp):
            sel = pix[members[lab == c]]
            if len(sel) < cfg.min_group_features:
                continue
            # the hypothesis covers the features' convex hull in the image
            pts2 = np.stack([sel % w, sel // w], axis=1).astype(np.int32)
            m = np.zeros((h, w), dtype=np.uint8)
            cv2.fillConvexPoly(m, cv2.convexHull(pts2), 1)
            out.append(np.flatnonzero(m.reshape(-1).astype(bool) & usable))
    return out


def _salient_regions(
    cloud: OrganisedCloud, usable: np.ndarray, covered: np.ndarray, cfg: HypothesisConfig
) -> list[np.ndarray]:
    h, w = cloud.image_shape
    s = saliency_map(cloud.rgb.reshape(h, w, 3), cfg.sigma_coarse_px, cfg.sigma_fine_px)
    thr = s.mean() + cfg.saliency_sigmas * s.std()
    m = ((s > thr).reshape(-1) & usable).reshape(h, w).astype(np.uint8)
    n, lab = cv2.connectedComponents(m, connectivity=8)
    out = []
    flat = lab.reshape(-1)
    for i in range(1, n):
        sel = np.flatnonzero(flat == i)
        if len(sel) >= cfg.min_points and covered[sel].mean() <= cfg.max_covered:
            out.append(sel)
    return out


def rises_from_table(
    pix: np.ndarray,
    height_m: np.ndarray,
    valid: np.ndarray,
    image_shape: tuple[int, int],
    cfg: HypothesisConfig,
) -> bool:
    """Whether a region stands above the table on part of its outline.

    A low object beside a taller one is lower than its bins' neighbours on average (the
    relative height map is negative there) and still higher than its surroundings where it
    borders on the table: at least ``min_rim_share`` of the valid pixels of a
    ``rim_px``-wide ring around it lie lower than its median height by ``min_step_m``
    (with ``rim_level_out``: of the ring's pixels not level with it).
    """
    h, w = image_shape
    m = np.zeros(h * w, dtype=np.uint8)
    m[pix] = 1
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * cfg.rim_px + 1, 2 * cfg.rim_px + 1))
    ring = (cv2.dilate(m.reshape(h, w), k).reshape(-1) > 0) & (m == 0) & valid
    if not ring.any():
        return False
    med = float(np.median(height_m[pix]))
    lower = height_m[ring] < med - cfg.min_step_m
    if cfg.rim_level_out:
        stepped = np.abs(height_m[ring] - med) > cfg.min_step_m
        return bool(stepped.any()) and float(lower.sum() / stepped.sum()) >= cfg.min_rim_share
    return float(np.mean(lower)) >= cfg.min_rim_share


def generate_hypotheses(
    cloud: OrganisedCloud,
    plane: np.ndarray,
    config: HypothesisConfig | None = None,
    new_id: Callable[[], int] | None = None,
) -> list[Hypothesis]:
    """Initial object hypotheses of a frame, each higher than its surroundings.

    Args:
        cloud: the frame's cloud.
        plane: (4,) supporting plane, unit normal up, world frame.
        config: parameters.
        new_id: source of hypothesis ids (1, 2, … when omitted).

    Returns:
        Hypotheses, largest first.
    """
    cfg = config or HypothesisConfig()
    counter = iter(range(1, 1 << 30))
    make_id = new_id or (lambda: next(counter))
    h, w = cloud.image_shape
    height = np.nan_to_num(cloud.points_world @ plane[:3] + plane[3], nan=-1.0)
    usable = cloud.valid & (height > cfg.min_height_m)
    rel = relative_height_map(height.reshape(h, w), cloud.valid.reshape(h, w), cfg.height_bins_px)
    rel = rel.reshape(-1)
    sets: list[tuple[str, np.ndarray]] = []
    sets += [("unicolour", p) for p in _unicolour_regions(cloud, usable, cfg)]
    sets += [("features", p) for p in _feature_groups(cloud, usable, cfg)]
    covered = np.zeros(h * w, dtype=bool)
    kept: list[tuple[str, np.ndarray]] = []
    for src, pix in sets:
        if len(pix) < cfg.min_points:
            continue
        ext = _extent_m(cloud.points_world[pix])
        if not cfg.min_size_m <= ext <= cfg.max_size_m:
            continue
        kept.append((src, pix))
        covered[pix] = True
    if cfg.surface_regions:
        q = np.where(usable, 0, -1).reshape(h, w)
        pts = np.nan_to_num(cloud.points_world, nan=1e3)
        for pix in _connected_in_space(q, pts, cfg.max_step_m, cfg.min_points):
            if covered[pix].mean() > cfg.max_covered:
                continue
            ext = _extent_m(cloud.points_world[pix])
            if cfg.min_size_m <= ext <= cfg.max_size_m:
                kept.append(("surface", pix))
                covered[pix] = True
    for pix in _salient_regions(cloud, usable, covered, cfg):
        ext = _extent_m(cloud.points_world[pix])
        if cfg.min_size_m <= ext <= cfg.max_size_m:
            kept.append(("saliency", pix))
    out = []
    for src, pix in kept:
        if float(rel[pix].mean()) <= cfg.min_relative_height_m and not rises_from_table(
            pix, height, cloud.valid, (h, w), cfg
        ):
            continue
        out.append(hypothesis_from_pixels(cloud, pix, src, make_id()))
    out.sort(key=len, reverse=True)
    log.debug("hypotheses: %d generated, %d kept", len(kept), len(out))
    return out[: cfg.max_hypotheses]
