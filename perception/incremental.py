"""Re-segmentation after a push that re-runs the segmentation only where the frame changed.

A push moves one object and perhaps its neighbours; the rest of the table is the same picture
as before. :func:`segment_changed` compares the new frame with the frame of the previous
segmentation (same camera pose), keeps every previous segment none of whose pixels changed
(nor lie within ``margin_px`` of a change), and segments only the remaining points — the
changed region and the segments that meet it — with :func:`perception.segment.segment_cloud`.
So a re-segmentation costs what the push touched, not what the table holds. A frame from
another pose or size, or one that changed over most of its objects, is segmented whole.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from bus.messages import RgbdFrame
from perception.cloud import frame_to_cloud
from perception.segment import SegmentConfig, make_segmentation, relabel, segment_cloud
from perception.types import SceneCloud, Segmentation


@dataclass(frozen=True)
class IncrementalConfig:
    """When a pixel counts as changed, and how far a change reaches.

    Attributes:
        enabled: re-segment only what changed (False: every frame whole).
        depth_m: a depth difference over this is a change, metres (a few times a depth
            camera's noise at a table's distance; the twin's renders repeat exactly).
        colour: a difference over this in any RGB channel (0–255) is a change.
        margin_px: a segment this close to a changed pixel (pixels of the frame) is
            re-segmented too: its points may belong with what moved.
        max_changed_share: when the segments met hold more than this share of the previous
            segmentation's points, the frame is segmented whole (nothing to save).
        pose_atol: camera poses closer than this (elementwise, metres and rotation-matrix
            entries) are the same view.
    """

    enabled: bool = True
    depth_m: float = 0.005
    colour: int = 30
    margin_px: int = 8
    max_changed_share: float = 0.8
    pose_atol: float = 1e-4


@dataclass
class Incremental:
    """A re-segmentation and what it kept.

    Attributes:
        seg: the segmentation of the new frame.
        kept: previous segment ids carried unchanged.
        resegmented: previous segment ids that met the change (segmented again).
        whole: the frame was segmented whole (another view, or too much changed).
    """

    seg: Segmentation
    kept: list[int]
    resegmented: list[int]
    whole: bool


def changed_pixels(before: RgbdFrame, after: RgbdFrame, cfg: IncrementalConfig) -> np.ndarray:
    """(H, W) bool, the pixels whose depth, validity or colour differ between two frames of
    one view, grown by ``cfg.margin_px``."""
    da = np.nan_to_num(np.asarray(after.depth, np.float64), nan=0.0)
    db = np.nan_to_num(np.asarray(before.depth, np.float64), nan=0.0)
    valid_a, valid_b = da > 0, db > 0
    changed = (valid_a != valid_b) | (valid_a & valid_b & (np.abs(da - db) > cfg.depth_m))
    dc = np.abs(after.rgb.astype(np.int16) - before.rgb.astype(np.int16)).max(axis=2)
    changed |= dc > cfg.colour
    if cfg.margin_px > 0 and changed.any():
        k = 2 * cfg.margin_px + 1
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
        changed = cv2.dilate(changed.astype(np.uint8), kernel).astype(bool)
    return np.asarray(changed, dtype=bool)


def subset(cloud: SceneCloud, keep: np.ndarray) -> SceneCloud:
    """The cloud's points where ``keep`` (N,) bool holds (the pixel map follows)."""
    idx = np.flatnonzero(keep)
    members, owner = None, None
    if cloud.pixel_members is not None and cloud.pixel_owner is not None:
        new_of = np.full(len(cloud), -1, dtype=np.int64)
        new_of[idx] = np.arange(len(idx))
        sel = new_of[cloud.pixel_owner] >= 0
        members = cloud.pixel_members[sel]
        owner = new_of[cloud.pixel_owner[sel]]
    return SceneCloud(
        points_world=cloud.points_world[idx],
        colors=cloud.colors[idx],
        pixel_index=cloud.pixel_index[idx],
        image_shape=cloud.image_shape,
        plane=cloud.plane,
        gt_labels=None if cloud.gt_labels is None else cloud.gt_labels[idx],
        T_world_cam=cloud.T_world_cam,
        pixel_members=members,
        pixel_owner=owner,
        background_colors=cloud.background_colors,
    )


def same_view(a: RgbdFrame, b: RgbdFrame, atol: float) -> bool:
    """Whether two frames are of one size and seen from one camera pose."""
    return a.shape == b.shape and bool(np.allclose(a.T_world_cam, b.T_world_cam, atol=atol))


def segment_changed(
    frame: RgbdFrame,
    previous: RgbdFrame,
    previous_seg: Segmentation,
    cfg: SegmentConfig | None = None,
    inc: IncrementalConfig | None = None,
) -> Incremental:
    """Segment ``frame``, keeping the segments of ``previous_seg`` (a segmentation of
    ``previous``) where nothing changed between the two frames.

    Args:
        frame: the new frame.
        previous: the frame ``previous_seg`` segmented.
        previous_seg: its segmentation (as :func:`~perception.segment.segment_frame` made it).
        cfg: segmentation parameters (those ``previous_seg`` was made with).
        inc: what counts as changed.

    Returns:
        The new segmentation (ids 1…n left to right, as a whole segmentation's) and which
        previous segments it kept.

    Raises:
        bus.errors.InputError: the frame has no valid depth.
    """
    cfg = cfg or SegmentConfig()
    inc = inc or IncrementalConfig()
    cloud = frame_to_cloud(frame, cfg.cloud)
    prev_ids = [s.id for s in previous_seg.segments]
    if not inc.enabled or not same_view(frame, previous, inc.pose_atol) or not prev_ids:
        return Incremental(segment_cloud(cloud, cfg, rgb=frame.rgb), [], prev_ids, True)
    changed = changed_pixels(previous, frame, inc).reshape(-1)
    prev_img = previous_seg.label_image().reshape(-1).astype(np.int64)
    met = {int(i) for i in np.unique(prev_img[changed]) if i > 0}
    kept = [i for i in prev_ids if i not in met]
    prev_labels = np.asarray(previous_seg.labels)
    n_met = int(np.count_nonzero(np.isin(prev_labels, list(met))))
    n_obj = max(int(np.count_nonzero(prev_labels > 0)), 1)
    if not kept or n_met > inc.max_changed_share * n_obj:
        return Incremental(segment_cloud(cloud, cfg, rgb=frame.rgb), [], prev_ids, True)
    # a point of the new cloud keeps its previous segment where its pixel did not change
    pix = cloud.pixel_index
    carried = np.where(changed[pix], 0, prev_img[pix])
    carried[~np.isin(carried, kept)] = 0
    rest = subset(cloud, carried == 0)
    rest_labels = segment_cloud(rest, cfg, rgb=frame.rgb).labels.astype(np.int64)
    labels = carried.copy()
    offset = max(prev_ids) + 1
    labels[carried == 0] = np.where(rest_labels > 0, rest_labels + offset, 0)
    out = relabel(cloud, labels, cfg.min_segment_points)
    return Incremental(make_segmentation(cloud, out), kept, sorted(met), False)
