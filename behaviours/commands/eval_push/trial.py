"""One trial of one object (:func:`run_trial`): the pushes, each scored against the ground truth
(Fig. 6) with its relocalisation judged, and Table I for the model learned from them."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from behaviours.commands.eval_push.episode import Episode, hidden_pixels, start_on_object
from behaviours.commands.eval_push.frames import (
    dump_overlay,
    ratio_fp,
    relocalisation_ok,
    save_frame,
)
from behaviours.commands.eval_push.options import EvalPushConfig
from behaviours.commands.eval_push.results import Collected, ObjectTrial, PushRow
from behaviours.commands.eval_push.table_one import learned_view, recognition_trials, tilt_deg
from bus.messages import RgbdFrame
from manipulation.retry import PushMemory
from perception.push.cloud import organise
from perception.push.colour_icp import initial_poses, relocalise_open3d
from perception.push.descriptor import ObjectModel
from perception.push.session import PushSession, tracked_outcome
from perception.push.types import PushAnalysis

log = logging.getLogger(__name__)

#: Table I's conditions a trial without a model misses (the object was in view)
MISSED_WITHOUT_MODEL = ("similar_view", "different_view", "occluded", "after_push_3")


@dataclass
class _Pushed:
    """What the pushes of a trial leave for Table I."""

    model: ObjectModel | None
    after3: RgbdFrame | None
    last: RgbdFrame
    T_start: np.ndarray
    T_learned: np.ndarray


def run_trial(
    ep: Episode, scene: Any, i_obj: int, options: EvalPushConfig, rows: Collected
) -> None:
    """Push object ``i_obj`` of ``scene`` ``options.pushes`` times, score each push and Table I
    into ``rows`` (a trial whose object is too hidden to push is listed as skipped)."""
    label = i_obj + 1
    frame = ep.reset(scene)
    tracking = ep.setup.tracking
    shown = hidden_pixels(frame.labels, label, tracking.tracker.hypotheses.min_points)
    if shown is not None:
        # not even the smallest hypothesis fits on what the camera sees of it: it cannot be
        # pushed on purpose
        rows.skipped.append(f"{scene.name}/{label}: not visible ({shown} pixels)")
        return
    session = start_on_object(frame, label, tracking)
    ep.memory = PushMemory()
    if session.target is None:
        rows.no_hypothesis += 1
        none = [PushRow(k + 1, 0.0, 0.0, "no hypothesis") for k in range(options.pushes)]
        rows.objects.append(ObjectTrial(scene.name, label, none))
        return
    stem = f"{len(rows.objects):03d}_{scene.name}_obj{label}"
    trial = ObjectTrial(scene.name, label, [], name=scene.objects[i_obj].urdf)
    pushed = _pushes(ep, session, frame, label, options, rows, trial, stem)
    rows.objects.append(trial)
    if pushed.model is not None:
        _table_one(ep, scene, i_obj, options, rows, trial, pushed, stem)
    elif not options.no_recognition and not trial.out_of_reach:
        for key in MISSED_WITHOUT_MODEL:
            rows.recognition[key].append(False)


def _pushes(
    ep: Episode,
    session: PushSession,
    frame: RgbdFrame,
    label: int,
    options: EvalPushConfig,
    rows: Collected,
    trial: ObjectTrial,
    stem: str,
) -> _Pushed:
    """The trial's pushes, each scored into ``trial.per_push``."""
    chosen = session.target
    assert chosen is not None
    before = frame
    if options.dump is not None:
        save_frame(options.dump / f"{stem}_push0.npz", frame, chosen.id, ep.twin.object_pose(label))
    # the object's settled pose and its pose when its model was learned
    T_start = T_learned = ep.twin.object_pose(label)
    learned_at = -1  # the push (0-based) whose frame the model was last learned from
    model: ObjectModel | None = None
    after3: RgbdFrame | None = None
    for k in range(options.pushes):
        pts = session.target_points
        assert pts is not None
        T_obj_before = ep.twin.object_pose(label)
        status = ep.push(pts, before, k)
        after = ep.capture()
        T_obj_after = ep.twin.object_pose(label)
        step = session.after_push(after, ep.push_vector, pushed=status.startswith("pushed"))
        a = step.analysis
        row = _score(ep, a, after.labels, label, k, status, T_obj_before, T_obj_after)
        if a.changed:
            rows.analysis_s.append(a.seconds)
        T_true = T_obj_after @ np.linalg.inv(T_obj_before)
        _relocalisation(session, a, before, after, label, T_true, options, rows, trial, row)
        trial.per_push.append(row)
        if options.dump is not None:
            dump_overlay(options.dump / f"{stem}_push{k + 1}.png", after, step.analysis, label)
            save_frame(
                options.dump / f"{stem}_push{k + 1}.npz",
                after,
                chosen.id,
                T_obj_after,
                push_vector=ep.push_vector,
            )
        if step.learned:  # the session learned the model after this push
            T_learned = T_obj_after
            learned_at = k
        model = session.model
        if k == 2 and learned_at != k:
            # (a model learned from this very frame is not tested on it)
            after3 = after
        before = after
        log.info(
            "%s obj %d push %d: %s ratio %.2f fp %.2f (%s)",
            trial.scene,
            label,
            k + 1,
            status,
            row.segmentation_ratio,
            row.false_positive_rate,
            step.analysis.message,
        )
    return _Pushed(model, after3, before, T_start, T_learned)


