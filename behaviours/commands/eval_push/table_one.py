"""Table I: recognition of a learned object back at its place before the pushes, in the
similar view (as learned), the different view (turned 90 degrees), the occluded view (a block
in front of it), the scene without it (false positives) and the frame after the third push."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from behaviours.commands.eval_push.episode import OPPOSITE_CAMERA, Episode, hidden_pixels
from behaviours.commands.eval_push.frames import save_frame
from bus.errors import InputError
from bus.messages import RgbdFrame
from perception.push.cloud import OrganisedCloud, fit_support_plane, organise
from perception.push.colour_icp import transform
from perception.push.descriptor import DescriptorConfig, ObjectModel, recognise, visibility

#: A model learned with its object tilted more than this (degrees) from how it stood, or
#: from upright when it lay from the start, is shown lying so in Table I's scenes.
LYING_DEG = 20.0
#: An object that settled farther than this (metres) from its scene place when the scene was
#: dropped (it fell over and rolled) is put back in Table I where it settled.
SETTLE_MOVE_M = 0.02
#: Table I's views of the object as it was learned, and turned 90°: in these, an object of the
#: scene hiding at least :data:`OCCLUDER_SHARE` of what the camera sees of the object alone is
#: left out (partly occluded is the ``occluded`` view's condition).
UNOCCLUDED_VIEWS = ("similar_view", "different_view")
OCCLUDER_SHARE = 0.05


def recognised(
    model: ObjectModel,
    frame: RgbdFrame,
    labels: set[int] | None,
    config: DescriptorConfig | None = None,
    detail: dict[str, Any] | None = None,
) -> bool:
    """Recognition in a frame; with labels (the object and its identical copies, which
    recognition cannot tell apart) it must land on one of them: more than half of the
    learned points that the found motion puts on the surface the camera saw (within the
    depth tolerance) on its pixels. The points it puts behind that surface are not scored:
    where the object is partly hidden they land on whatever hides it. ``detail`` (when
    given) receives the ``recognition`` and the label most scored points landed on
    (``landed``: -1 for none or no majority; None when not found or not scored)."""
    cfg = config or DescriptorConfig()
    cloud = organise(frame)
    rec = recognise(model, cloud, fit_support_plane(cloud), cfg)
    if detail is not None:
        detail.update(recognition=rec, landed=None)
    if not rec.found:
        return False
    if labels is None or frame.labels is None:
        return True
    landed = landed_on(model, rec.T, cloud, frame.labels, cfg.depth_tolerance_m)
    if detail is not None:
        detail["landed"] = landed
    return landed in labels


def landed_on(
    model: ObjectModel,
    T: np.ndarray,
    cloud: OrganisedCloud,
    labels: np.ndarray,
    depth_tolerance_m: float,
) -> int:
    """The ground-truth label (0: the table) under most of the learned points that the
    motion ``T`` puts on the surface the camera saw, within ``depth_tolerance_m`` (-1: no
    such point, or no label under more than half of them). Points it puts behind that surface
    are left out: where the object is partly hidden they land on whatever hides it."""
    moved = transform(T, model.points_world)
    idx, seen, _ = visibility(moved, cloud, depth_tolerance_m)
    on = labels.reshape(-1)[idx[seen]]
    if not len(on):
        return -1
    vals, counts = np.unique(on, return_counts=True)
    return int(vals[np.argmax(counts)]) if counts.max() > 0.5 * len(on) else -1


def pin_colours(twin: Any, scene: Any) -> Any:
    """The scene with every object's colour as the twin shows it now.

    The twin colours untextured models by their index in the scene, so removing an object
    would recolour the ones after it (one of them often taking the learned object's
    colour); a pinned scene keeps every object looking the same.
    """
    pinned = []
    with twin.locked() as c:
        for spec, body in zip(scene.objects, twin.objects, strict=True):
            rgba = spec.rgba
            if rgba is None:
                rgba = tuple(float(v) for v in c.getVisualShapeData(body)[0][7])
            pinned.append(dataclasses.replace(spec, rgba=rgba))
    return dataclasses.replace(scene, objects=tuple(pinned))


def same_look(a: Any, b: Any) -> bool:
    """Identical model and colour: recognition cannot tell them apart."""
    return bool(a.urdf == b.urdf and a.rgba == b.rgba and abs(a.scale - b.scale) < 0.05)


def _bearing_shift(spec_xy: Any, learned_xy: Any, camera_xy: Any) -> float:
    """How much farther round (rad) the camera sees the scene place than the learned one."""
    cam = np.asarray(camera_xy, dtype=np.float64)[:2]

    def bearing(xy: Any) -> float:
        d = np.asarray(xy, dtype=np.float64)[:2] - cam
        return float(np.arctan2(d[1], d[0]))

    return bearing(spec_xy) - bearing(learned_xy)


def learned_view_yaw_deg(
    spec_yaw_deg: float,
    spec_xy: tuple[float, float],
    T_start: np.ndarray,
    T_learned: np.ndarray,
    camera_xy: np.ndarray,
) -> float:
    """The yaw (degrees) that shows an object put back at its scene place ``spec_xy`` to the
    camera as it was seen when its model was learned.

    That is its scene yaw, plus the pushes' turn about the vertical (from its settled pose
    ``T_start`` to ``T_learned``, both (4, 4) world), plus the change of the camera's bearing
    (from ``camera_xy``) between the place where it was learned and its scene place: what the
    camera sees of an upright object depends on its yaw less that bearing.
    """
    R = T_learned[:3, :3] @ T_start[:3, :3].T
    turn = np.arctan2(R[1, 0], R[0, 0])
    shift = _bearing_shift(spec_xy, T_learned[:2, 3], camera_xy)
    change = np.angle(np.exp(1j * (turn + shift)))  # within ±180°
    return float(spec_yaw_deg + np.degrees(change))


def learned_view_tilt_xyzw(
    yaw_deg: float, spec_xy: tuple[float, float], T_learned: np.ndarray, camera_xy: np.ndarray
) -> tuple[float, float, float, float]:
    """The scene tilt (:class:`sim.scene.ObjectSpec` ``tilt_xyzw``) that, turned by
    ``yaw_deg``, lays an object at its scene place ``spec_xy`` as it lay when learned (its
    orientation in ``T_learned``, turned by the change of the camera's bearing): for a model
    learned after a push toppled it."""
    from scipy.spatial.transform import Rotation

    shift = _bearing_shift(spec_xy, T_learned[:2, 3], camera_xy)
    R = Rotation.from_euler("z", np.radians(yaw_deg)).inv() * (
        Rotation.from_euler("z", shift) * Rotation.from_matrix(T_learned[:3, :3])
    )
    x, y, z, w = (float(v) for v in R.as_quat())
    return (x, y, z, w)


def tilt_deg(R: np.ndarray, up: np.ndarray) -> float:
    """Degrees between the z axis of ``R`` ((3, 3) or (4, 4)) and the unit vector ``up``."""
    return float(np.degrees(np.arccos(np.clip(R[:3, 2] @ up, -1.0, 1.0))))


def learned_view(
    spec_xy: tuple[float, float],
    spec_yaw_deg: float,
    T_start: np.ndarray,
    T_learned: np.ndarray,
    camera_xy: np.ndarray,
) -> tuple[tuple[float, float], float, tuple[float, float, float, float] | None]:
    """Where and how Table I puts an object back so that the camera sees it as when its model
    was learned: ``(place_xy, yaw_deg, tilt_xyzw)`` for :func:`table_one_scenes`.

    The place is the scene's ``spec_xy``, unless the object settled more than
    :data:`SETTLE_MOVE_M` from it when the scene was dropped (``T_start``, (4, 4) world): then
    where it settled: an object that fell over when dropped can roll far, and put back
    upright at its scene place it may stand hidden behind a neighbour. A model learned with
    the object more than :data:`LYING_DEG` off how it stood at the start, or off upright when
    it lay from the start and still does, is laid as it was learned
    (:func:`learned_view_tilt_xyzw`); otherwise it stands as modelled, turned by
    :func:`learned_view_yaw_deg` (a few degrees of lean against a neighbour would drop it
    onto it)."""
    xy = spec_xy
    if float(np.hypot(T_start[0, 3] - spec_xy[0], T_start[1, 3] - spec_xy[1])) > SETTLE_MOVE_M:
        xy = (float(T_start[0, 3]), float(T_start[1, 3]))
    yaw = learned_view_yaw_deg(spec_yaw_deg, xy, T_start, T_learned, camera_xy)
    z = np.array([0.0, 0.0, 1.0])
    toppled = tilt_deg(T_learned, T_start[:3, 2]) > LYING_DEG
    lay = tilt_deg(T_start, z) > LYING_DEG and tilt_deg(T_learned, z) > LYING_DEG
    if not (toppled or lay):
        return xy, yaw, None
    return xy, yaw, learned_view_tilt_xyzw(yaw, xy, T_learned, camera_xy)


def table_one_scenes(
    scene: Any,
    i_obj: int,
    yaw_deg: float | None = None,
    tilt_xyzw: tuple[float, float, float, float] | None = None,
    place_xy: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """Table I's test scenes of object ``i_obj`` of a pinned scene, the object at
    ``place_xy`` (default: its scene place) turned to ``yaw_deg`` (default: its scene yaw;
    see :func:`learned_view`) and lying as ``tilt_xyzw`` says (default: upright):
    ``similar_view`` (so), ``different_view`` (turned 90° more), ``occluded`` (so, with a
    cube between it and the camera) and ``false_positive`` (without it and without identical
    copies; absent when nothing is left)."""
    from sim.scene import ObjectSpec

    objs = list(scene.objects)
    yaw = objs[i_obj].yaw_deg if yaw_deg is None else yaw_deg
    xy = objs[i_obj].position if place_xy is None else place_xy

    def with_yaw(y: float, *extra: Any) -> Any:
        # (a scene's yaw lies in [-360, 360]: the learned yaw plus the quarter turn may not)
        wrapped = (float(y) + 180.0) % 360.0 - 180.0
        me = dataclasses.replace(objs[i_obj], position=xy, yaw_deg=wrapped, tilt_xyzw=tilt_xyzw)
        return dataclasses.replace(scene, objects=(*objs[:i_obj], me, *objs[i_obj + 1 :], *extra))

    out = {"similar_view": with_yaw(yaw), "different_view": with_yaw(yaw + 90.0)}
    cam = np.array(OPPOSITE_CAMERA[0][:2])
    pos = np.array(xy)
    toward = (cam - pos) / np.linalg.norm(cam - pos)
    occ_xy = pos + 0.085 * toward
    occluder = ObjectSpec(
        "pybullet_data:cube_small.urdf",
        (float(occ_xy[0]), float(occ_xy[1])),
        0.0,
        1.1,
        (0.6, 0.6, 0.6, 1.0),
        1.0,
    )
    out["occluded"] = with_yaw(yaw, occluder)
    without = tuple(o for o in objs if not same_look(o, objs[i_obj]))
    if without:
        out["false_positive"] = dataclasses.replace(scene, objects=without)
    return out


def recognition_trials(
    ep: Episode,
    scene: Any,
    i_obj: int,
    model: ObjectModel,
    after3: RgbdFrame | None,
    dump: Path | None = None,
    yaw_deg: float | None = None,
    tilt_xyzw: tuple[float, float, float, float] | None = None,
    place_xy: tuple[float, float] | None = None,
) -> tuple[dict[str, bool], dict[str, int], dict[str, list[str]]]:
    """Table I for one learned object: the test scenes of :func:`table_one_scenes` (the
    object at ``place_xy``, turned to ``yaw_deg`` and lying as ``tilt_xyzw``, as it was seen
    when learned; see :func:`learned_view`) and
    the frame after the third push (``after_push_3``). In the views of
    :data:`UNOCCLUDED_VIEWS` the scene's objects that hide part of it (:func:`occluders`,
    against a frame of it alone) are left out, and returned apart (their URDFs per view).
    A match on an identical copy counts
    (the false-positive scene leaves the copies out). A condition in whose frame the object
    shows fewer pixels than the smallest hypothesis (:func:`hidden_pixels`) is no test and
    is returned apart, with that pixel count. With ``dump`` (a path stem) each test
    frame is saved as ``<stem>_<condition>.npz`` with the labels that count (``copies``), so
    that ``bench/bench_push_offline.py --recognition`` can replay Table I."""
    pinned = pin_colours(ep.twin, scene)
    me = pinned.objects[i_obj]
    copies = {j + 1 for j, o in enumerate(pinned.objects) if same_look(o, me)}
    out: dict[str, bool] = {}
    hidden: dict[str, int] = {}
    cleared: dict[str, list[str]] = {}

    def frames() -> Iterator[tuple[str, RgbdFrame, int, set[int] | None, np.ndarray]]:
        # (condition, frame, the object's label in it, the labels that count — None in the
        # scene without it: anything found there counts —, its pose)
        if after3 is not None:
            yield "after_push_3", after3, i_obj + 1, copies, ep.twin.object_pose(i_obj + 1)
        for cond, test in table_one_scenes(pinned, i_obj, yaw_deg, tilt_xyzw, place_xy).items():
            frame = ep.reset(test)
            label = i_obj + 1
            if cond == "false_positive":
                yield cond, frame, label, None, np.eye(4)
                continue
            counted: set[int] = copies
            pose = ep.twin.object_pose(label)
            if cond in UNOCCLUDED_VIEWS and len(test.objects) > 1 and frame.labels is not None:
                alone = ep.reset(dataclasses.replace(test, objects=(test.objects[i_obj],)))
                assert alone.labels is not None
                drop = occluders(alone.labels == 1, frame.labels, label)
                if drop:
                    cleared[cond] = [test.objects[j - 1].urdf for j in drop]
                    test, label, counted = without_objects(test, i_obj, drop, copies)
                    frame = ep.reset(test)
                    pose = ep.twin.object_pose(label)
            yield cond, frame, label, counted, pose

    for cond, frame, label, counted, pose in frames():
        if dump is not None:
            save_frame(
                dump.parent / f"{dump.name}_{cond}.npz",
                frame,
                -1,
                pose,
                copies=sorted(counted or ()),
                label=label,
            )
        least = ep.setup.tracking.tracker.hypotheses.min_points
        shown = None if counted is None else hidden_pixels(frame.labels, label, least)
        if shown is not None:
            hidden[cond] = shown
            continue
        out[cond] = recognised(model, frame, counted, ep.setup.tracking.descriptor)
    return out, hidden, cleared


def occluders(
    alone: np.ndarray, labels: np.ndarray, label: int, min_share: float = OCCLUDER_SHARE
) -> list[int]:
    """The labels of the other objects that hide at least ``min_share`` of an object in a
    frame with ground truth ``labels``: of the pixels where the camera sees it when it is the
    only object (``alone``, a mask of ``labels``' shape), those that show another object's
    label instead of its own ``label``. Sorted; the table (0) is none."""
    seen = np.asarray(alone, dtype=bool).reshape(-1)
    n = int(seen.sum())
    if n == 0:
        return []
    vals, counts = np.unique(np.asarray(labels).reshape(-1)[seen], return_counts=True)
    hide = (vals > 0) & (vals != label) & (counts >= min_share * n)
    return [int(v) for v in vals[hide]]


def without_objects(
    scene: Any, i_obj: int, drop: list[int], copies: set[int]
) -> tuple[Any, int, set[int]]:
    """The scene without its objects of labels ``drop`` (an object's label is its index + 1),
    with the label object ``i_obj`` has in it and the labels its ``copies`` (labels in
    ``scene``) have in it, those dropped left out."""
    if i_obj + 1 in drop:
        raise InputError(f"eval push: object {i_obj + 1} cannot be left out of its own view")
    keep = [j for j in range(len(scene.objects)) if j + 1 not in drop]
    new = {j + 1: k + 1 for k, j in enumerate(keep)}
    objs = tuple(scene.objects[j] for j in keep)
    return (
        dataclasses.replace(scene, objects=objs),
        new[i_obj + 1],
        {new[c] for c in copies if c in new},
    )
