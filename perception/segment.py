"""Segmentation of a frame into object hypotheses: cloud → attention seeds → MRF → segments.

1. :func:`perception.cloud.frame_to_cloud`: the above-table cloud.
2. :func:`perception.attention.fixate`: fixations (one per 3-D connected component, plus
   gated DoG-saliency fixations with inhibition of return), projected into the cloud: the
   seeds.
3. Initial labelling: every point of a component takes the nearest of that component's
   seeds; noise points start as background.
4. :func:`perception.mrf.run_mrf`: GrabCut-style refit of one colour GMM per seed (plus the
   table-coloured background) + α-expansion (optionally on grid cells of the cloud,
   ``MrfConfig.node_size_m``), until the labels settle.
5. :func:`perception.merge.merge_neighbours`: neighbours joined by a convex or flat seam without
   a clear colour change become one segment (the MRF splits objects where their print
   changes colour).
6. Clean-up: labels smaller than ``min_segment_points`` go to the background, segments are
   renumbered 1…n from left to right (table frame), attributes computed.

The result does not depend on the order of the cloud's points: the cloud is put into a
canonical order (by pixel, then position) before anything else and the labels are mapped back.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from bus.messages import RgbdFrame
from perception.attention import AttentionConfig, connected_parts, fixate, rgb_to_lab
from perception.attributes import compute_attributes
from perception.cloud import CloudConfig, frame_to_cloud
from perception.comoving import Comoving, MotionEvidence, MotionMatch, chromaticity, comoving
from perception.convexity import NearPairs, point_normals
from perception.merge import MergeConfig, merge_neighbours
from perception.mrf import MrfConfig, grid_nodes, run_mrf
from perception.threads import one_thread
from perception.types import SceneCloud, Segmentation

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SegmentConfig:
    """Parameters of the whole segmentation.

    Attributes:
        cloud: cloud extraction.
        attention: saliency and fixations.
        mrf: the MRF.
        merge: merging of over-segmented objects after the MRF.
        min_segment_points: smaller segments are background.
        use_background: whether the MRF has a background label.
    """

    cloud: CloudConfig = field(default_factory=CloudConfig)
    attention: AttentionConfig = field(default_factory=AttentionConfig)
    mrf: MrfConfig = field(default_factory=MrfConfig)
    merge: MergeConfig = field(default_factory=MergeConfig)
    min_segment_points: int = 25
    use_background: bool = True


def canonical_order(cloud: SceneCloud) -> np.ndarray:
    """(N,) int64 permutation sorting the points by pixel, then x, y, z."""
    p = cloud.points_world
    return np.lexsort((p[:, 2], p[:, 1], p[:, 0], cloud.pixel_index)).astype(np.int64)


def permute(cloud: SceneCloud, order: np.ndarray) -> SceneCloud:
    """The same cloud with its points in ``order`` (the pixel map follows)."""
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    owner = None if cloud.pixel_owner is None else inv[cloud.pixel_owner]
    return SceneCloud(
        points_world=cloud.points_world[order],
        colors=cloud.colors[order],
        pixel_index=cloud.pixel_index[order],
        image_shape=cloud.image_shape,
        plane=cloud.plane,
        gt_labels=None if cloud.gt_labels is None else cloud.gt_labels[order],
        T_world_cam=cloud.T_world_cam,
        pixel_members=cloud.pixel_members,
        pixel_owner=owner,
        background_colors=cloud.background_colors,
    )


def render_image(cloud: SceneCloud) -> np.ndarray:
    """(H, W, 3) uint8 image of the cloud's colours on its grid (black elsewhere)."""
    h, w = cloud.image_shape
    img = np.zeros((h * w, 3), dtype=np.uint8)
    col = np.clip(cloud.colors * 255.0 + 0.5, 0, 255).astype(np.uint8)
    if cloud.pixel_members is not None and cloud.pixel_owner is not None:
        img[cloud.pixel_members] = col[cloud.pixel_owner]
    else:
        img[cloud.pixel_index] = col
    return img.reshape(h, w, 3)


def relabel(cloud: SceneCloud, labels: np.ndarray, min_points: int) -> np.ndarray:
    """Drop small labels and renumber 1…n by table-frame x of the centroid (left to right).

    Args:
        cloud: the cloud.
        labels: (N,) int labels, 0 = background, any positive ids.
        min_points: labels with fewer points become 0.

    Returns:
        (N,) int32 labels 0…n, contiguous.
    """
    out = np.zeros(len(labels), dtype=np.int32)
    ids = [int(i) for i in np.unique(labels) if i > 0]
    ids = [i for i in ids if np.count_nonzero(labels == i) >= min_points]
    if not ids:
        return out
    R = cloud.table_axes()
    x = [float((cloud.points_world[labels == i] @ R[0]).mean()) for i in ids]
    for new, k in enumerate(np.argsort(x, kind="stable"), start=1):
        out[labels == ids[int(k)]] = new
    return out


