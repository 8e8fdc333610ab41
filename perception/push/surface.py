"""Growing a verified object through continuous surface in the image (``continuous_extension``).

Neighbouring pixels of the frame after a push are joined where they lie on one surface of the
object — no depth jump, and across a colour foreign to the object's core only where the surface
is smooth or bends convexly — and foreign-coloured parts that only touch the object at a seam
(a valley, an occluding edge, a short outline) are cut; only the parts holding the object's
verified core are kept (:func:`connected_extension`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from perception.push.cloud import OrganisedCloud
from perception.push.verify import VerifyConfig

__all__ = ["connected_extension", "creases", "pixel_normals", "unenclosed_foreign"]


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
    foreign = ~own[nodes]
    drop = np.zeros(len(nodes), dtype=bool)
    if not foreign.any():
        return drop
    comp, n_comp = _foreign_parts(len(nodes), i, j, foreign)
    # parts reaching the own colours across a convex crease
    mixed = foreign[i] != foreign[j]
    convex_part = np.zeros(n_comp, dtype=bool)
    convex_part[comp[np.where(foreign[i], i, j)[mixed & ridge]]] = True
    # the part each seam pair's foreign pixel belongs to, and whether the pair is in a valley
    fs, valley = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    if seam is not None:
        si, sj, valley = seam
        fs = comp[np.where(foreign[si], si, sj)]
    if seam is not None and seam_ridge is not None:
        ridges = np.bincount(fs[seam_ridge], minlength=n_comp)
        convex_part &= ridges >= np.bincount(fs[valley], minlength=n_comp)
    share = _enclosure(nodes, comp, foreign, n_comp, image_shape)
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


def _foreign_parts(
    n: int, i: np.ndarray, j: np.ndarray, foreign: np.ndarray
) -> tuple[np.ndarray, int]:
    """The connected parts of the foreign-coloured nodes over the joined pairs ``i``, ``j``:
    (N,) int part per node (−1 for own-coloured nodes) and how many parts."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    ff = foreign[i] & foreign[j]
    g = coo_matrix((np.ones(int(ff.sum()), dtype=np.int8), (i[ff], j[ff])), shape=(n, n))
    _, comp = connected_components(g, directed=False)
    comp = np.where(foreign, comp, -1)
    return comp, int(comp.max()) + 1


def _enclosure(
    nodes: np.ndarray,
    comp: np.ndarray,
    foreign: np.ndarray,
    n_comp: int,
    image_shape: tuple[int, int],
) -> np.ndarray:
    """(n_comp,) the share of each foreign part's outline (8-neighbour pairs from one of its
    pixels to a pixel outside it) that lies on own-coloured nodes."""
    h, w = image_shape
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
    return np.asarray(enclosed / np.maximum(outline, 1.0))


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
    own = _own_colours(after, nodes, core_chroma, config)
    if normals is None:
        normals = pixel_normals(after)
    i, j = _joined_pairs(nodes, node_id, own, normals, after, core_chroma, config)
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
        pts = after.points_world
        dist, _ = cKDTree(pts[kept_seeds]).query(pts[cand], distance_upper_bound=reach)
        cand = cand[np.isfinite(dist)]
    return kept_seeds, cand.astype(np.int64)


def _own_colours(
    after: OrganisedCloud, nodes: np.ndarray, core_chroma: np.ndarray, config: VerifyConfig
) -> np.ndarray:
    """(H*W,) bool, the node pixels whose colour is one of the core's (all, without a core)."""
    h, w = after.image_shape
    if not len(core_chroma):
        return np.ones(h * w, dtype=bool)
    d, _ = cKDTree(core_chroma).query(after.chroma[nodes], distance_upper_bound=1.0)
    own = np.zeros(h * w, dtype=bool)
    own[nodes] = d < config.core_colour_distance
    return own


def _joined_pairs(
    nodes: np.ndarray,
    node_id: np.ndarray,
    own: np.ndarray,
    normals: np.ndarray,
    after: OrganisedCloud,
    core_chroma: np.ndarray,
    config: VerifyConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """The joined node pairs of :func:`_pixel_pairs`, without those touching a foreign part
    that :func:`unenclosed_foreign` drops (with ``min_foreign_enclosure`` and a core)."""
    shape = after.image_shape
    pairs = _pixel_pairs(nodes, node_id, own, normals, after.points_world, shape, config)
    i, j = pairs.join
    if config.min_foreign_enclosure > 0 and len(core_chroma):
        drop = unenclosed_foreign(
            nodes,
            i,
            j,
            pairs.ridge,
            own,
            shape,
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
    return i, j
