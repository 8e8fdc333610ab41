"""Recognising a learned object in a frame (paper §V-D): windows of the object's size ranked by
histogram intersection, then windows on depth-continuous regions of the object's colours, each
confirmed by colour ICP of the learned points and :func:`~.check.check_match`."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import cv2
import numpy as np

from bus.errors import InputError
from perception.push.cloud import OrganisedCloud
from perception.push.colour_icp import (
    ColourTree,
    IcpConfig,
    bhattacharyya,
    chroma_histogram,
    colour_icp,
    icp_motion,
    initial_poses,
    transform,
)
from perception.push.descriptor.check import (
    Check,
    accepted,
    camera_depth,
    check_match,
    clean,
    colour_bin,
    depth_cuts,
    main_colours,
    retry_accepted,
    usable_pixels,
    visibility,
)
from perception.push.descriptor.config import DescriptorConfig
from perception.push.descriptor.rfch import (
    DESCRIPTOR_VERSION,
    LearnedView,
    ObjectModel,
    pair_codes,
    quantise,
    receptive_fields,
)


@dataclass
class Recognition:
    """The outcome of looking for an object in a frame.

    Attributes:
        found: whether a window was confirmed.
        intersection: best histogram intersection of the confirmed (or best) window.
        distance_m: mean position + colour distance after ICP, metres (inf: none tried).
        T: (4, 4) float64 motion from the learned points to the found object.
        window: (row, col, h, w) of the window.
    """

    found: bool
    intersection: float
    distance_m: float
    T: np.ndarray
    window: tuple[int, int, int, int]
    check: Check | None = None


def colour_regions(
    model: ObjectModel,
    cloud: OrganisedCloud,
    usable: np.ndarray,
    config: DescriptorConfig,
) -> list[tuple[float, np.ndarray]]:
    """Depth-continuous image regions of the object's colours, of plausible size.

    The learned points' (r, g) chromaticity histogram is back-projected onto the frame: a
    usable pixel is of the object's colours when its bin is among the most frequent ones
    holding ``colour_mass`` of the learned points. Those pixels, split where the depth
    jumps, form connected regions; a region holding ``region_min_share`` … ``region_max_share``
    times the learned pixel count whose histogram resembles the object's is a candidate.

    Args:
        model: from :func:`learn`.
        cloud: the frame's cloud.
        usable: (H*W,) bool, valid and above the table.
        config: parameters.

    Returns:
        ``(score, flat pixel indices)`` per region, best first: the histogram similarity
        times the region's size relative to the learned object's (at most 1).
    """
    h, w = cloud.image_shape
    bins = config.colour_bins
    hm = chroma_histogram(model.chroma, bins)
    colours = main_colours(model.chroma, bins, config.colour_mass)
    member = usable & colours[colour_bin(np.nan_to_num(cloud.chroma, nan=0.0), bins)]
    cut = depth_cuts(camera_depth(cloud), config.depth_jump_m)
    mask = member.reshape(h, w) & ~cut
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=4)
    n_model = len(model.points_world)
    lo, hi = config.region_min_share * n_model, config.region_max_share * n_model
    out: list[tuple[float, np.ndarray]] = []
    flat_lab = lab.reshape(-1)
    for i in range(1, n):
        area = int(stats[i, cv2.CC_STAT_AREA])
        if not lo <= area <= hi:
            continue
        pix = np.flatnonzero(flat_lab == i)
        sim = bhattacharyya(hm, chroma_histogram(cloud.chroma[pix], bins))
        if sim >= config.region_min_similarity:
            out.append((sim * min(1.0, area / max(1, n_model)), pix))
    out.sort(key=lambda r: -r[0])
    return out


@dataclass(frozen=True)
class Candidate:
    """A window where the learned object may be.

    Attributes:
        window: (row, col, h, w).
        intersection: histogram intersection of the window's RFCH with the model's.
        pixels: flat indices of the pixels whose points seed ICP: the window's pixels of
            the object's receptive fields, or the colour region.
        source: ``"descriptor"`` (a best window of the RFCH scan) or ``"colour"`` (centred on
            a region of :func:`colour_regions`).
    """

    window: tuple[int, int, int, int]
    intersection: float
    pixels: np.ndarray
    source: str


@dataclass
class _Scan:
    candidates: list[Candidate]
    best_intersection: float
    usable: np.ndarray
    window_px: tuple[int, int]


def _scan(
    model: ObjectModel, cloud: OrganisedCloud, plane: np.ndarray, cfg: DescriptorConfig
) -> _Scan:
    h, w = cloud.image_shape
    k = len(model.centres)
    feat = receptive_fields(cloud.rgb.reshape(h, w, 3), cfg.derivative_weight)
    lab = quantise(feat, model.centres, cfg.outlier_factor * 3.0 * model.radius)
    usable_flat = usable_pixels(cloud, plane, cfg)
    usable = usable_flat.reshape(h, w)
    lab = np.where(usable, lab, k)
    # integral images of pair counts per histogram bin
    counts = np.zeros((k * k, h + 1, w + 1), dtype=np.float32)
    for dy, dx in cfg.offsets_px:
        code, ok = pair_codes(lab, k, dy, dx)
        rr, cc = np.nonzero(ok)
        np.add.at(counts, (code[rr, cc], rr + 1, cc + 1), 1.0)
    used = np.flatnonzero(model.histogram > 0)
    integ = counts[used].cumsum(axis=1).cumsum(axis=2)
    total = counts.sum(axis=0).cumsum(axis=0).cumsum(axis=1)
    wh, ww = min(model.window_px[0], h), min(model.window_px[1], w)
    min_pairs = 0.2 * max(1.0, float(model.histogram.size))

    def intersections(R: np.ndarray, C: np.ndarray) -> np.ndarray:
        def box(a: np.ndarray) -> np.ndarray:
            return np.asarray(
                a[..., R + wh, C + ww] - a[..., R, C + ww] - a[..., R + wh, C] + a[..., R, C]
            )

        n_pairs = box(total)
        win_hist = box(integ) / np.maximum(n_pairs, 1.0)[None, :]
        inter = np.minimum(win_hist, model.histogram[used][:, None]).sum(axis=0)
        return np.asarray(np.where(n_pairs < min_pairs, 0.0, inter))

    sy = max(1, int(wh * cfg.stride_fraction))
    sx = max(1, int(ww * cfg.stride_fraction))
    R2, C2 = np.meshgrid(np.arange(0, h - wh + 1, sy), np.arange(0, w - ww + 1, sx), indexing="ij")
    R, C = R2.ravel(), C2.ravel()
    inter = intersections(R, C)
    order = np.argsort(-inter)
    best = float(inter[order[0]]) if len(order) else 0.0
    of_object = (usable & (lab < k)).reshape(-1)

    def near(r: int, c: int, taken: list[Candidate]) -> bool:
        return any(abs(r - t.window[0]) < wh // 2 and abs(c - t.window[1]) < ww // 2 for t in taken)

    colour: list[Candidate] = []
    if cfg.colour_candidates > 0:
        for _score, pix in colour_regions(model, cloud, usable_flat, cfg):
            if len(colour) >= cfg.colour_candidates:
                break
            rows, cols = np.divmod(pix, w)
            cy = (int(rows.min()) + int(rows.max())) // 2
            cx = (int(cols.min()) + int(cols.max())) // 2
            r = int(np.clip(cy - wh // 2, 0, h - wh))
            c = int(np.clip(cx - ww // 2, 0, w - ww))
            if near(r, c, colour):
                continue
            i_rc = intersections(np.array([r]), np.array([c]))
            colour.append(Candidate((r, c, wh, ww), float(i_rc[0]), pix, "colour"))
    scanned: list[Candidate] = []
    for j in order:
        if inter[j] < cfg.min_intersection or len(scanned) >= cfg.max_candidates:
            break
        r, c = int(R[j]), int(C[j])
        if near(r, c, scanned):
            continue  # non-maximum suppression
        win = np.zeros((h, w), dtype=bool)
        win[r : r + wh, c : c + ww] = True
        pix = np.flatnonzero(win.reshape(-1) & of_object)
        scanned.append(Candidate((r, c, wh, ww), float(inter[j]), pix, "descriptor"))
    return _Scan(scanned + colour, best, usable_flat, (wh, ww))


def candidate_windows(
    model: ObjectModel,
    cloud: OrganisedCloud,
    plane: np.ndarray,
    config: DescriptorConfig | None = None,
) -> list[Candidate]:
    """The windows :func:`recognise` confirms, in the order it tries them."""
    return _scan(model, cloud, plane, config or DescriptorConfig()).candidates


def icp_fit(
    points: np.ndarray,
    chroma: np.ndarray,
    tree: ColourTree,
    T: np.ndarray,
    icp: IcpConfig,
    cloud: OrganisedCloud,
    cfg: DescriptorConfig,
    max_correspondence_m: float | None = None,
    visible: bool = False,
) -> np.ndarray:
    """Colour ICP of the learned points from ``T``; with ``visible`` each iteration pairs
    only the points the camera can see under the current motion (seen, or in front of the
    seen surface; all of them while fewer than ``cfg.min_visible`` are)."""
    if not visible:
        return icp_motion(points, chroma, tree, T, icp, max_correspondence_m)[0]
    step = replace(icp, max_iterations=1)
    prev = np.inf
    for _ in range(icp.max_iterations):
        _, seen, violation = visibility(transform(T, points), cloud, cfg.depth_tolerance_m)
        vis = seen | violation
        if vis.sum() < max(3, cfg.min_visible * len(points)):
            vis[:] = True
        res = colour_icp(points[vis], chroma[vis], tree, T, step, max_correspondence_m)
        T = res.T
        if prev < np.inf and prev - res.score_m <= icp.tolerance * prev:
            break
        prev = res.score_m
    return T


def choose(attempts: Iterable[Recognition], config: DescriptorConfig) -> Recognition | None:
    """The recognition among a window search's fits (taken in order, lazily): the first that
    passed and is :func:`clean`; with ``prefer_clean`` off, or when none is, the first that
    passed; when none passed, the closest fit with at least ``min_visible`` of the learned
    points seen (None: no such fit)."""
    first: Recognition | None = None
    closest: Recognition | None = None
    for r in attempts:
        if r.found:
            if r.check is None or not config.prefer_clean or clean(r.check, config):
                return r
            first = first or r  # a fit that passed loosely: a cleaner one may come later
        elif (
            first is None
            and r.check is not None
            and r.check.visible >= config.min_visible
            and (closest is None or r.distance_m < closest.distance_m)
        ):
            closest = r
    return first or closest


@dataclass(frozen=True)
class _Fit:
    """Registration of the (subsampled) learned points ``mp``, ``mc`` in one frame: colour
    ICP from a start (on every point, or with ``visible`` on those the camera can see),
    refined on the pairs that fit, and measured by :func:`~.check.check_match`."""

    mp: np.ndarray
    mc: np.ndarray
    tree: ColourTree
    icp: IcpConfig
    cloud: OrganisedCloud
    usable: np.ndarray
    view: LearnedView | None
    plane: np.ndarray

    def __call__(
        self, T0: np.ndarray, c: DescriptorConfig, visible: bool = False
    ) -> tuple[np.ndarray, Check]:
        mp, mc, tree, search, cloud = self.mp, self.mc, self.tree, self.icp, self.cloud
        T = icp_fit(mp, mc, tree, T0, search, cloud, c, visible=visible)
        # refine on the pairs that fit (the rest may be hidden or occluded)
        d, _ = tree.query(transform(T, mp), mc, search.max_correspondence_m)
        keep = d < 2.0 * search.inlier_m
        if keep.sum() >= 10:
            inlier = 2.0 * search.inlier_m
            T = icp_fit(mp[keep], mc[keep], tree, T, search, cloud, c, inlier, visible=visible)
        chk = check_match(mp, mc, T, cloud, tree, self.usable, c, search, self.view, self.plane)
        return T, chk


def recognise(
    model: ObjectModel,
    cloud: OrganisedCloud,
    plane: np.ndarray,
    config: DescriptorConfig | None = None,
    icp: IcpConfig | None = None,
) -> Recognition:
    """Look for a learned object in a frame.

    Windows of the learned object's image size are ranked by the histogram intersection of
    their RFCH with the model's; the best (non-overlapping) ones and, after them, those
    centred on regions of the object's colours (:func:`colour_regions`) are candidates
    (:func:`candidate_windows`). In each the learned points are registered by colour ICP
    from several turns, refined on its inliers and measured by
    :func:`check_match`; the first that passes :func:`accepted` is the object, or with
    ``prefer_clean`` the first :func:`clean` one that passes (see :func:`choose`).

    Args:
        model: from :func:`learn`.
        cloud: the frame's cloud.
        plane: (4,) supporting plane, unit normal up.
        config: descriptor parameters.
        icp: ICP parameters (colour weight, iterations).

    Raises:
        InputError: the model was made with another feature definition.
    """
    cfg = config or DescriptorConfig()
    icfg = icp or IcpConfig()
    if model.version != DESCRIPTOR_VERSION:
        raise InputError(
            f"object model version {model.version}, this code reads {DESCRIPTOR_VERSION}"
        )
    scan = _scan(model, cloud, plane, cfg)
    wh, ww = scan.window_px
    usable_flat = scan.usable
    best = Recognition(False, scan.best_intersection, np.inf, np.eye(4), (0, 0, wh, ww))
    valid_idx = np.flatnonzero(usable_flat)
    if len(valid_idx) < 10:
        return best
    tree = ColourTree(cloud.points_world[valid_idx], cloud.chroma[valid_idx], icfg.colour_weight_m)
    up = plane[:3]
    rng = np.random.default_rng(0)
    sel = np.arange(len(model.points_world))
    if len(sel) > cfg.icp_points:
        sel = np.sort(rng.choice(len(sel), cfg.icp_points, replace=False))
    mp, mc = model.points_world[sel], model.chroma[sel]
    search = IcpConfig(
        colour_weight_m=icfg.colour_weight_m,
        max_iterations=icfg.max_iterations,
        max_correspondence_m=icfg.max_correspondence_m,
        inlier_m=icfg.inlier_m,
        yaw_starts_rad=cfg.yaw_starts_rad,
        min_histogram_similarity=0.0,
    )

    fit = _Fit(mp, mc, tree, search, cloud, usable_flat, model.view, plane)

    def attempts() -> Iterator[Recognition]:
        """Each window's fits from each start, lazily (a Recognition per fit, ``found``: it
        passed)."""
        for cand in scan.candidates:
            pix = cand.pixels
            if len(pix) < 10:
                continue
            region = [(cloud.points_world[pix], cloud.chroma[pix])]
            for _name, T0 in initial_poses(mp, mc, region, up, search):
                T, chk = fit(T0, cfg)
                passed = accepted(chk, cfg, model.outside_learned)
                loose = passed and cfg.prefer_clean and not clean(chk, cfg)
                if (loose or not passed) and cfg.visible_retry_violations >= 0.0:
                    Tv, chk_v = fit(T0, cfg, visible=True)
                    if retry_accepted(chk_v, cfg, model.outside_learned):
                        T, chk, passed = Tv, chk_v, True
                yield Recognition(passed, cand.intersection, chk.score_m, T, cand.window, chk)

    return choose(attempts(), cfg) or best