def make_segmentation(cloud: SceneCloud, labels: np.ndarray) -> Segmentation:
    """A :class:`Segmentation` of ``cloud`` with contiguous ``labels`` (attributes computed)."""
    lab32 = np.asarray(labels, dtype=np.int32)
    return Segmentation(
        cloud=cloud,
        labels=lab32,
        segments=compute_attributes(cloud, lab32),
        view_dir_world=cloud.view_dir_world(),
    )


def initial_labels(cloud: SceneCloud, seeds: np.ndarray, components: np.ndarray) -> np.ndarray:
    """(N,) int64 start labelling: 0 = background, 1…S = the seeds.

    A point of a component with seeds takes the nearest of them; components without a seed
    and noise (component −1) start as background.
    """
    n = len(cloud)
    labels = np.zeros(n, dtype=np.int64)
    if len(seeds) == 0:
        return labels
    pts = cloud.points_world
    seed_comp = components[seeds]
    for c in np.unique(seed_comp):
        if c < 0:
            continue
        members = np.flatnonzero(components == c)
        which = np.flatnonzero(seed_comp == c)
        if len(which) == 1:
            labels[members] = which[0] + 1
            continue
        _, k = cKDTree(pts[seeds[which]]).query(pts[members])
        labels[members] = which[np.asarray(k)] + 1
    return labels


def segment_cloud(
    cloud: SceneCloud, cfg: SegmentConfig | None = None, rgb: np.ndarray | None = None
) -> Segmentation:
    """Segment an above-table cloud.

    Args:
        cloud: the cloud (world frame, see :mod:`perception.types`).
        cfg: parameters.
        rgb: (H, W, 3) uint8 image the saliency is computed on; when omitted, the cloud's
            colours drawn on its grid.

    Returns:
        The segmentation (zero segments for an empty cloud).
    """
    # one BLAS/OpenMP thread: the arrays are small, and on a shared 2-core machine the
    # threads' spinning costs more CPU than they save
    with one_thread():
        return _segment_cloud(cloud, cfg or SegmentConfig(), rgb)


def _segment_cloud(cloud: SceneCloud, cfg: SegmentConfig, rgb: np.ndarray | None) -> Segmentation:
    n = len(cloud)
    if n == 0:
        return make_segmentation(cloud, np.zeros(0, np.int32))
    order = canonical_order(cloud)
    work = permute(cloud, order)
    image = rgb if rgb is not None else render_image(work)
    att = dataclasses.replace(cfg.attention, point_area_m2=cfg.cloud.voxel_size_m**2)
    # one normal estimate over the whole cloud for the seeds' and the merge's convexity
    radius = cfg.attention.convexity.normal_radius_m
    normals = None
    shared = cfg.merge.convexity.normal_radius_m == radius
    if cfg.attention.use_convexity and cfg.merge.enabled and shared:
        normals = point_normals(work.points_world, work.camera_world, radius)
        # kept on the cloud in its own order: the ranker's crease features reuse them
        kept = np.empty_like(normals)
        kept[order] = normals
        cloud.normals_cache[float(radius)] = (cloud.points_world, kept)
    # the point pairs within the components' radius, searched once: the components and both
    # patch graphs (seeds' and merge's) use them when their radius is the same
    near = NearPairs.of(work.points_world, cfg.attention.cluster_radius_m)
    fx = fixate(work, image, att, normals, near)
    seeds = fx.seeds
    if len(seeds) == 0:
        labels_w = np.zeros(n, dtype=np.int32)
    else:
        lab = rgb_to_lab(work.colors)
        init = initial_labels(work, seeds, fx.components)
        bg_lab = None
        if work.background_colors is not None and len(work.background_colors):
            bg_lab = rgb_to_lab(work.background_colors)
        labels_w = run_mrf(
            work.points_world,
            lab,
            init,
            len(seeds) + 1,
            cfg.mrf,
            bg_lab=bg_lab,
            height_m=work.height_above_plane(),
            use_background=cfg.use_background,
            nodes=(
                grid_nodes(work.points_world, fx.components, cfg.mrf.node_size_m)
                if cfg.mrf.node_size_m > 0
                else None
            ),
        )
        if cfg.merge.enabled:
            merge = dataclasses.replace(
                cfg.merge,
                convexity=dataclasses.replace(
                    cfg.merge.convexity, point_area_m2=cfg.cloud.voxel_size_m**2
                ),
            )
            labels_w = merge_neighbours(
                work.points_world, lab, labels_w, work.camera_world, merge, normals, near
            ).astype(np.int32)
    labels_w = relabel(work, labels_w, cfg.min_segment_points)
    labels = np.empty(n, dtype=np.int32)
    labels[order] = labels_w
    return make_segmentation(cloud, labels)