def _score(
    ep: Episode,
    a: PushAnalysis,
    labels: np.ndarray | None,
    label: int,
    k: int,
    status: str,
    T_obj_before: np.ndarray,
    T_obj_after: np.ndarray,
) -> PushRow:
    """Push ``k``'s row: the analysis' segmentation against the ground-truth ``labels`` after
    the push, and the object's true motion (its poses before and after, (4, 4) world)."""
    assert labels is not None
    mask = a.segment_mask if a.segment_mask is not None else np.zeros(1, bool)
    ratio, fp = ratio_fp(mask, labels, label)
    cos_tilt = float(np.clip(T_obj_after[:3, 2] @ T_obj_before[:3, 2], -1.0, 1.0))
    return PushRow(
        k + 1,
        ratio,
        fp,
        status,
        out_of_reach=ep.out_of_reach,
        changed=a.changed,
        seconds=a.seconds,
        object_moved_m=float(np.linalg.norm(T_obj_after[:3, 3] - T_obj_before[:3, 3])),
        tilt_deg=float(np.degrees(np.arccos(cos_tilt))),
    )


def _relocalisation(
    session: PushSession,
    a: PushAnalysis,
    before: RgbdFrame,
    after: RgbdFrame,
    label: int,
    T_true: np.ndarray,
    options: EvalPushConfig,
    rows: Collected,
    trial: ObjectTrial,
    row: PushRow,
) -> None:
    """Judge whether the tracked hypothesis was relocalised onto the object, whose true motion
    was ``T_true`` (4, 4), into ``row`` and ``rows``; and Open3D's coloured ICP from the same
    starts on the first judged push of the trial (every one with ``options.open3d_all``)."""
    o = tracked_outcome(a)
    if o is None or o.before is None:
        return
    assert after.labels is not None and before.labels is not None
    cloud_a = organise(after)
    on_obj = cloud_a.points_world[(after.labels.reshape(-1) == label) & cloud_a.valid]
    ok = relocalisation_ok(o.T_motion, o.before, before.labels, on_obj, label, T_true=T_true)
    if ok is None:
        return
    rows.reloc.append(ok)
    row.relocalised = ok
    ctx = session.tracker.last_context
    first = all(r.relocalised_o3d is None for r in trial.per_push)
    if options.no_open3d or ctx is None or not (options.open3d_all or first):
        return
    hyp = o.before
    starts = [
        ("old_pose", np.eye(4)),
        *initial_poses(
            hyp.points_world, hyp.chroma, ctx.regions, ctx.up, session.tracker.config.icp
        ),
    ]
    valid = ctx.after.valid
    T_o3d, _fit, secs = relocalise_open3d(
        hyp.points_world, hyp.rgb, ctx.after.points_world[valid], ctx.after.rgb[valid], starts
    )
    ok3 = relocalisation_ok(T_o3d, hyp, before.labels, on_obj, label, T_true=T_true)
    rows.reloc_o3d.append(bool(ok3))
    row.relocalised_o3d = bool(ok3)
    rows.reloc_o3d_pair.append(ok)
    rows.reloc_o3d_s.append(secs)
    rows.reloc_ours_s.append(o.seconds)


def _table_one(
    ep: Episode,
    scene: Any,
    i_obj: int,
    options: EvalPushConfig,
    rows: Collected,
    trial: ObjectTrial,
    pushed: _Pushed,
    stem: str,
) -> None:
    """Table I for the model the trial's pushes learned, into ``trial`` and ``rows``."""
    assert pushed.model is not None
    label = i_obj + 1
    spec = scene.objects[i_obj]
    cam_xy = pushed.last.T_world_cam[:2, 3]
    T_start, T_learned = pushed.T_start, pushed.T_learned
    place, yaw, tilt = learned_view(spec.position, spec.yaw_deg, T_start, T_learned, cam_xy)
    rec, hidden, cleared = recognition_trials(
        ep,
        scene,
        i_obj,
        pushed.model,
        pushed.after3,
        None if options.dump is None else options.dump / stem,
        yaw,
        tilt,
        place,
    )
    for key, val in rec.items():
        rows.recognition[key].append(val)
    trial.recognition = rec
    for key, n in hidden.items():
        rows.skipped.append(f"{scene.name}/{label} {key}: not visible ({n} pixels)")
    if cleared:
        trial.occluders_left_out = cleared
    trial.learned_tilt_deg = tilt_deg(T_learned, T_start[:3, 2])
