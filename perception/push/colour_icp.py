"""Relocalising a hypothesis after a push: ICP in position + colour (paper §IV-A).

The distance between two points is measured in a 6-D space ``[x, y, z, w·r, w·g, w·b]`` of
position (metres) and normalised RGB, with ``w`` chosen so that the largest possible colour
distance (√2 in normalised RGB) counts as ``colour_weight_m`` (10 cm in the paper).
Nearest neighbours come from a KD-tree over that 6-D space (SciPy's ``cKDTree``, queried in
bulk), the rigid motion from the correspondences by the SVD (Kabsch) solution.

:func:`relocalise` starts ICP at the old pose, then at several poses where the colour
histogram of changed regions resembles the hypothesis, keeps the best and refines it on the
inliers. :func:`relocalise_open3d` does the same with Open3D's coloured ICP for comparison.

Why one module of over 500 lines: it is one concept, the colour ICP relocalisation — its
parameters, the 6-D tree, the ICP step, the starts and the visibility-aware score — whose
parts the multi-start search uses together (the descriptor's search and verification reuse
the tree, the ICP step and the histograms).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from perception.push.cloud import MAX_CHROMA_DISTANCE, OrganisedCloud, axis_depth

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class IcpConfig:
    """Parameters of colour ICP and the multi-start search.

    Attributes:
        colour_weight_m: Cartesian equivalent of the largest normalised-RGB distance, metres.
        max_iterations: iterations per ICP run.
        search_iterations: iterations of each multi-start run before the best are continued.
        n_continue: this many of the best starts are iterated to convergence.
        unchanged_score_m: an old-pose match this good (metres) …
        unchanged_motion_m: … that moved less than this counts as unchanged: no search.
        tie_margin_m: matches within this of the best score count as equally good; of
            those the smallest motion wins.
        visibility_aware: candidates are scored without the points the motion turned out of
            the camera's view (when the after cloud is given).
        min_visible: a candidate must leave at least this share of points visible.
        tolerance: stop when the relative decrease of the mean distance is below this.
        max_correspondence_m: pairs farther than this (6-D) are ignored, metres.
        search_points: points of the hypothesis used in each multi-start run.
        refine_points: points used in the final refinement.
        inlier_m: refinement keeps pairs closer than this (6-D), metres.
        n_regions: how many similar-colour regions seed starts.
        yaw_starts_rad: rotations about the up axis tried at each seed.
        small_turn_rad: besides the ``n_continue`` best starts, the best one whose motion
            turns the hypothesis by at most this is iterated to convergence too.
        histogram_bins: bins per chroma axis of the colour histograms.
        min_histogram_similarity: regions less similar than this (Bhattacharyya coefficient) are
            not tried.
        push_start_fractions: given the push's intended displacement of the hypothesis,
            starts are also the hypothesis moved by these fractions of it (turned by each
            of ``push_start_yaws_rad``), and the best of them is iterated to convergence
            besides the ``n_continue`` best starts. The colour-region starts put a small
            object pushed against a same-coloured larger one onto the larger one's corner,
            which the short runs can score best (see :func:`push_starts`). Empty: no push
            starts.
        push_start_yaws_rad: see ``push_start_fractions``, radians. Not half a turn: a push
            seldom turns an object that far, and a symmetric box fits half-turned about as
            well.
        push_backward: given the push's intended displacement, a moved pose of the pushed
            hypothesis whose centre went back against the push by more than this fraction of
            the push's length is not taken (the old pose always can be; 1: off). The hand
            only pushes forward; 0.4 leaves the objects a push toppled back a little.
    """

    colour_weight_m: float = 0.10
    max_iterations: int = 25
    search_iterations: int = 8
    n_continue: int = 2
    unchanged_score_m: float = 0.004
    unchanged_motion_m: float = 0.01
    tie_margin_m: float = 0.00025
    visibility_aware: bool = True
    min_visible: float = 0.3
    tolerance: float = 1e-3
    max_correspondence_m: float = 0.04
    search_points: int = 300
    refine_points: int = 1500
    inlier_m: float = 0.012
    n_regions: int = 4
    yaw_starts_rad: tuple[float, ...] = (0.0, np.pi / 2, np.pi, -np.pi / 2)
    small_turn_rad: float = np.pi / 4
    histogram_bins: int = 8
    min_histogram_similarity: float = 0.5
    push_start_fractions: tuple[float, ...] = (0.5, 1.0)
    push_start_yaws_rad: tuple[float, ...] = (0.0, np.pi / 2, -np.pi / 2)
    push_backward: float = 0.4


@dataclass
class IcpResult:
    """The outcome of one ICP run.

    Attributes:
        T: (4, 4) float64 motion applied to the source, world frame.
        mean_distance_m: mean 6-D distance of the inlier pairs, metres.
        score_m: mean 6-D distance with every pair truncated at the correspondence limit
            (lower = better; comparable between runs), metres.
        inlier_fraction: share of source points with a correspondence under ``inlier_m``.
        iterations: iterations run.
    """

    T: np.ndarray
    mean_distance_m: float
    score_m: float
    inlier_fraction: float
    iterations: int


@dataclass
class Relocalisation:
    """Best motion of a hypothesis and how it was found.

    Attributes:
        result: the refined ICP result.
        start: which start won (``"old_pose"`` or ``"region<i>/yaw<j>"``).
        n_starts: ICP runs tried.
        seconds: wall time.
    """

    result: IcpResult
    start: str
    n_starts: int
    seconds: float
    tried: list[str] = field(default_factory=list)


def colour_scale(colour_weight_m: float) -> float:
    """Factor turning normalised RGB into metres."""
    return colour_weight_m / MAX_CHROMA_DISTANCE


class ColourTree:
    """A KD-tree over ``[xyz, w·chroma]`` of a target cloud.

    Args:
        points: (M, 3) float64 positions, metres.
        chroma: (M, 3) normalised RGB.
        colour_weight_m: as in :class:`IcpConfig`.
    """

    def __init__(self, points: np.ndarray, chroma: np.ndarray, colour_weight_m: float) -> None:
        self.points = np.asarray(points, dtype=np.float64)
        self.scale = colour_scale(colour_weight_m)
        self.features = np.hstack([self.points, self.scale * np.asarray(chroma, np.float64)])
        self.tree = cKDTree(self.features) if len(self.points) else None

    def __len__(self) -> int:
        return len(self.points)

    def query(
        self, points: np.ndarray, chroma: np.ndarray, max_distance_m: float = np.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """6-D nearest neighbours: ``(distance_m, index)``; index ``len(self)`` when none."""
        if self.tree is None:
            return np.full(len(points), np.inf), np.full(len(points), 0, dtype=np.int64)
        q = np.hstack([points, self.scale * np.asarray(chroma, np.float64)])
        workers = 2 if len(q) > 20000 else 1  # thread start-up costs more than small queries
        d, i = self.tree.query(q, distance_upper_bound=max_distance_m, workers=workers)
        return np.asarray(d), np.asarray(i, dtype=np.int64)


def rigid_fit(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Least-squares rigid motion (4, 4) mapping ``src`` (N, 3) onto ``dst`` (N, 3) (Kabsch)."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    H = (src - cs).T @ (dst - cd)
    U, _, Vt = np.linalg.svd(H)
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ D @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = cd - R @ cs
    return T


def transform(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to (N, 3) points."""
    return np.asarray(points @ T[:3, :3].T + T[:3, 3])