def segment_frame(frame: RgbdFrame, cfg: SegmentConfig | None = None) -> Segmentation:
    """Segment an RGB-D frame.

    Args:
        frame: the frame (colour may be all zero).
        cfg: parameters.

    Returns:
        The segmentation; ``label_image()`` gives the (H, W) uint16 labels on the frame's grid.

    Raises:
        bus.errors.InputError: the frame has no valid depth.
    """
    cfg = cfg or SegmentConfig()
    cloud = frame_to_cloud(frame, cfg.cloud)
    return segment_cloud(cloud, cfg, rgb=frame.rgb)


def impose_known(
    seg: Segmentation,
    known: list[np.ndarray],
    min_points: int,
    absorb_below: float = 0.25,
    absorb_delta_e: float = 20.0,
    touch_m: float = 0.015,
    motions: Sequence[MotionEvidence | None] | None = None,
) -> Segmentation:
    """The segmentation with each known object (a pixel mask of the frame) as one segment of
    its own, the rest of every segment it overlapped kept as it was.

    Objects verified by pushing are authoritative: a fresh segmentation that merged one with a
    neighbour gives the neighbour back as what is left of the merged segment. A known mask of
    separate 3-D parts (gaps over ``touch_m``) keeps only its largest part; each other part is
    a segment of its own. What is left of a segment the object overlapped (a remnant) joins
    the object when it moved rigidly with it under its last push (``motions``, see
    :mod:`perception.comoving`), whatever its colour, and stays another object when it stood
    still while the object moved. When the motion tells neither, a remnant that has the
    object's colour and either was mostly the object (under ``absorb_below`` of it) or touches
    it is the object's own unverified part (verification keeps only points a push confirmed)
    and joins it; one of another colour is another object.

    Args:
        seg: a segmentation of a frame.
        known: (H, W) bool masks on that frame's grid, one per known object, in priority order
            (a pixel in two masks goes to the first).
        min_points: segments with fewer points become background afterwards.
        absorb_below: the share of a segment under which its remnant joins the object.
        absorb_delta_e: the largest CIE76 colour difference (Lab) between the mean colours of
            a remnant and the object for it to join; 20 is clearly different colours.
        touch_m: a remnant with a point this close to the object's points touches it, metres
            (a few point spacings of the cloud).
        motions: per known object, its last accepted motion and the scene before it (None,
            or a shorter list: unknown).

    Returns:
        A new segmentation of the same cloud.
    """
    if not known:
        return seg
    labels = np.asarray(seg.labels, dtype=np.int64)
    own = known_owners(seg.cloud, known)
    base = int(labels.max(initial=0)) + 1
    out = labels.copy()
    detached = _place_known(seg.cloud, own, out, base, len(known), touch_m)
    evidence = list(motions or [])
    for sid in np.unique(labels[own > 0]):
        if sid <= 0:
            continue
        whole = labels == sid
        rest = whole & (own == 0) & ~detached
        if not rest.any():
            continue
        objs, counts = np.unique(own[whole & (own > 0)], return_counts=True)
        k = int(objs[int(np.argmax(counts))])
        ev = evidence[k - 1] if k - 1 < len(evidence) else None
        joins = _remnant_joins(
            seg.cloud, rest, own == k, whole, ev, absorb_below, absorb_delta_e, touch_m
        )
        if joins:
            out[rest] = base + k - 1
    return make_segmentation(seg.cloud, relabel(seg.cloud, out, min_points))


