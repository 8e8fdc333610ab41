"""Attention: difference-of-Gaussians saliency and fixation points with inhibition of return.

The saliency map follows the push paper (§III-A): ``S = Σ_c |G(σ1) * I_c − G(σN) * I_c|`` over
the three colour channels, σ1 = 80 px and σN = 10 px on the full-resolution image (computed on
an image downscaled by ``downscale`` with the sigmas scaled alike, which changes nothing at
these scales but makes it ~16× cheaper). Fixations are taken on the above-table points only,
and their number follows from the scene:

1. 3-D cue (``use_components``): every connected component of the above-table cloud
   (Euclidean clustering, radius ``cluster_radius_m``; components smaller than
   ``min_component_points`` are noise) — or every convex part of one — gets one fixation
   at its most salient point.
2. Then, repeatedly, the most salient point not yet explained. Inhibition of return: a
   fixation explains the points within ``ior_radius_m`` of it and the points of its
   component whose colour is within ``color_radius`` (Lab) of the colour around it. The
   point becomes a further seed only if it is ``min_seed_distance_m`` away from its
   component's other seeds, its colour differs from theirs by ``novelty`` and the component
   is big enough to hold two objects (``min_split_area_m2``); otherwise it is only
   inhibited. This stops when the best remaining saliency drops below ``stop_ratio`` of the
   first fixation's, too few points are unexplained, or ``max_fixations`` is reached.

3-D parts (``use_convexity``): every locally convex part of a component
(:mod:`perception.convexity`, cut at concave creases) gets a seed of its own, so objects
standing on or against one another in one component start as separate labels.

What each cue is worth is measured by ``bench/bench_segment.py --ablations``; the figures
are in ``docs/tuning.md``.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from perception.convexity import ConvexityConfig, NearPairs, convex_parts, pairs_within
from perception.rows import last_sum
from perception.types import SceneCloud

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AttentionConfig:
    """Parameters of saliency and fixation.

    Attributes:
        sigma1_px: the wide Gaussian, pixels of the full-resolution image.
        sigma_n_px: the narrow Gaussian, pixels.
        downscale: the map is computed on the image shrunk by this factor.
        stop_ratio: stop when the best unexplained saliency < this × the first fixation's.
        ior_radius_m: points within this distance of a fixation are explained, metres.
        color_radius: Lab distance (0…100 scale) under which points of the fixation's
            component count as explained by it.
        min_unexplained: stop when fewer unexplained points remain in a component.
        max_fixations: hard limit on the number of fixations.
        cluster_radius_m: neighbour distance of the 3-D connected components, metres.
        min_component_points: smaller components are noise and get no fixation.
        use_components: give every component a fixation (the 3-D cue).
        min_seed_distance_m: a further fixation in a component must be this far from its
            other seeds, metres.
        novelty: and its local colour this far (Lab) from theirs.
        min_split_area_m2: further fixations only in components whose visible surface
            (points × the area of one voxel face) is at least this, m² — more than most
            single household objects show from one side; 0 allows them everywhere.
        point_area_m2: surface one cloud point stands for (voxel edge²), m².
        use_convexity: every locally convex part of a component (cut at concave creases,
            :mod:`perception.convexity`) gets a seed, not only every component.
        convexity: the convex partition (its ``point_area_m2`` follows this one's).
    """

    sigma1_px: float = 80.0
    sigma_n_px: float = 10.0
    downscale: int = 4
    stop_ratio: float = 0.5
    ior_radius_m: float = 0.05
    color_radius: float = 18.0
    min_unexplained: int = 40
    max_fixations: int = 20
    cluster_radius_m: float = 0.01
    min_component_points: int = 25
    use_components: bool = True
    min_seed_distance_m: float = 0.06
    novelty: float = 35.0
    min_split_area_m2: float = 0.0625
    point_area_m2: float = 0.005**2
    use_convexity: bool = True
    convexity: ConvexityConfig = field(default_factory=ConvexityConfig)


def saliency_map(rgb: np.ndarray, cfg: AttentionConfig | None = None) -> np.ndarray:
    """Difference-of-Gaussians saliency of an image.

    Args:
        rgb: (H, W, 3) uint8 colour image.
        cfg: parameters.

    Returns:
        (H, W) float32 saliency, ≥ 0, colour channels summed (units of 0…1 intensity).
    """
    cfg = cfg or AttentionConfig()
    h, w = rgb.shape[:2]
    f = max(1, int(cfg.downscale))
    small = cv2.resize(rgb, (max(1, w // f), max(1, h // f)), interpolation=cv2.INTER_AREA)
    img = small.astype(np.float32) / 255.0
    wide = cv2.GaussianBlur(img, (0, 0), cfg.sigma1_px / f, borderType=cv2.BORDER_REFLECT)
    narrow = cv2.GaussianBlur(img, (0, 0), cfg.sigma_n_px / f, borderType=cv2.BORDER_REFLECT)
    sal = last_sum(np.abs(wide - narrow))
    return np.asarray(cv2.resize(sal, (w, h), interpolation=cv2.INTER_LINEAR), dtype=np.float32)


def rgb_to_lab(colors: np.ndarray) -> np.ndarray:
    """(N, 3) float RGB in 0…1 → (N, 3) float32 CIE Lab (L in 0…100)."""
    if len(colors) == 0:
        return np.zeros((0, 3), np.float32)
    c = np.clip(colors, 0.0, 1.0).astype(np.float32).reshape(-1, 1, 3)
    return np.asarray(cv2.cvtColor(c, cv2.COLOR_RGB2Lab).reshape(-1, 3), dtype=np.float32)


def connected_parts(
    points: np.ndarray, radius_m: float, near: NearPairs | None = None
) -> np.ndarray:
    """(N,) int64 connected-component index of each point (neighbours closer than radius);
    the pairs are taken from ``near`` when it holds the points' pairs within ``radius_m``."""
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = pairs_within(points, radius_m, near, None)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    return np.asarray(comp, dtype=np.int64)


@dataclass
class Fixations:
    """The result of attention on one cloud.

    Attributes:
        seeds: (S,) int64 indices of the cloud points fixated, in fixation order.
        saliency: (S,) float32 the saliency of each fixation.
        components: (N,) int64 connected-component index of every point; -1 = noise.
        point_saliency: (N,) float32 saliency at every point's pixel.
    """

    seeds: np.ndarray
    saliency: np.ndarray
    components: np.ndarray
    point_saliency: np.ndarray


class _SeedPicker:
    """The seeds of :func:`fixate` and the points they do not explain yet (inhibition of
    return: a seed explains the points near it and those of its part in its colour)."""

    def __init__(
        self, cloud: SceneCloud, sal: np.ndarray, comp: np.ndarray, cfg: AttentionConfig
    ) -> None:
        self.cloud, self.sal, self.comp, self.cfg = cloud, sal, comp, cfg
        self.lab = rgb_to_lab(cloud.colors)
        self.tree = cKDTree(cloud.points_world)
        self.unexplained = comp >= 0
        self.seeds: list[int] = []
        self.seed_sal: list[float] = []
        self.seed_lab: list[np.ndarray] = []

    def local_lab(self, i: int) -> np.ndarray:
        """Mean Lab colour within half the inhibition radius of point ``i``."""
        pts = self.cloud.points_world
        near = np.asarray(self.tree.query_ball_point(pts[i], self.cfg.ior_radius_m / 2))
        return np.asarray(self.lab[near].mean(axis=0) if len(near) else self.lab[i])

    def inhibit(self, i: int, colour: np.ndarray) -> None:
        """Mark explained the points near ``i`` and those of its part close to ``colour``."""
        pts = self.cloud.points_world
        near = np.asarray(self.tree.query_ball_point(pts[i], self.cfg.ior_radius_m))
        if len(near):
            self.unexplained[near.astype(np.int64)] = False
        close = np.linalg.norm(self.lab - colour, axis=1) < self.cfg.color_radius
        self.unexplained[(self.comp == self.comp[i]) & close] = False

    def add_seed(self, i: int) -> None:
        """Make point ``i`` a seed and inhibit around it."""
        colour = self.local_lab(i)
        self.seeds.append(i)
        self.seed_sal.append(float(self.sal[i]))
        self.seed_lab.append(colour)
        self.inhibit(i, colour)

    def salient_seeds(self, whole: np.ndarray, sizes: np.ndarray) -> None:
        """Further seeds at the most salient unexplained point while saliency stays high,
        points remain unexplained and the seeds are fewer than ``max_fixations``; a point
        becomes a seed only far from and unlike the seeds of its part."""
        cfg, sal, comp, pts = self.cfg, self.sal, self.comp, self.cloud.points_world
        first = max(self.seed_sal) if self.seed_sal else None
        for _ in range(4 * cfg.max_fixations):
            if len(self.seeds) >= cfg.max_fixations:
                break
            idx = np.flatnonzero(self.unexplained)
            if len(idx) < cfg.min_unexplained:
                break
            best = int(idx[np.argmax(sal[idx])])
            if whole[best] >= 0 and sizes[whole[best]] * cfg.point_area_m2 < cfg.min_split_area_m2:
                self.unexplained[whole == whole[best]] = False  # too small to hold two objects
                continue
            if first is None:
                first = float(sal[best])
            if float(sal[best]) < cfg.stop_ratio * first:
                break
            colour = self.local_lab(best)
            mates = [k for k, s_ in enumerate(self.seeds) if comp[s_] == comp[best]]
            far = all(
                np.linalg.norm(pts[self.seeds[k]] - pts[best]) >= cfg.min_seed_distance_m
                for k in mates
            )
            novel = all(np.linalg.norm(self.seed_lab[k] - colour) >= cfg.novelty for k in mates)
            if far and novel:
                self.add_seed(best)
            else:
                self.inhibit(best, colour)
            left = self.unexplained & (comp == comp[best])
            if np.count_nonzero(left) < cfg.min_unexplained:
                self.unexplained[left] = False


def fixate(
    cloud: SceneCloud,
    rgb: np.ndarray,
    cfg: AttentionConfig | None = None,
    normals: np.ndarray | None = None,
    near: NearPairs | None = None,
) -> Fixations:
    """Fixation points on the above-table cloud, with inhibition of return.

    Args:
        cloud: the above-table cloud.
        rgb: (H, W, 3) uint8 image on the cloud's input grid.
        cfg: parameters.
        normals: (N, 3) unit normals of the cloud's points for the convex parts (estimated
            there when omitted).
        near: the cloud's point pairs closer than some radius, searched once per frame; used
            where that radius is the one needed (searched there otherwise).

    Returns:
        The fixations (their number follows from the scene, not fixed in advance).
    """
    cfg = cfg or AttentionConfig()
    n = len(cloud)
    if n == 0:
        z = np.zeros(0, np.int64)
        return Fixations(z, np.zeros(0, np.float32), z, np.zeros(0, np.float32))
    sal = saliency_map(rgb, cfg).reshape(-1)[cloud.pixel_index].astype(np.float32)
    comp = connected_parts(cloud.points_world, cfg.cluster_radius_m, near)
    sizes = np.bincount(comp)
    comp = np.where(sizes[comp] >= cfg.min_component_points, comp, -1)
    sizes = np.bincount(comp[comp >= 0], minlength=len(sizes))
    whole = comp  # the connected components; ``comp`` becomes their convex parts
    if cfg.use_convexity:
        conv = dataclasses.replace(cfg.convexity, point_area_m2=cfg.point_area_m2)
        comp = convex_parts(cloud.points_world, cloud.camera_world, comp, conv, normals, near)
    picker = _SeedPicker(cloud, sal, comp, cfg)
    # 3-D cue: the most salient point of every component (most salient component first)
    if cfg.use_components:
        comps = [c for c in np.unique(comp) if c >= 0]
        best_of = [int(np.flatnonzero(comp == c)[np.argmax(sal[comp == c])]) for c in comps]
        for i in sorted(best_of, key=lambda j: (-float(sal[j]), j))[: cfg.max_fixations]:
            picker.add_seed(i)
    picker.salient_seeds(whole, sizes)
    seeds, seed_sal = picker.seeds, picker.seed_sal
    log.debug("%d fixations", len(seeds))
    return Fixations(
        seeds=np.asarray(seeds, dtype=np.int64),
        saliency=np.asarray(seed_sal, dtype=np.float32),
        components=comp,
        point_saliency=sal,
    )
