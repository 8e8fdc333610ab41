"""Learning an object from its segmentation (paper §IV-D): after each push the model is learned
from the push's mask, keeping the earlier model's points the new mask missed."""

from __future__ import annotations

import logging
from dataclasses import replace

import cv2
import numpy as np
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_limits  # type: ignore[import-untyped, unused-ignore]

from bus.errors import InputError
from perception.push.cloud import OrganisedCloud, fit_support_plane
from perception.push.colour_icp import ColourTree, IcpConfig, transform
from perception.push.descriptor.check import (
    camera_depth,
    check_match,
    depth_cuts,
    same_colour,
    usable_pixels,
    visibility,
)
from perception.push.descriptor.config import DescriptorConfig
from perception.push.descriptor.rfch import (
    LearnedView,
    ObjectModel,
    histogram,
    quantise,
    receptive_fields,
)
from perception.push.types import PushAnalysis

log = logging.getLogger(__name__)


def learn(
    cloud: OrganisedCloud,
    mask: np.ndarray,
    config: DescriptorConfig | None = None,
    seed: int = 0,
    plane: np.ndarray | None = None,
) -> ObjectModel:
    """Learn an object from its segmentation.

    Args:
        cloud: the frame's cloud.
        mask: (H, W) or (H*W,) bool segmentation of the object.
        config: parameters.
        seed: k-means seed.
        plane: (4,) the supporting plane (fitted when not given and needed:
            ``box_learned_extent``, ``box_hidden_to_table``).

    Raises:
        InputError: the mask holds too few valid pixels.
    """
    cfg = config or DescriptorConfig()
    h, w = cloud.image_shape
    m = np.asarray(mask, dtype=bool).reshape(h, w)
    m &= cloud.valid.reshape(h, w)
    n = int(m.sum())
    if n < 4 * cfg.n_clusters:
        raise InputError(
            f"cannot learn an object from {n} valid pixels (need {4 * cfg.n_clusters})"
        )
    feat = receptive_fields(cloud.rgb.reshape(h, w, 3), cfg.derivative_weight)
    samples = feat[m]
    rng = np.random.default_rng(seed)
    if len(samples) > 4000:
        samples = samples[rng.choice(len(samples), 4000, replace=False)]
    with threadpool_limits(limits=1):
        km = KMeans(n_clusters=cfg.n_clusters, n_init=2, random_state=seed).fit(samples)
    centres = np.asarray(km.cluster_centers_, dtype=np.float64)
    radius = float(np.mean(np.linalg.norm(samples - centres[km.labels_], axis=1))) + 1e-6
    lab = quantise(feat, centres, cfg.outlier_factor * 3.0 * radius)
    hist = histogram(lab, m, cfg.n_clusters, cfg.offsets_px)
    rows, cols = np.nonzero(m)
    win = (int(rows.max() - rows.min() + 1), int(cols.max() - cols.min() + 1))
    idx = np.flatnonzero(m.reshape(-1))
    pts = cloud.points_world[idx].copy()
    if plane is None and (cfg.box_learned_extent > 0.0 or cfg.box_hidden_to_table):
        plane = fit_support_plane(cloud)
    model = ObjectModel(
        centres,
        radius,
        hist,
        win,
        pts,
        cloud.chroma[idx].copy(),
        view=LearnedView.of(cloud, plane, pts.mean(axis=0)),
    )
    model.outside_learned = learned_outside(model, cloud, cfg, plane)
    return model


def learned_outside(
    model: ObjectModel,
    cloud: OrganisedCloud,
    config: DescriptorConfig | None = None,
    plane: np.ndarray | None = None,
) -> float:
    """The box test's ``outside`` of a model in the frame it was learned from, where it
    lies as learned (:func:`check_match` at the identity): the share of the surface of its
    colours joined to it that its box leaves out. 0 with ``box_learned_extent`` off.

    Args:
        model: the learned object.
        cloud: the frame it was learned from.
        config: parameters.
        plane: (4,) the supporting plane (fitted when not given).
    """
    cfg = config or DescriptorConfig()
    if cfg.box_learned_extent <= 0.0 or len(model.points_world) < 10:
        return 0.0
    usable = usable_pixels(cloud, fit_support_plane(cloud) if plane is None else plane, cfg)
    idx = np.flatnonzero(usable)
    if len(idx) < 10:
        return 0.0
    icp = IcpConfig()
    tree = ColourTree(cloud.points_world[idx], cloud.chroma[idx], icp.colour_weight_m)
    chk = check_match(model.points_world, model.chroma, np.eye(4), cloud, tree, usable, cfg, icp)
    return chk.outside