def join_moved(
    seg: Segmentation,
    known: list[np.ndarray],
    motions: Sequence[MotionEvidence | None],
    min_points: int,
) -> tuple[Segmentation, list[int]]:
    """The segmentation with every segment that holds no known object's pixel and moved
    rigidly with a known object under its last push (:func:`perception.comoving.comoving`,
    the object's segment's own points marking where it was) joined to that object's segment;
    and the indices into ``known`` of the objects that so took a segment.

    One object seen as two pieces (a mug partly behind a box) moves as one; so does a
    neighbour pushed along with it, which is why a join by one push's motion is a hypothesis
    for the caller to confirm, not proof.

    Args:
        seg: a segmentation in which each known object is a segment of its own
            (:func:`impose_known`).
        known: (H, W) bool masks of the known objects on that frame's grid, in order.
        motions: per known object, its last accepted motion and the scene before it (None,
            or a shorter list: none).
        min_points: as for :func:`impose_known`.
    """
    labels = np.asarray(seg.labels, dtype=np.int64)
    if not known or not any(m is not None for m in motions):
        return seg, []
    own = known_owners(seg.cloud, known)
    pts, chroma = seg.cloud.points_world, chromaticity(seg.cloud.colors)
    objects: list[tuple[int, int, MotionMatch]] = []  # (known index, its segment, the match)
    for k, ev in enumerate(list(motions)[: len(known)]):
        held = labels[(own == k + 1) & (labels > 0)]
        if ev is None or not len(held):
            continue
        sid = int(np.bincount(held).argmax())
        objects.append((k, sid, MotionMatch(ev, pts[labels == sid])))
    taken = {sid for _, sid, _ in objects} | set(np.unique(labels[own > 0]).tolist())
    out = labels.copy()
    joined: list[int] = []
    for sid in np.unique(labels):
        if sid <= 0 or int(sid) in taken:
            continue
        part = labels == sid
        for k, target, match in objects:
            if comoving(pts[part], chroma[part], match) is Comoving.MOVED:
                log.debug("segment %d moved with known object %d: joins it", sid, k)
                out[part] = target
                if k not in joined:
                    joined.append(k)
                break
    if not joined:
        return seg, []
    return make_segmentation(seg.cloud, relabel(seg.cloud, out, min_points)), joined


def known_owners(cloud: SceneCloud, known: list[np.ndarray]) -> np.ndarray:
    """(N,) int64 per point: 0 = no known object, k+1 = ``known[k]`` (the first mask wins)."""
    own = np.zeros(len(cloud), dtype=np.int64)
    for k, mask in enumerate(known):
        flat = np.asarray(mask, dtype=bool).ravel()
        if flat.size <= int(cloud.pixel_index.max(initial=0)):
            raise ValueError(f"known mask {k} has {flat.size} pixels, fewer than the frame's")
        hit = flat[cloud.pixel_index] & (own == 0)
        own[hit] = k + 1
    return own


def _place_known(
    cloud: SceneCloud, own: np.ndarray, out: np.ndarray, base: int, n_known: int, touch_m: float
) -> np.ndarray:
    """Label each known object ``base + k`` in ``out``; of a known object of separate 3-D parts
    (several that moved together) the largest keeps the label and the others become segments
    of their own (``own`` cleared there). Returns (N,) bool, the points so detached."""
    detached = np.zeros(len(out), dtype=bool)
    extra = base + n_known
    for k in range(n_known):
        members = np.flatnonzero(own == k + 1)
        if not len(members):
            continue
        out[members] = base + k
        parts = connected_parts(cloud.points_world[members], touch_m)
        sizes = np.bincount(parts)
        for j in np.argsort(-sizes)[1:]:
            piece = members[parts == j]
            own[piece] = 0
            detached[piece] = True
            out[piece] = extra
            extra += 1
    return detached


def _remnant_joins(
    cloud: SceneCloud,
    rest: np.ndarray,
    obj: np.ndarray,
    whole: np.ndarray,
    ev: MotionEvidence | None,
    absorb_below: float,
    absorb_delta_e: float,
    touch_m: float,
) -> bool:
    """Whether the remnant ``rest`` (N,) bool of the segment ``whole`` joins the known object
    ``obj``: by what moved with it, else by colour and contact (see :func:`impose_known`)."""
    pts = cloud.points_world
    said = comoving(pts[rest], chromaticity(cloud.colors[rest]), ev, object_after=pts[obj])
    if said is not Comoving.UNKNOWN:
        log.debug("remnant of %d points %s", int(np.count_nonzero(rest)), said.value)
        return said is Comoving.MOVED
    lab_rest = rgb_to_lab(cloud.colors[rest]).mean(axis=0)
    lab_obj = rgb_to_lab(cloud.colors[obj]).mean(axis=0)
    if float(np.linalg.norm(lab_rest - lab_obj)) > absorb_delta_e:
        return False  # another colour: another object
    small = np.count_nonzero(rest) < absorb_below * np.count_nonzero(whole)
    return bool(small or _touches(pts[rest], pts[obj], touch_m))


def _touches(a: np.ndarray, b: np.ndarray, within_m: float) -> bool:
    """Whether some point of ``a`` (N, 3) lies within ``within_m`` metres of one of ``b``."""
    if not len(a) or not len(b):
        return False
    d, _ = cKDTree(b).query(a, k=1, distance_upper_bound=within_m)
    return bool(np.isfinite(d).any())