def colour_icp(
    points: np.ndarray,
    chroma: np.ndarray,
    target: ColourTree,
    T_init: np.ndarray,
    config: IcpConfig | None = None,
    max_correspondence_m: float | None = None,
    pairable: Callable[[np.ndarray], np.ndarray] | None = None,
) -> IcpResult:
    """Register source points to a target in position + colour (:func:`icp_motion`), and
    score the motion found (:func:`evaluate`)."""
    cfg = config or IcpConfig()
    T, it = icp_motion(points, chroma, target, T_init, cfg, max_correspondence_m, pairable)
    return evaluate(points, chroma, target, T, cfg, max_correspondence_m, it)


def icp_motion(
    points: np.ndarray,
    chroma: np.ndarray,
    target: ColourTree,
    T_init: np.ndarray,
    config: IcpConfig | None = None,
    max_correspondence_m: float | None = None,
    pairable: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, int]:
    """Register source points to a target in position + colour: the motion (4, 4) and the
    iterations run, not scored (a caller that scores the motion its own way, or only uses
    it, saves :func:`evaluate`'s query of the tree).

    Args:
        points: (N, 3) float64 source positions, metres, world frame.
        chroma: (N, 3) source normalised RGB.
        target: the target's colour KD-tree.
        T_init: (4, 4) initial motion.
        config: parameters.
        max_correspondence_m: overrides ``config.max_correspondence_m``.
        pairable: given the moved points (N, 3), which of them may be paired, e.g. those
            the target's camera can see (:func:`seen_by`): a side the motion turned away
            has nothing to match and would otherwise pull the pose onto the visible
            surfaces. All points are paired while fewer than ``config.min_visible`` may be.
    """
    cfg = config or IcpConfig()
    dmax = cfg.max_correspondence_m if max_correspondence_m is None else max_correspondence_m
    T = np.array(T_init, dtype=np.float64)
    prev = np.inf
    it = 0
    for it in range(1, cfg.max_iterations + 1):  # noqa: B007 - reported below
        moved = transform(T, points)
        d, j = target.query(moved, chroma, dmax)
        ok = np.isfinite(d)
        if pairable is not None:
            seen = ok & pairable(moved)
            if seen.sum() >= cfg.min_visible * len(moved):
                ok = seen
        if ok.sum() < 3:
            break
        mean = float(np.mean(np.minimum(d, dmax)))
        dT = rigid_fit(moved[ok], target.points[j[ok]])
        T = dT @ T
        if prev < np.inf and (prev - mean) <= cfg.tolerance * prev:
            break
        prev = mean
    return T, it


