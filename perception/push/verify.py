"""Accepting, verifying and extending a relocalised hypothesis (paper §IV-B).

The thresholds (:class:`VerifyConfig`), per-point verification, the motion-consistency test
of candidates and the growth through 3-D balls; the growth through continuous surface is
:mod:`perception.push.surface`.
"""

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