def learn_after_push(
    model: ObjectModel | None,
    cloud: OrganisedCloud,
    analysis: PushAnalysis,
    config: DescriptorConfig | None = None,
) -> ObjectModel | None:
    """The model of a pushed object after one more push.

    Learned from the push's segmentation when the push verified the object moving (or when
    there is no model yet); otherwise the model learned after an earlier push stays: a push
    that lost the object has no segmentation, and one that moved nothing the tracker verified
    segments the object's old place projected into the new frame (off the object when it did
    move a little). With ``merge_views`` the new model also keeps the earlier one's points
    that the push's motion (the tracked object's) carries onto the object where the new
    segmentation missed it (:func:`_merge_views`): a push's mask sometimes loses a quarter
    of an object the previous one held whole.

    Args:
        model: the model learned so far (None: none yet).
        cloud: the frame after the push.
        analysis: the tracker's analysis of the push.
        config: parameters.
    """
    cfg = config or DescriptorConfig()
    mask = analysis.segment_mask
    if mask is None or not mask.any() or (model is not None and not analysis.objects):
        return model
    needs_plane = cfg.box_learned_extent > 0.0 or cfg.box_hidden_to_table
    plane = fit_support_plane(cloud) if needs_plane else None
    try:
        new = learn(cloud, mask, cfg, plane=plane)
    except InputError as exc:
        log.info("no descriptor from this push: %s", exc)
        return model
    if model is None or not cfg.merge_views:
        return new
    tid = analysis.objects[0].id
    T = next((o.T_motion for o in analysis.outcomes if o.accepted and o.hypothesis_id == tid), None)
    if T is None:
        return new
    merged = _merge_views(new, model, T, cloud, mask, cfg)
    if merged is not new:  # its box grew
        merged.outside_learned = learned_outside(merged, cloud, cfg, plane)
    return merged


def _merge_views(
    new: ObjectModel,
    old: ObjectModel,
    T: np.ndarray,
    cloud: OrganisedCloud,
    mask: np.ndarray,
    cfg: DescriptorConfig,
) -> ObjectModel:
    """``new`` with the points of ``old`` that, moved by the push's motion ``T``, this frame
    sees on a surface of their colour off the new mask, joined to it in the image: the part
    of the object the new segmentation missed (see :class:`DescriptorConfig`, ``merge_*``).

    Nothing is added when more than ``merge_max_conflict`` of the moved earlier points are
    contradicted by the frame (in front of the surface it saw, or seen on another colour):
    the earlier mask then held a part of a neighbour that did not move with the object.
    """
    moved = transform(T, old.points_world)
    idx, seen, violation = visibility(moved, cloud, cfg.depth_tolerance_m)
    in_mask = np.asarray(mask, dtype=bool).reshape(-1)[idx]
    of_colour = same_colour(cloud, idx, old.chroma, cfg.colour_tolerance)
    if np.mean(violation | (seen & ~of_colour)) > cfg.merge_max_conflict:
        return new  # the earlier mask held something that did not move with the object
    keep = seen & of_colour & ~in_mask
    if keep.any():
        # only where it continues the new segmentation in the image (no depth jump between)
        h, w = cloud.image_shape
        m = np.asarray(mask, dtype=bool).reshape(-1).copy()
        m[idx[keep]] = True
        cut = depth_cuts(camera_depth(cloud), cfg.depth_jump_m)
        joinable = (m.reshape(h, w) & ~cut).astype(np.uint8)
        _n, lab = cv2.connectedComponents(joinable, connectivity=8)
        flat = lab.reshape(-1)
        joined = np.unique(flat[np.asarray(mask, dtype=bool).reshape(-1)])
        keep &= np.isin(flat[idx], joined[joined > 0])
    n_new = len(new.points_world)
    if not cfg.merge_min_share * n_new <= keep.sum() <= cfg.merge_max_share * n_new:
        return new
    return replace(
        new,
        points_world=np.vstack([new.points_world, moved[keep]]),
        chroma=np.vstack([new.chroma, old.chroma[keep]]),
    )