def evaluate(
    points: np.ndarray,
    chroma: np.ndarray,
    target: ColourTree,
    T: np.ndarray,
    config: IcpConfig | None = None,
    max_correspondence_m: float | None = None,
    iterations: int = 0,
) -> IcpResult:
    """Score a motion without iterating: distances of the moved points to the target."""
    cfg = config or IcpConfig()
    dmax = cfg.max_correspondence_m if max_correspondence_m is None else max_correspondence_m
    d, _ = target.query(transform(T, points), chroma, dmax)
    ok = np.isfinite(d)
    inl = d < cfg.inlier_m
    return IcpResult(
        T=np.array(T, dtype=np.float64),
        mean_distance_m=float(np.mean(d[ok])) if ok.any() else float("inf"),
        score_m=float(np.mean(np.minimum(d, dmax))) if len(d) else float("inf"),
        inlier_fraction=float(np.mean(inl)) if len(inl) else 0.0,
        iterations=iterations,
    )


def chroma_histogram(chroma: np.ndarray, bins: int) -> np.ndarray:
    """Normalised 2-D histogram (bins × bins, flattened) of (r, g) chromaticity."""
    h, _, _ = np.histogram2d(chroma[:, 0], chroma[:, 1], bins=bins, range=[[0, 1], [0, 1]])
    flat = np.asarray(h, dtype=np.float64).reshape(-1)
    return np.asarray(flat / max(float(flat.sum()), 1.0))


def bhattacharyya(h1: np.ndarray, h2: np.ndarray) -> float:
    """Bhattacharyya coefficient of two normalised histograms (1 = identical)."""
    return float(np.sum(np.sqrt(h1 * h2)))


