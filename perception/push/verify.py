"""Accepting, verifying and extending a relocalised hypothesis (paper §IV-B)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from perception.push.cloud import OrganisedCloud, axis_depth
from perception.push.colour_icp import ColourTree, IcpConfig, transform
from perception.push.types import Hypothesis
from perception.table import noise_height_threshold


@dataclass(frozen=True)
class VerifyConfig:
    """Thresholds of verification.

    Attributes:
        min_motion_m: a hypothesis must move more than this on average, metres (paper: 3 cm).
        max_score_m: mean truncated position+colour distance after the motion, metres.
        min_changed_fraction: share of its moved points that must land in changed space.
        max_foreign_unchanged: a pushed or followed hypothesis whose moved points land in
            unchanged space away from its own old place (farther than ``extend_step_m`` from
            every point it had before the push) for more than this share is searched for once
            more elsewhere
            (:func:`~perception.push.tracking.relocalisation.relocalise_and_verify`): where
            nothing changed, whatever stood there stayed, so it matched a static neighbour (a
            same-coloured twin), not itself; a large object pushed a little lands in unchanged
            space only on its own old place (0–1; 1: never, and the share is not computed).
            0.25 caught the pushed objects that landed on a static same-coloured neighbour.
        point_distance_m: a point is verified when its nearest neighbour (position + colour)
            after the motion is closer than this, metres …
        extend_step_m: … and candidates are changed points within this of the object, metres,
        extend_steps: grown this many times.
        min_height_m: candidate points must be at least this far above the table, metres …
        min_height_floor_m: … or, on a table that the depth shows with little noise, at least
            ``height_noise_factor`` × its noise (robust standard deviation of the heights near
            the plane) and this, metres.
        height_noise_factor: see ``min_height_floor_m``.
        min_points: hypotheses with fewer verified points are rejected.
        consistent_extension: candidates must also be consistent with the hypothesis' motion:
            moved back by it, a candidate must match the cloud before the push (position +
            colour). Off: every changed point near the object is a candidate (the paper).
        continuous_extension: grow through the image instead of through 3-D balls, only
            between neighbouring pixels whose points are closer than ``max_jump_m`` (no depth
            discontinuity), and across a colour foreign to the object's core only where the
            surface is smooth (normals within ``max_normal_deg``); the segment keeps only the
            parts so connected to points descending from the first verified core. A touching
            neighbour that moved alike is then cut off at the occluding edge or the crease
            between the two. Off: the paper's growth (every changed point near the object).
        max_jump_m: largest distance between the points of two neighbouring pixels on one
            surface, metres.
        max_normal_deg: largest normal change between neighbouring pixels of a smooth surface
            where the colour leaves the core's colours, degrees.
        core_colour_distance: a colour (normalised RGB) closer than this to one of the core's
            colours belongs to the object's appearance.
        min_core_points: when fewer verified points than this descend from the first core
            (the faces the object was first verified by turned away or hid), every verified
            point becomes the core, and their colours join the core's (0: never). Without it
            an object first verified by one face shrinks to the few points of that face
            still in view. 30: ``min_points``.
        cut_concave: neighbouring pixels on a concave crease (a valley seen from the camera,
            sharper than ``max_normal_deg``) are not joined, whatever their colours: where two
            convex objects touch in view they meet in such a valley, while the edges between
            an object's own faces are convex.
        join_convex: a colour foreign to the core is also joined across a convex crease (an
            object's differently coloured faces), not only across smooth surface.
        min_foreign_enclosure: a part of colours foreign to the core, joined to the object
            only across smooth surface, is kept when at least this share of its outline borders
            on the object's own colours (0: always kept).
        max_seam_valley: a part of colours foreign to the core is cut off when more than this
            share of the neighbouring pixel pairs on its seam with the object's own colours
            (those without a depth jump) lies on a concave crease (1: never).
        ridge_majority: a foreign part joined to the own colours across a convex crease counts
            as the object's differently coloured face only when its seam with them holds at
            least as many pairs on a convex crease as on a concave one: where two touching
            objects meet in a valley a few pairs along it bend the other way by noise.
        max_seam_jump: a part of colours foreign to the core is cut off when more than this
            share of the neighbouring pixel pairs between it and the object's own colours
            (depth jumps included) are depth jumps (farther apart than ``max_jump_m``): a
            neighbour seen beside the object meets it mostly at an occluding edge, touching it
            in a few pairs, while an object's own faces and prints continue its surface
            (0–1; 1: never); parts of fewer than ``min_points`` pixels are left to the other
            tests (a box's small outline parts were lost to it).
        min_part_share: a connected part is kept when it holds at least this share of the core
            points of the part holding most (0–1; 0: every part holding a core point). 0.3
            was a trade and not taken.
        crease_min_bend: a crease is convex / concave when the normalised bend
            ``(n_a − n_b)·(p_a − p_b)/|p_a − p_b|`` is above this / below its negative …
        crease_max_along: … and, for a convex one, the pair crosses it: the cosine between the
            pair and the crease direction is below this.
    """

    min_motion_m: float = 0.03
    max_score_m: float = 0.015
    min_changed_fraction: float = 0.5
    max_foreign_unchanged: float = 0.25
    point_distance_m: float = 0.012
    extend_step_m: float = 0.012
    extend_steps: int = 12
    min_height_m: float = 0.008
    min_height_floor_m: float = 0.003
    height_noise_factor: float = 4.0
    min_points: int = 30
    consistent_extension: bool = True
    continuous_extension: bool = True
    max_jump_m: float = 0.01
    max_normal_deg: float = 30.0
    core_colour_distance: float = 0.04
    min_core_points: int = 30
    cut_concave: bool = True
    join_convex: bool = True
    crease_min_bend: float = 0.15
    min_part_share: float = 0.2
    crease_max_along: float = 0.3
    min_foreign_enclosure: float = 0.5
    max_seam_valley: float = 0.4
    ridge_majority: bool = True
    max_seam_jump: float = 0.5


def height_threshold(heights_m: np.ndarray, config: VerifyConfig) -> float:
    """Height above the table (metres) a point needs to count as part of an object:
    :func:`perception.table.noise_height_threshold` with ``min_height_m`` as the ceiling,
    ``min_height_floor_m`` as the floor and ``height_noise_factor``.

    Args:
        heights_m: (N,) signed heights above the supporting plane of the valid points, metres.
        config: thresholds.
    """
    return noise_height_threshold(
        heights_m, config.min_height_m, config.min_height_floor_m, config.height_noise_factor
    )


def mean_displacement(T: np.ndarray, points: np.ndarray) -> float:
    """Mean distance (metres) the points travel under the (4, 4) motion ``T``."""
    return float(np.mean(np.linalg.norm(transform(T, points) - points, axis=1)))


@dataclass
class Verification:
    """Per-point outcome of verification.

    Attributes:
        verified: (N,) bool per hypothesis point.
        matched_index: (N,) int64 flat pixel in the after frame each point matched (-1: none).
        changed_fraction: share of moved points whose match lies in changed space.
        score_m: mean truncated 6-D distance after the motion, metres.
        foreign_unchanged: share of moved points whose match lies in unchanged space farther
            than ``extend_step_m`` from every point of the hypothesis before the push (0 when
            ``config.max_foreign_unchanged`` is 1: not computed).
    """

    verified: np.ndarray
    matched_index: np.ndarray
    changed_fraction: float
    score_m: float
    foreign_unchanged: float = 0.0


def verify_points(
    hyp: Hypothesis,
    T: np.ndarray,
    after: OrganisedCloud,
    after_tree: ColourTree,
    after_index: np.ndarray,
    changed_after: np.ndarray,
    config: VerifyConfig,
    icp: IcpConfig,
) -> Verification:
    """Check each point: after the motion it matches its 6-D neighbour and lies in changed space.

    Args:
        hyp: the hypothesis before the push.
        T: (4, 4) its estimated motion.
        after: the cloud after the push.
        after_tree: colour KD-tree over the valid after points.
        after_index: (M,) flat pixel of each point of ``after_tree``.
        changed_after: (H*W,) bool changed mask of the after frame.
        config, icp: thresholds.
    """
    moved = transform(T, hyp.points_world)
    d, j = after_tree.query(moved, hyp.chroma, icp.max_correspondence_m)
    found = np.isfinite(d)
    matched = np.full(len(hyp), -1, dtype=np.int64)
    matched[found] = after_index[j[found]]
    in_changed = np.zeros(len(hyp), dtype=bool)
    in_changed[found] = changed_after[matched[found]]
    verified = found & (d < config.point_distance_m) & in_changed
    score = float(np.mean(np.minimum(d, icp.max_correspondence_m))) if len(d) else np.inf
    foreign = 0.0
    still = np.flatnonzero(found & ~in_changed)
    if len(still) and config.max_foreign_unchanged < 1.0:
        d_own, _ = cKDTree(hyp.points_world).query(
            after.points_world[matched[still]], distance_upper_bound=config.extend_step_m
        )
        foreign = float(np.sum(~np.isfinite(d_own)) / len(hyp))
    return Verification(verified, matched, float(np.mean(in_changed)), score, foreign)


def motion_consistent(
    pixel_index: np.ndarray,
    T: np.ndarray,
    after: OrganisedCloud,
    before: OrganisedCloud,
    before_tree: ColourTree,
    distance_m: float,
) -> np.ndarray:
    """(P,) bool: after-frame points consistent with having moved by ``T``.

    Moved back by ``T⁻¹`` a point must either match the cloud before the push (position +
    colour) or fall where the camera could not see before (behind the surface it saw: a side
    the motion revealed).
    """
    back = transform(np.linalg.inv(T), after.points_world[pixel_index])
    d, _ = before_tree.query(back, after.chroma[pixel_index], distance_m)
    match = np.isfinite(d) & (d < distance_m)
    idx, inside = before.project(back)
    z_back = axis_depth(back, before.T_world_cam)
    z_seen = axis_depth(before.points_world[idx], before.T_world_cam)
    hidden = inside & before.valid[idx] & (z_back > np.nan_to_num(z_seen, nan=np.inf) + distance_m)
    return np.asarray(match | hidden)


def extend(
    seed_index: np.ndarray,
    after: OrganisedCloud,
    pool_mask: np.ndarray,
    config: VerifyConfig,
) -> np.ndarray:
    """Grow a set of after-frame pixels through changed object points near it.

    Args:
        seed_index: (S,) flat pixels of verified points in the after frame.
        after: the cloud after the push.
        pool_mask: (H*W,) bool, pixels that may become candidates (changed, above the table).
        config: step and number of growth steps.

    Returns:
        (C,) int64 flat pixels of the candidates added (disjoint from the seeds).
    """
    pool = np.flatnonzero(pool_mask)
    if len(pool) == 0 or len(seed_index) == 0:
        return np.zeros(0, dtype=np.int64)
    pool_pts = after.points_world[pool]
    tree = cKDTree(pool_pts)
    taken = np.zeros(len(pool), dtype=bool)
    is_seed = np.isin(pool, seed_index)
    taken |= is_seed
    frontier = after.points_world[np.unique(seed_index)]
    for _ in range(config.extend_steps):
        if len(frontier) == 0:
            break
        if len(frontier) > 4000:
            frontier = frontier[:: len(frontier) // 4000 + 1]
        hits = tree.query_ball_point(frontier, config.extend_step_m, workers=1, return_sorted=False)
        new = np.unique(
            np.concatenate([np.asarray(h, dtype=np.int64) for h in hits] or [np.zeros(0, np.int64)])
        )
        new = new[~taken[new]]
        if len(new) == 0:
            break
        taken[new] = True
        frontier = pool_pts[new]
    return pool[taken & ~is_seed]


def _one_sided(fwd: np.ndarray, bwd: np.ndarray) -> np.ndarray:
    """Per pixel the shorter of two (…, 3) differences (NaN counts as infinitely long)."""
    lf = np.nan_to_num(np.linalg.norm(fwd, axis=-1), nan=np.inf)
    lb = np.nan_to_num(np.linalg.norm(bwd, axis=-1), nan=np.inf)
    return np.where((lf <= lb)[..., None], fwd, bwd)


def pixel_normals(cloud: OrganisedCloud) -> np.ndarray:
    """(H*W, 3) unit normals from the organised grid, NaN where unknown, towards the camera.

    Each pixel takes, along each image axis, the shorter of the forward and backward
    difference: at a depth jump or a crease the normal is that of one of the two surfaces,
    not a blend across them.
    """
    h, w = cloud.image_shape
    p = cloud.points_world.reshape(h, w, 3)
    fu = np.full_like(p, np.nan)
    fv = np.full_like(p, np.nan)
    fu[:, :-1] = p[:, 1:] - p[:, :-1]
    fv[:-1, :] = p[1:, :] - p[:-1, :]
    bu = np.full_like(p, np.nan)
    bv = np.full_like(p, np.nan)
    bu[:, 1:] = fu[:, :-1]
    bv[1:, :] = fv[:-1, :]
    n = np.cross(_one_sided(fu, bu), _one_sided(fv, bv))
    with np.errstate(invalid="ignore", divide="ignore"):
        n /= np.linalg.norm(n, axis=2, keepdims=True)
    n = n.reshape(-1, 3)
    away = np.einsum("ij,ij->i", n, cloud.points_world - cloud.T_world_cam[:3, 3]) > 0
    n[away] *= -1.0
    return np.asarray(n)


def creases(
    n_a: np.ndarray, n_b: np.ndarray, dp: np.ndarray, config: VerifyConfig
) -> tuple[np.ndarray, np.ndarray]:
    """(E,) bool each: the pairs on a convex (ridge) and on a concave (valley) crease.

    With normals towards the camera, ``(n_a − n_b)·(p_a − p_b)`` is positive on a ridge and
    negative in a valley (as in LCCP, Christoph Stein et al. 2014). A ridge also has to be
    crossed: the pair must not run along the crease direction ``n_a × n_b`` (where two
    objects meet at a point, the pairs around it bend either way).
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        length = np.linalg.norm(dp, axis=1)
        bend = np.einsum("ij,ij->i", n_a - n_b, dp) / length
        edge = np.cross(n_a, n_b)
        along = np.abs(np.einsum("ij,ij->i", edge, dp)) / (np.linalg.norm(edge, axis=1) * length)
    bend = np.nan_to_num(bend, nan=0.0)
    along = np.nan_to_num(along, nan=1.0)
    convex = (bend > config.crease_min_bend) & (along < config.crease_max_along)
    concave = bend < -config.crease_min_bend
    return convex, concave


def unenclosed_foreign(
    nodes: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    ridge: np.ndarray,
    own: np.ndarray,
    image_shape: tuple[int, int],
    min_enclosure: float,
    seam: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    max_seam_valley: float = 1.0,
    seam_ridge: np.ndarray | None = None,
    seam_jump: tuple[np.ndarray, np.ndarray] | None = None,
    max_seam_jump: float = 1.0,
    min_jump_part: int = 0,
) -> np.ndarray:
    """(N,) bool per node: foreign-coloured parts joined to the object only across smooth surface
    and bordering on the object's own colours along less than ``min_enclosure`` of their outline.

    A print on a face lies inside the face's own colour (or between two of its parts); the
    face of a neighbour that touches the object in one plane shares one edge with it and is
    otherwise surrounded by other things. A part joined to the own colours across a convex
    crease (a face of another colour) is kept.

    Args:
        nodes: (N,) flat pixels of the graph's nodes.
        i, j: (E,) node ids of the joined pairs.
        ridge: (E,) bool, the pair was joined across a convex crease.
        own: (H*W,) bool, the pixel's colour is one of the core's.
        image_shape: (H, W).
        min_enclosure: smallest share of the outline on own-coloured nodes.
        seam: (C,) node ids each of the neighbouring pairs between own and foreign colours
            without a depth jump between them (joined or not), and (C,) bool whether the pair
            lies on a concave crease.
        max_seam_valley: a foreign part is also dropped when more than this share of its
            seam with the own colours is a valley: where two convex objects touch they meet
            in one, and only a few pairs along it join by chance (noisy normals), while an
            object's differently coloured faces meet at ridges and its prints on smooth
            surface.
        seam_ridge: (C,) bool per seam pair, on a convex crease: when given, a part joined
            across a convex crease is kept as a face of the object only when its seam holds at
            least as many ridge pairs as valley pairs.
        seam_jump: (D,) node ids each of the neighbouring pairs between own and foreign
            colours with a depth jump between them.
        max_seam_jump: a foreign part is also dropped when more than this share of its seam
            pairs (``seam`` and ``seam_jump`` together) are depth jumps …
        min_jump_part: … when it has at least this many nodes (a few pixels along the
            outline are too few to tell).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    h, w = image_shape
    n = len(nodes)
    foreign = ~own[nodes]
    drop = np.zeros(n, dtype=bool)
    if not foreign.any():
        return drop
    ff = foreign[i] & foreign[j]
    g = coo_matrix((np.ones(int(ff.sum()), dtype=np.int8), (i[ff], j[ff])), shape=(n, n))
    _, comp = connected_components(g, directed=False)
    comp = np.where(foreign, comp, -1)
    n_comp = int(comp.max()) + 1
    # parts reaching the own colours across a convex crease
    mixed = foreign[i] != foreign[j]
    fi = np.where(foreign[i], i, j)[mixed & ridge]
    convex_part = np.zeros(n_comp, dtype=bool)
    convex_part[comp[fi]] = True
    # the part each seam pair's foreign pixel belongs to, and whether the pair is in a valley
    fs, valley = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    if seam is not None:
        si, sj, valley = seam
        fs = comp[np.where(foreign[si], si, sj)]
    if seam is not None and seam_ridge is not None:
        ridges = np.bincount(fs[seam_ridge], minlength=n_comp)
        convex_part &= ridges >= np.bincount(fs[valley], minlength=n_comp)
    # outline: 8-neighbour pairs from a part's pixel to a pixel outside the part
    part_flat = np.full(h * w, -1, dtype=np.int64)
    part_flat[nodes] = comp
    own_flat = np.zeros(h * w, dtype=bool)
    own_flat[nodes[~foreign]] = True
    part_img = part_flat.reshape(h, w)
    own_node = own_flat.reshape(h, w)
    outline = np.zeros(n_comp)
    enclosed = np.zeros(n_comp)
    pad_part = np.pad(part_img, 1, constant_values=-1)
    pad_own = np.pad(own_node, 1, constant_values=False)
    inside = part_img >= 0
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            other = pad_part[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
            border = inside & (other != part_img)
            ids = part_img[border]
            outline += np.bincount(ids, minlength=n_comp)
            on_own = pad_own[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w][border]
            enclosed += np.bincount(ids[on_own], minlength=n_comp)
    share = enclosed / np.maximum(outline, 1.0)
    bad = ~convex_part & (share < min_enclosure)
    if seam is not None and max_seam_valley < 1.0:
        length = np.bincount(fs, minlength=n_comp).astype(np.float64)
        in_valley = np.bincount(fs[valley], minlength=n_comp).astype(np.float64)
        bad |= in_valley > max_seam_valley * np.maximum(length, 1.0)
    if seam is not None and seam_jump is not None and max_seam_jump < 1.0:
        joined = np.bincount(fs, minlength=n_comp)
        ji, jj = seam_jump
        jumps = np.bincount(comp[np.where(foreign[ji], ji, jj)], minlength=n_comp)
        size = np.bincount(comp[foreign], minlength=n_comp)
        bad |= (jumps > max_seam_jump * np.maximum(joined + jumps, 1)) & (size >= min_jump_part)
    drop[foreign] = bad[comp[foreign]]
    return drop


@dataclass(frozen=True)
class _PixelPairs:
    """Neighbouring node pairs of :func:`connected_extension` (node ids).

    Attributes:
        join: (i, j) the pairs joined (one surface of the object).
        ridge: per joined pair, whether it crosses a convex crease.
        seam: (i, j, valley) pairs without a depth jump between own and foreign colours, and
            whether each lies on a concave crease.
        seam_ridge: per seam pair, whether it lies on a convex crease.
        jump: (i, j) pairs between own and foreign colours across a depth jump.
    """

    join: tuple[np.ndarray, np.ndarray]
    ridge: np.ndarray
    seam: tuple[np.ndarray, np.ndarray, np.ndarray]
    seam_ridge: np.ndarray
    jump: tuple[np.ndarray, np.ndarray]


def _pixel_pairs(
    nodes: np.ndarray,
    node_id: np.ndarray,
    own: np.ndarray,
    normals: np.ndarray,
    pts: np.ndarray,
    shape: tuple[int, int],
    config: VerifyConfig,
) -> _PixelPairs:
    """The 8-neighbourhood pairs of ``nodes`` (flat pixels; ``node_id`` maps a pixel to its
    node), classified: joined when closer than ``max_jump_m`` and of the core's colours
    (``own``; not across a concave crease with ``cut_concave``) or smooth (or convex with
    ``join_convex``); and the seams and jumps between own and foreign colours."""
    h, w = shape
    cos_max = np.cos(np.deg2rad(config.max_normal_deg))
    rows, cols = np.divmod(nodes, w)
    src: list[np.ndarray] = []
    dst: list[np.ndarray] = []
    ridge: list[np.ndarray] = []
    c_src: list[np.ndarray] = []
    c_dst: list[np.ndarray] = []
    c_valley: list[np.ndarray] = []
    c_ridge: list[np.ndarray] = []
    j_src: list[np.ndarray] = []
    j_dst: list[np.ndarray] = []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r2, c2 = rows + dr, cols + dc
        ok = (r2 >= 0) & (r2 < h) & (c2 >= 0) & (c2 < w)
        a = nodes[ok]
        b = r2[ok] * w + c2[ok]
        ok2 = node_id[b] >= 0
        a, b = a[ok2], b[ok2]
        dp = pts[a] - pts[b]
        near = np.linalg.norm(dp, axis=1) < config.max_jump_m
        cos = np.einsum("ij,ij->i", normals[a], normals[b])
        known = np.isfinite(cos)
        smooth = known & (np.nan_to_num(cos, nan=0.0) >= cos_max)
        convex, concave = creases(normals[a], normals[b], dp, config)
        convex &= known & ~smooth
        concave &= known & ~smooth
        same = own[a] & own[b]
        if config.cut_concave:
            same &= ~concave
        across = smooth | convex if config.join_convex else smooth
        join = near & (same | across)
        seam = near & (own[a] != own[b])
        c_src.append(node_id[a[seam]])
        c_dst.append(node_id[b[seam]])
        c_valley.append(concave[seam])
        c_ridge.append(convex[seam])
        jump = ~near & (own[a] != own[b])
        j_src.append(node_id[a[jump]])
        j_dst.append(node_id[b[jump]])
        src.append(node_id[a[join]])
        dst.append(node_id[b[join]])
        ridge.append(convex[join])
    return _PixelPairs(
        (np.concatenate(src), np.concatenate(dst)),
        np.concatenate(ridge),
        (np.concatenate(c_src), np.concatenate(c_dst), np.concatenate(c_valley)),
        np.concatenate(c_ridge),
        (np.concatenate(j_src), np.concatenate(j_dst)),
    )


def connected_extension(
    seed_index: np.ndarray,
    core_index: np.ndarray,
    core_chroma: np.ndarray,
    after: OrganisedCloud,
    pool_mask: np.ndarray,
    config: VerifyConfig,
    normals: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Grow verified pixels through continuous surface of the object; cut what is not joined.

    Neighbouring pixels (8-neighbourhood) of ``seeds ∪ pool`` are joined when their points lie
    closer than ``config.max_jump_m`` and, where either pixel's colour is foreign to the
    core's colours, their normals agree within ``config.max_normal_deg``. Only the connected
    parts holding a core pixel are kept, at most ``extend_steps × extend_step_m`` away from
    the seeds' own part.

    Args:
        seed_index: (S,) flat after pixels of the verified points.
        core_index: (C,) flat after pixels of verified points descending from the first core.
        core_chroma: (K, 3) normalised-RGB colours of the object's core.
        after: the cloud after the push.
        pool_mask: (H*W,) bool, pixels that may become candidates.
        config: thresholds.
        normals: (H*W, 3) :func:`pixel_normals` of ``after`` when already computed.

    Returns:
        ``(kept_seeds, candidates)``: (S',) the seeds kept, (C',) int64 new candidate pixels.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    h, w = after.image_shape
    seeds = np.unique(seed_index)
    nodes_mask = pool_mask.copy()
    nodes_mask[seeds] = True
    nodes_mask &= after.valid
    if not nodes_mask.any() or len(seeds) == 0:
        return seeds, np.zeros(0, dtype=np.int64)
    node_id = np.full(h * w, -1, dtype=np.int64)
    nodes = np.flatnonzero(nodes_mask)
    node_id[nodes] = np.arange(len(nodes))
    pts = after.points_world
    chroma = after.chroma
    if len(core_chroma):
        d, _ = cKDTree(core_chroma).query(chroma[nodes], distance_upper_bound=1.0)
        own = np.zeros(h * w, dtype=bool)
        own[nodes] = d < config.core_colour_distance
    else:
        own = np.ones(h * w, dtype=bool)
    if normals is None:
        normals = pixel_normals(after)
    pairs = _pixel_pairs(nodes, node_id, own, normals, pts, (h, w), config)
    i, j = pairs.join
    if config.min_foreign_enclosure > 0 and len(core_chroma):
        drop = unenclosed_foreign(
            nodes,
            i,
            j,
            pairs.ridge,
            own,
            (h, w),
            config.min_foreign_enclosure,
            pairs.seam,
            config.max_seam_valley,
            pairs.seam_ridge if config.ridge_majority else None,
            pairs.jump,
            config.max_seam_jump,
            config.min_points,
        )
        ok = ~(drop[i] | drop[j])
        i, j = i[ok], j[ok]
    graph = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(len(nodes), len(nodes)))
    _, comp = connected_components(graph, directed=False)
    core = np.intersect1d(core_index, nodes)
    held, count = np.unique(comp[node_id[core if len(core) else seeds]], return_counts=True)
    # a part holding only a few stray core points (a neighbour the hypothesis reached into)
    # is not the object
    keep_comp = held[count >= config.min_part_share * count.max()]
    kept = np.isin(comp, keep_comp)
    # no farther than the 3-D growth would reach from the kept seeds
    kept_seeds = seeds[kept[node_id[seeds]]]
    reach = config.extend_steps * config.extend_step_m
    cand = nodes[kept & ~np.isin(nodes, seeds)]
    if len(cand) and len(kept_seeds):
        dist, _ = cKDTree(pts[kept_seeds]).query(pts[cand], distance_upper_bound=reach)
        cand = cand[np.isfinite(dist)]
    return kept_seeds, cand.astype(np.int64)