def _subsample(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    return np.arange(n) if n <= k else np.sort(rng.choice(n, k, replace=False))


def _turn_rad(T: np.ndarray) -> float:
    """Rotation angle of a (4, 4) rigid motion, radians."""
    c = (float(np.trace(T[:3, :3])) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def _yaw_about(centre: np.ndarray, up: np.ndarray, yaw: float) -> np.ndarray:
    up = up / np.linalg.norm(up)
    Kx = np.array([[0, -up[2], up[1]], [up[2], 0, -up[0]], [-up[1], up[0], 0]])
    R = np.eye(3) + np.sin(yaw) * Kx + (1 - np.cos(yaw)) * Kx @ Kx
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = centre - R @ centre
    return T


def initial_poses(
    points: np.ndarray,
    chroma: np.ndarray,
    regions: list[tuple[np.ndarray, np.ndarray]],
    up: np.ndarray,
    config: IcpConfig,
) -> list[tuple[str, np.ndarray]]:
    """Starting motions: the hypothesis moved onto similar-colour changed regions, turned.

    Args:
        points, chroma: the hypothesis, (N, 3) each.
        regions: candidate regions after the push, each ``(points (M, 3), chroma (M, 3))``.
        up: (3,) the table's up direction.
        config: parameters.

    Returns:
        ``(name, T)`` pairs, most similar region first.
    """
    h_hyp = chroma_histogram(chroma, config.histogram_bins)
    c_hyp = points.mean(axis=0)
    scored = []
    for i, (rp, rc) in enumerate(regions):
        if len(rp) < 10:
            continue
        sim = bhattacharyya(h_hyp, chroma_histogram(rc, config.histogram_bins))
        if sim >= config.min_histogram_similarity:
            scored.append((sim, i, rp.mean(axis=0)))
    scored.sort(key=lambda s: -s[0])
    out = []
    for _sim, i, c_reg in scored[: config.n_regions]:
        out += _slid_and_turned(c_hyp, c_reg - c_hyp, up, f"region{i}", config.yaw_starts_rad)
    return out


def _slid_and_turned(
    centre: np.ndarray, shift: np.ndarray, up: np.ndarray, name: str, yaws: tuple[float, ...]
) -> list[tuple[str, np.ndarray]]:
    """Motions turning about ``centre`` by each of ``yaws`` and sliding by the horizontal
    part of ``shift`` (objects slide on the table: the height is kept)."""
    flat = shift - (shift @ up) * up / (up @ up)
    out = []
    for j, yaw in enumerate(yaws):
        T = _yaw_about(centre, up, yaw)
        T[:3, 3] += flat
        out.append((f"{name}/yaw{j}", T))
    return out


#: the name of every start :func:`push_starts` makes begins so
PUSH_START = "push"


def push_starts(
    points: np.ndarray, push_shift: np.ndarray, up: np.ndarray, config: IcpConfig
) -> list[tuple[str, np.ndarray]]:
    """Starting motions from the push: the hypothesis slid by each of
    ``push_start_fractions`` of the push's intended displacement ``push_shift`` (3,), turned.

    A pushed object goes the way the hand pushed it, rarely as far (the hand meets it after
    a run-up and it may slide off sideways); colour-region starts alone miss it where a
    larger object of its colour moved too."""
    c = points.mean(axis=0)
    out = []
    for i, f in enumerate(config.push_start_fractions):
        shift = f * np.asarray(push_shift, dtype=np.float64)
        out += _slid_and_turned(c, shift, up, f"{PUSH_START}{i}", config.push_start_yaws_rad)
    return out


def visible_score(
    points: np.ndarray,
    chroma: np.ndarray,
    target: ColourTree,
    T: np.ndarray,
    config: IcpConfig,
    view: OrganisedCloud | None = None,
) -> float:
    """Mean truncated 6-D distance after motion ``T``, ignoring points the camera cannot see.

    With ``view`` (the cloud the target was built from), moved points that fall behind the
    surface the camera saw — sides the motion turned away — or outside the image are left
    out, so a correct pose is not penalised for them; at least ``min_visible`` of the points
    must stay visible.
    """
    dmax = config.max_correspondence_m
    moved = transform(T, points)
    d, _ = target.query(moved, chroma, dmax)
    trunc = np.minimum(d, dmax)
    if view is None or not config.visibility_aware:
        return float(np.mean(trunc))
    hidden = hidden_from(view, moved, config.inlier_m)
    if np.mean(~hidden) < config.min_visible:
        return dmax
    return float(np.mean(trunc[~hidden]))


def hidden_from(view: OrganisedCloud, points: np.ndarray, tolerance_m: float) -> np.ndarray:
    """(N,) bool: ``points`` the camera of ``view`` cannot see — outside the image, or more
    than ``tolerance_m`` (along the camera axis) behind the surface it saw there."""
    idx, inside = view.project(points)
    z = axis_depth(points, view.T_world_cam)
    z_seen = np.nan_to_num(axis_depth(view.points_world[idx], view.T_world_cam), nan=np.inf)
    return np.asarray(~inside | (view.valid[idx] & (z > z_seen + tolerance_m)))


def seen_by(view: OrganisedCloud, tolerance_m: float) -> Callable[[np.ndarray], np.ndarray]:
    """A ``pairable`` test for :func:`colour_icp`: the points the camera of ``view`` can
    see (:func:`hidden_from`)."""
    return lambda moved: ~hidden_from(view, moved, tolerance_m)


def along_push(
    points: np.ndarray, T: np.ndarray, push_shift: np.ndarray, up: np.ndarray
) -> tuple[float, float, float]:
    """How motion ``T`` moved the centre of ``points`` relative to the push ``push_shift``
    (3,), all along the table (whose normal is ``up``): ``(along, across, length)`` — metres
    along the push, metres sideways of it, and the push's own length (0: no horizontal
    push, and along and across 0 too)."""
    u = np.asarray(up, dtype=np.float64)
    u = u / np.linalg.norm(u)
    p = np.asarray(push_shift, dtype=np.float64)
    p = p - (p @ u) * u
    length = float(np.linalg.norm(p))
    if length < 1e-9:
        return 0.0, 0.0, 0.0
    c = points.mean(axis=0)
    d = transform(T, c[None])[0] - c
    d -= (d @ u) * u
    along = float(d @ p) / length
    across = float(np.linalg.norm(d - along * p / length))
    return along, across, length


def went_back(
    points: np.ndarray, T: np.ndarray, push_shift: np.ndarray, up: np.ndarray, fraction: float
) -> bool:
    """Whether motion ``T`` takes the centre of ``points`` back against the push
    ``push_shift`` (3,) by more than ``fraction`` of its length (:func:`along_push`); False
    for a push without horizontal length."""
    along, _, length = along_push(points, T, push_shift, up)
    return length > 0.0 and along < -fraction * length


def _to_continue(
    scored: list[tuple[float, str, np.ndarray]], cfg: IcpConfig
) -> list[tuple[float, str, np.ndarray]]:
    """The starts (sorted best first) that are iterated to convergence: the ``n_continue``
    best, the best that turned the hypothesis by at most ``small_turn_rad`` and the best
    push start."""
    go_on = scored[: cfg.n_continue]
    # the best start that turned the hypothesis little goes on too: seen from one side, a
    # symmetric object turned half-way round hides the sides that disagree and can look best
    # after the short search runs, but pushes rarely turn objects that far
    little = [s for s in scored if _turn_rad(s[2]) <= cfg.small_turn_rad]
    # and so does the best start from the push
    pushed = [s for s in scored if s[1].startswith(PUSH_START)]
    for extra in (little, pushed):
        if extra and all(extra[0] is not s for s in go_on):
            go_on.append(extra[0])
    return go_on


def relocalise(
    points: np.ndarray,
    chroma: np.ndarray,
    full_target: ColourTree,
    search_target: ColourTree,
    regions: list[tuple[np.ndarray, np.ndarray]],
    up: np.ndarray,
    config: IcpConfig | None = None,
    seed: int = 0,
    view: OrganisedCloud | None = None,
    push_shift: np.ndarray | None = None,
) -> Relocalisation:
    """Find where a hypothesis went: ICP from the old pose, then multi-start, then refine.

    Args:
        points: (N, 3) float64 hypothesis points before the push, world frame.
        chroma: (N, 3) their normalised RGB.
        full_target: the whole cloud after the push (old-pose test and refinement).
        search_target: the changed part of the cloud after the push (multi-start search).
        regions: similar-colour seed regions (see :func:`initial_poses`).
        up: (3,) table up direction.
        config: parameters.
        seed: subsampling seed.
        view: the cloud after the push, for visibility-aware scoring of the candidates.
        push_shift: (3,) the push's intended displacement of the hypothesis (when it is the
            one pushed), for more starts (:func:`push_starts`); a pose far back against it
            is not taken (``push_backward``).
    """
    cfg = config or IcpConfig()
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    s = _subsample(len(points), cfg.search_points, rng)
    ps, cs = points[s], chroma[s]
    search_cfg = replace(cfg, max_iterations=cfg.search_iterations)
    old = colour_icp(ps, cs, full_target, np.eye(4), cfg)
    moved_m = float(np.mean(np.linalg.norm(transform(old.T, ps) - ps, axis=1)))
    tried = ["old_pose"]
    if old.score_m <= cfg.unchanged_score_m and moved_m <= cfg.unchanged_motion_m:
        final = evaluate(points, chroma, full_target, old.T, cfg)
        return Relocalisation(final, "old_pose", 1, time.perf_counter() - t0, tried)
    # judge every start on the full cloud so old-pose and moved matches compare fairly
    old_score = visible_score(ps, cs, full_target, old.T, cfg, view)
    scored: list[tuple[float, str, np.ndarray]] = [(old_score, "old_pose", old.T)]
    if len(search_target) >= 10:
        starts = initial_poses(points, chroma, regions, up, cfg)
        if push_shift is not None:
            starts += push_starts(points, push_shift, up, cfg)
        for name, T0 in starts:
            T_s, _ = icp_motion(ps, cs, search_target, T0, search_cfg)
            scored.append((visible_score(ps, cs, full_target, T_s, cfg, view), name, T_s))
            tried.append(name)
    scored.sort(key=lambda s: s[0])
    finals: list[tuple[float, float, str, np.ndarray]] = [(old_score, moved_m, "old_pose", old.T)]
    for _score, name, T in _to_continue(scored, cfg):
        if name == "old_pose":
            continue
        T_run, _ = icp_motion(ps, cs, full_target, T, cfg)
        motion = float(np.mean(np.linalg.norm(transform(T_run, ps) - ps, axis=1)))
        score = visible_score(ps, cs, full_target, T_run, cfg, view)
        finals.append((score, motion, name, T_run))
    best_name, best_T = _best_final(finals, points, push_shift, up, cfg)
    final = _refined(points, chroma, full_target, best_T, cfg, rng)
    return Relocalisation(final, best_name, len(scored), time.perf_counter() - t0, tried)


def _best_final(
    finals: list[tuple[float, float, str, np.ndarray]],
    points: np.ndarray,
    push_shift: np.ndarray | None,
    up: np.ndarray,
    cfg: IcpConfig,
) -> tuple[str, np.ndarray]:
    """The winning start of ``(score, motion, name, T)`` finals: none far back against the
    push (``push_backward``; the old pose always stays), and of the (nearly, ``tie_margin_m``)
    equally good the smallest motion — a symmetric object turned half-way round fits as well,
    but the push did not turn it."""
    if push_shift is not None:
        # the hand pushes forward: a pose far back against the push is another object
        finals = [
            f
            for f in finals
            if f[2] == "old_pose" or not went_back(points, f[3], push_shift, up, cfg.push_backward)
        ]
    best_score = min(f[0] for f in finals)
    ties = [f for f in finals if f[0] <= best_score + cfg.tie_margin_m]
    _s, _m, best_name, best_T = min(ties, key=lambda f: f[1])
    return best_name, best_T


def _refined(
    points: np.ndarray,
    chroma: np.ndarray,
    full_target: ColourTree,
    T: np.ndarray,
    cfg: IcpConfig,
    rng: np.random.Generator,
) -> IcpResult:
    """The motion ``T`` refined by ICP on its inliers (``refine_points`` of the points, within
    twice ``inlier_m``; unrefined with fewer than 10), evaluated."""
    r = _subsample(len(points), cfg.refine_points, rng)
    pr, cr = points[r], chroma[r]
    d, _ = full_target.query(transform(T, pr), cr, cfg.max_correspondence_m)
    keep = d < 2.0 * cfg.inlier_m
    if keep.sum() >= 10:
        T, _ = icp_motion(pr[keep], cr[keep], full_target, T, cfg, 2.0 * cfg.inlier_m)
    return evaluate(pr, cr, full_target, T, cfg)


def relocalise_open3d(
    points: np.ndarray,
    rgb: np.ndarray,
    target_points: np.ndarray,
    target_rgb: np.ndarray,
    starts: list[tuple[str, np.ndarray]],
    max_correspondence_m: float = 0.02,
    voxel_m: float = 0.005,
) -> tuple[np.ndarray, float, float]:
    """Open3D's coloured ICP (Park et al.) from the same starts, best by fitness then RMSE.

    Args:
        points, rgb: (N, 3) source positions (metres) and colours (0…1).
        target_points, target_rgb: (M, 3) target positions and colours.
        starts: initial motions, as from :func:`initial_poses` plus the identity.
        max_correspondence_m: correspondence distance, metres.
        voxel_m: normal-estimation radius scale, metres.

    Returns:
        ``(T, fitness, seconds)``.
    """
    import open3d as o3d

    t0 = time.perf_counter()
    reg = o3d.pipelines.registration

    def pcd(p: np.ndarray, c: np.ndarray) -> o3d.geometry.PointCloud:
        out = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
        out.colors = o3d.utility.Vector3dVector(np.asarray(c, dtype=np.float64))
        out.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=4 * voxel_m, max_nn=30))
        return out

    src = pcd(points, rgb)
    tgt = pcd(target_points, target_rgb)
    best_T, best_fit, best_rmse = np.eye(4), -1.0, np.inf
    for _name, T0 in starts:
        try:
            res = reg.registration_colored_icp(
                src,
                tgt,
                max_correspondence_m,
                T0,
                reg.TransformationEstimationForColoredICP(),
                reg.ICPConvergenceCriteria(
                    relative_fitness=1e-6, relative_rmse=1e-6, max_iteration=30
                ),
            )
        except RuntimeError as exc:  # too few correspondences
            log.debug("coloured ICP failed from a start: %s", exc)
            continue
        if res.fitness > best_fit + 1e-6 or (
            abs(res.fitness - best_fit) <= 1e-6 and res.inlier_rmse < best_rmse
        ):
            best_T, best_fit, best_rmse = (
                np.asarray(res.transformation),
                res.fitness,
                res.inlier_rmse,
            )
    return best_T, float(best_fit), time.perf_counter() - t0
