"""``interseg eval-push`` (``interseg eval push``): segmentation by pushing, measured in the twin.

For each object of each scene (and each trial) the twin is reset, the head captures a frame,
and a push tracking session (:class:`~perception.push.session.PushSession`, the one the
perception service keeps per pushed object for the tree) generates hypotheses; the hypothesis
lying most on the object is pushed through the manipulation service's retry policy
(:func:`~manipulation.retry.push_with_retries`; later pushes push the tracked hypothesis), with
the workspace, push distance, tracking and retry settings of the application's configuration
(``--config``, as ``interseg explore`` uses them). After each push the session analyses the new
frame; the segmentation ratio (share of the object covered) and the
false-positive rate (share of the segmentation not on it) are measured against the twin's
ground-truth labels — the paper's Fig. 6. The relocalisation of the tracked hypothesis is
checked against the object's ground-truth motion, and Open3D's coloured ICP is run from the
same starts for comparison. After the second push a descriptor is learned from the
segmentation (from the first push's when the second did not verify the object moving, see
:func:`~perception.push.descriptor.learn_after_push`) and the object is looked for — Table I —
back at its place in the scene before the pushes: seen as when it was learned (similar view:
turned as the pushes turned it, and as much again as the camera's bearing changed between the
two places), turned 90° from that (different view), seen so with a block in front of it
(partly occluded), and in the scene without it (false positives). The paper's similar view is
the object "seen from approximately the same point of view as during learning", and being
"partly occluded by other objects" is its own condition: the scene's other objects that would
hide part of the object in the similar or the different view are left out of that view's
scene (:func:`occluders`; the rest stay, to confuse), and the occluded view has its block. The frame
after the third push, which earlier evaluations used instead, is scored too
(``after_push_3``): a push may turn the object 30–60° or hide it behind another.

The ground truth only chooses which object each trial is about and scores the results; the
perception pipeline never sees it. An object the camera sees fewer pixels of than the
smallest hypothesis has (``HypothesisConfig.min_points``; e.g. seed 354's objects behind
a tall wood block at the start) cannot be the target of a push: its trials are skipped and
listed (``details.skipped``), like those of an object out of sight altogether; an object
shown larger than that but without a hypothesis mostly on it counts with ratio 0. A Table I
frame in which the object shows as little is no test of recognition either (seeds 450 and
451: the occluder in front of a small cube hid it whole) and is listed there too.

The twin runs in lockstep by default: simulated time passes only while the arm moves and in
the settling waits, so a run gives the same figures on a quiet or a loaded machine.
``--free-running`` lets physics run in real time between moves instead, as the robot's world
does; objects still sliding then settle for as long as the analysis happened to take.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy.spatial import cKDTree

from behaviours.commands._common import output_dir, output_file
from behaviours.config import AppConfig, load_config
from bus.errors import ConfigError, InputError
from bus.messages import RgbdFrame
from manipulation.executor import ExecReport, ExecStatus, execute_plan
from manipulation.kinematics import ArmModel
from manipulation.planner import CameraModel, PushConfig, PushPlan, Workspace, obstacle_map
from manipulation.retry import PushMemory, RetryConfig, push_with_retries, standing_target
from perception.push.cloud import OrganisedCloud, fit_support_plane, organise
from perception.push.colour_icp import initial_poses, relocalise_open3d, transform
from perception.push.descriptor import (
    DescriptorConfig,
    ObjectModel,
    recognise,
    visibility,
)
from perception.push.session import PushSession, PushTrackingConfig, subsample, tracked_outcome
from perception.push.tracker import TrackerConfig
from perception.push.types import Hypothesis, PushAnalysis

log = logging.getLogger(__name__)

#: Head camera opposite the arm: the scenes' default camera sits behind the Panda, whose
#: links fill most of its view.
OPPOSITE_CAMERA = ((1.15, 0.0, 1.2), (0.55, 0.0, 0.62))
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


def register(sub: Any) -> None:
    """Add the ``eval-push`` command."""
    p: argparse.ArgumentParser = sub.add_parser(
        "eval-push",
        help="measure segmentation by pushing in the twin (paper Fig. 6 and Table I)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument("--scenes", type=Path, help="folder of scene YAML files (or one file)")
    src.add_argument("--random", type=int, metavar="N", help="N random scenes")
    p.add_argument("--seed", type=int, default=0, help="seed of the random scenes")
    p.add_argument("--objects", type=int, default=4, help="objects per random scene")
    p.add_argument("--pushes", type=int, default=3, help="pushes per object")
    p.add_argument("--trials", type=int, default=2, help="trials per object")
    p.add_argument("--max-objects", type=int, default=0, help="stop after this many objects")
    p.add_argument("--models", type=Path, help="folder of URDF models (YCB layout)")
    p.add_argument(
        "--config",
        type=Path,
        help="YAML file of behaviours.config.AppConfig: its push workspace and distance, "
        "tracking and retry policy (the ones interseg explore uses)",
    )
    p.add_argument("--json", type=Path, help="write the results as JSON here")
    p.add_argument("--plot", type=Path, help="Fig. 6 as a PNG (default: next to --json)")
    p.add_argument("--scene-camera", action="store_true", help="use the scenes' own camera")
    p.add_argument("--full-res", action="store_true", help="do not halve the images")
    p.add_argument("--no-recognition", action="store_true", help="skip Table I")
    p.add_argument("--no-open3d", action="store_true", help="skip the coloured-ICP comparison")
    p.add_argument(
        "--open3d-all",
        action="store_true",
        help="compare with Open3D on every push (default: the first relocalised push of a trial)",
    )
    p.add_argument(
        "--fixed-height",
        action="store_true",
        help="push at 5–8 cm above the table whatever the object's height (as before the "
        "planner's default lowered the push for low objects, which the hand passed over)",
    )
    p.add_argument("--dump", type=Path, help="write overlay images of every push here")
    p.add_argument(
        "--free-running",
        action="store_true",
        help="let the twin's physics run in real time between moves, as on the robot (default: "
        "lockstep, simulated time passes only during moves and settling, so a run replays "
        "exactly whatever the machine's load)",
    )
    p.set_defaults(func=run)


# --------------------------------------------------------------------------- helpers


def halve(frame: RgbdFrame) -> RgbdFrame:
    """Every second pixel in x and y (as the paper does), intrinsics adjusted."""
    return subsample(frame, 2)


def ratio_fp(segment: np.ndarray, labels: np.ndarray, label: int) -> tuple[float, float]:
    """Segmentation ratio and false-positive rate of a mask for one ground-truth label."""
    seg = segment.reshape(-1).astype(bool)
    gt = labels.reshape(-1) == label
    ratio = float((seg & gt).sum() / max(1, int(gt.sum())))
    fp = float((seg & ~gt).sum() / seg.sum()) if seg.any() else 0.0
    return ratio, fp


def relocalisation_ok(
    T_est: np.ndarray,
    hyp: Hypothesis,
    labels_before: np.ndarray,
    after_points_on_object: np.ndarray,
    label: int,
    tol_m: float = 0.01,
    T_true: np.ndarray | None = None,
) -> bool | None:
    """Did the estimated motion put the hypothesis' object points onto the object?

    A symmetric object turned about its axis of symmetry fits as well (the paper accepts
    that), so success is judged by where the points land, not by the pose: at least 80 % of
    the hypothesis' points that lay on the object must land within ``tol_m`` of the object's
    points after the push. With the object's true motion ``T_true`` only the points it puts
    onto the object's visible points are judged (a side the push turned away or hid behind
    another object has nothing to land on). ``None`` when the hypothesis held no point of the
    object (still in view).
    """
    on = labels_before.reshape(-1)[hyp.pixel_index] == label
    if on.sum() < 10 or len(after_points_on_object) < 10:
        return None
    pts = hyp.points_world[on]
    tree = cKDTree(after_points_on_object)
    if T_true is not None:
        d_true, _ = tree.query(transform(T_true, pts), distance_upper_bound=tol_m)
        pts = pts[np.isfinite(d_true)]
        if len(pts) < 10:
            return None
    d, _ = tree.query(transform(T_est, pts), distance_upper_bound=tol_m)
    return bool(np.mean(np.isfinite(d)) >= 0.8)


def plot_fig6(per_push: list[dict[str, float]], path: Path) -> None:
    """Draw the segmentation ratio (red) and false-positive rate (green, dashed) per push."""
    w, h, m = 640, 420, 60
    img = np.full((h, w, 3), 255, np.uint8)
    n = max(1, len(per_push))

    def xy(i: int, v: float) -> tuple[int, int]:
        x = m + int((w - 2 * m) * (i / max(1, n - 1) if n > 1 else 0.5))
        return x, h - m - int((h - 2 * m) * v)

    cv2.line(img, (m, h - m), (w - m, h - m), (0, 0, 0), 1)
    cv2.line(img, (m, m), (m, h - m), (0, 0, 0), 1)
    for t in range(0, 11, 2):
        _, y = xy(0, t / 10)
        cv2.line(img, (m - 4, y), (w - m, y), (225, 225, 225), 1)
        cv2.putText(img, f"{t / 10:.1f}", (10, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0))
    for i, row in enumerate(per_push):
        x, _ = xy(i, 0)
        cv2.putText(
            img, str(row["push"]), (x - 4, h - m + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0)
        )
    pts_r = [xy(i, r["segmentation_ratio"]) for i, r in enumerate(per_push)]
    pts_f = [xy(i, r["false_positive_rate"]) for i, r in enumerate(per_push)]
    for a, b in itertools.pairwise(pts_r):
        cv2.line(img, a, b, (0, 0, 220), 2, cv2.LINE_AA)
    for a, b in itertools.pairwise(pts_f):
        for s in range(0, 10, 2):  # dashed
            p0 = (a[0] + (b[0] - a[0]) * s // 10, a[1] + (b[1] - a[1]) * s // 10)
            p1 = (a[0] + (b[0] - a[0]) * (s + 1) // 10, a[1] + (b[1] - a[1]) * (s + 1) // 10)
            cv2.line(img, p0, p1, (0, 160, 0), 2, cv2.LINE_AA)
    for p in pts_r:
        cv2.circle(img, p, 4, (0, 0, 220), -1)
    for p in pts_f:
        cv2.circle(img, p, 4, (0, 160, 0), -1)
    cv2.putText(
        img, "segmentation ratio", (w - 230, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 220)
    )
    cv2.putText(
        img, "false positive rate", (w - 230, 50), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 160, 0)
    )
    cv2.putText(img, "push", (w // 2 - 15, h - 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0))
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img)


# --------------------------------------------------------------------------- the twin side


@dataclass(frozen=True)
class PushSetup:
    """The push pipeline of an evaluation: the application's configuration (``--config``)
    with the flags that change it.

    Attributes:
        tracking: the tracking sessions' settings (no learning with ``--no-recognition``,
            every pixel with ``--full-res``).
        retry: the push retry policy.
        workspace: where the hand may go, its floor on the twin's table top.
        planner: the planner's settings (the configured push distance; ``--fixed-height``:
            the TCP at 5–8 cm whatever the object's height).
    """

    tracking: PushTrackingConfig
    retry: RetryConfig
    workspace: Workspace
    planner: PushConfig

    @classmethod
    def of(cls, cfg: AppConfig, args: argparse.Namespace, table_top_z_m: float) -> PushSetup:
        """The setup of ``cfg`` as ``args`` change it, on a table at ``table_top_z_m``."""
        tracking = cfg.push.tracking
        if getattr(args, "no_recognition", False):
            tracking = dataclasses.replace(tracking, learn=False)
        if getattr(args, "full_res", False):
            tracking = dataclasses.replace(tracking, pixel_stride=1)
        lo, hi = cfg.workspace.on_table(table_top_z_m).arrays()
        planner = PushConfig(push_distance_m=cfg.workspace.push_distance_m)
        if getattr(args, "fixed_height", False):
            planner = dataclasses.replace(planner, tip_height_fraction=None)
        return cls(tracking, cfg.push.retry, Workspace(lo, hi), planner)


class _Episode:
    """One twin with a scene; pushes and captures."""

    def __init__(self, twin: Any, args: argparse.Namespace, setup: PushSetup) -> None:
        self.twin = twin
        self.args = args
        self.setup = setup
        #: the pushes of the object of the trial so far (what makes a push a repeat)
        self.memory = PushMemory()
        #: the intended object displacement of the last push that ran (zeros: none ran)
        self.push_vector = np.zeros(3)
        #: whether the last push was refused, every try, as beyond the arms' reach
        self.out_of_reach = False

    def reset(self, scene: Any) -> RgbdFrame:
        from sim.scene import CameraSpec

        self.twin.reset(scene)
        if not self.args.scene_camera:
            spec = scene.camera
            self.twin.head.set_camera(
                CameraSpec(
                    OPPOSITE_CAMERA[0], OPPOSITE_CAMERA[1], spec.fov_deg, spec.width, spec.height
                )
            )
        self.twin.arm.home()
        self.twin.run_for(0.3)
        return self.capture()

    def capture(self) -> RgbdFrame:
        """A frame of the head, at the resolution the tracker analyses."""
        return subsample(self.twin.head.capture(), self.setup.tracking.pixel_stride)

    def push(self, points_world: np.ndarray, frame: RgbdFrame, k: int = 0) -> str:
        """Push the points' box (standing on the table) as the manipulation service does
        (:func:`~manipulation.retry.push_with_retries`), the hand kept clear of the other
        objects seen in ``frame``; push ``k`` of the trial's object (the last one of
        ``--pushes`` need not keep it pushable)."""
        setup = self.setup
        ws = setup.workspace
        cam = CameraModel(frame.K, frame.T_world_cam, frame.shape[1], frame.shape[0])
        target = standing_target(points_world, ws.table_z_m)
        cloud = organise(frame)
        obstacles = obstacle_map(cloud.points_world[cloud.valid], ws, target)
        ask = self.memory.ask(points_world, k, keep_pushable=k < self.args.pushes - 1)

        def arms() -> list[ArmModel]:
            st = self.twin.arm.state()
            return [ArmModel.from_state(st.arm_id, st.q[:7], st.T_world_ee)]

        def execute(plan: PushPlan) -> ExecReport:
            report = execute_plan(plan, ws, self.twin.arm.move, self.twin.arm.home)
            self.twin.run_for(0.3)
            return report

        result = push_with_retries(
            target, ws, cam, obstacles, setup.planner, ask, setup.retry, arms, execute
        )
        self.memory.record(points_world, result.planned_directions, result.tried_directions)
        pushed = result.status is ExecStatus.PUSHED and result.plan is not None
        self.push_vector = (
            np.asarray(result.plan.push_vector_world, dtype=np.float64).copy()
            if pushed and result.plan is not None
            else np.zeros(3)
        )
        self.out_of_reach = result.beyond_reach
        return result.reason


def _scenes(args: argparse.Namespace) -> list[Any]:
    from sim.scene import load_scene, random_scene

    if args.scenes is not None:
        files = [args.scenes] if args.scenes.is_file() else sorted(args.scenes.glob("*.yaml"))
        if not files:
            raise ConfigError(f"eval push: no scene YAML files in {args.scenes}")
        return [load_scene(f) for f in files]
    n = 5 if args.random is None else args.random
    return [random_scene(args.objects, args.seed + i, args.models) for i in range(n)]


def _jitter(scene: Any, trial: int) -> Any:
    """Trial 0: the scene; later trials: every object turned by a few degrees."""
    if trial == 0:
        return scene
    rng = np.random.default_rng(1000 + trial)
    objs = tuple(
        dataclasses.replace(o, yaw_deg=o.yaw_deg + float(rng.uniform(-8, 8))) for o in scene.objects
    )
    return dataclasses.replace(scene, objects=objs)


def _recognised(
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


def _tilt_deg(R: np.ndarray, up: np.ndarray) -> float:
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
    where it settled. An object that fell over when dropped can roll far (seed 412 obj 4, a
    can, rolled 11 cm; put back upright at its scene place it stood behind a wood block, 0
    pixels in view). A model learned with the object more than :data:`LYING_DEG` off how it
    stood at the start, or off upright when it lay from the start and still does, is laid as
    it was learned (:func:`learned_view_tilt_xyzw`); otherwise it stands as modelled, turned
    by :func:`learned_view_yaw_deg` (a few degrees of lean against a neighbour would drop it
    onto it)."""
    xy = spec_xy
    if float(np.hypot(T_start[0, 3] - spec_xy[0], T_start[1, 3] - spec_xy[1])) > SETTLE_MOVE_M:
        xy = (float(T_start[0, 3]), float(T_start[1, 3]))
    yaw = learned_view_yaw_deg(spec_yaw_deg, xy, T_start, T_learned, camera_xy)
    z = np.array([0.0, 0.0, 1.0])
    toppled = _tilt_deg(T_learned, T_start[:3, 2]) > LYING_DEG
    lay = _tilt_deg(T_start, z) > LYING_DEG and _tilt_deg(T_learned, z) > LYING_DEG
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
        me = dataclasses.replace(objs[i_obj], position=xy, yaw_deg=y, tilt_xyzw=tilt_xyzw)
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


def _recognition_trials(
    ep: _Episode,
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
            _save_frame(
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
        out[cond] = _recognised(model, frame, counted, ep.setup.tracking.descriptor)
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


def hidden_pixels(
    labels: np.ndarray | None, label: int, min_points: int | None = None
) -> int | None:
    """How many pixels object ``label`` shows in a frame with ``labels`` when they are fewer
    than the smallest hypothesis' (``min_points``, default
    ``TrackerConfig().hypotheses.min_points``): so hidden that it can be neither pushed on
    purpose nor found (an occluder 5.5 cm wide in front of a small cube hides it whole). None
    when it shows more."""
    least = TrackerConfig().hypotheses.min_points if min_points is None else min_points
    n = 0 if labels is None else int((labels == label).sum())
    return n if n < least else None


def start_on_object(
    frame: RgbdFrame, label: int, config: PushTrackingConfig | None = None
) -> PushSession:
    """A tracking session on ``frame`` for object ``label``: its target is the hypothesis
    standing for the object (:func:`~perception.push.tracker.pushed_hypothesis` of its
    ground-truth pixels: most on it of those mostly on it, else of those at least half on
    it; None when there is none)."""
    assert frame.labels is not None
    return PushSession(frame, frame.labels == label, config)


def _trial(
    ep: _Episode, scene: Any, i_obj: int, args: argparse.Namespace, rows: dict[str, Any]
) -> None:
    label = i_obj + 1
    frame = ep.reset(scene)
    tracking = ep.setup.tracking
    shown = hidden_pixels(frame.labels, label, tracking.tracker.hypotheses.min_points)
    if shown is not None:
        # not even the smallest hypothesis fits on what the camera sees of it: it cannot be
        # pushed on purpose
        rows["skipped"].append(f"{scene.name}/{label}: not visible ({shown} pixels)")
        return
    session = start_on_object(frame, label, tracking)
    tracker = session.tracker
    ep.memory = PushMemory()
    per_push: list[dict[str, Any]] = []
    model: ObjectModel | None = None
    after3: RgbdFrame | None = None
    if session.target is None:
        rows["no_hypothesis"] += 1
        for k in range(args.pushes):
            per_push.append(
                {
                    "push": k + 1,
                    "segmentation_ratio": 0.0,
                    "false_positive_rate": 0.0,
                    "status": "no hypothesis",
                }
            )
        rows["objects"].append({"scene": scene.name, "label": label, "per_push": per_push})
        return
    chosen = session.target
    before = frame
    stem = f"{len(rows['objects']):03d}_{scene.name}_obj{label}"
    if args.dump is not None:
        _save_frame(args.dump / f"{stem}_push0.npz", frame, chosen.id, ep.twin.object_pose(label))
    # the object's settled pose and its pose when its model was learned
    T_start = T_learned = ep.twin.object_pose(label)
    learned_at = -1  # the push (0-based) whose frame the model was last learned from
    for k in range(args.pushes):
        pts = session.target_points
        assert pts is not None
        T_obj_before = ep.twin.object_pose(label)
        status = ep.push(pts, before, k)
        after = ep.capture()
        T_obj_after = ep.twin.object_pose(label)
        step = session.after_push(after, ep.push_vector, pushed=status.startswith("pushed"))
        a = step.analysis
        assert after.labels is not None and before.labels is not None
        ratio, fp = ratio_fp(
            a.segment_mask if a.segment_mask is not None else np.zeros(1, bool), after.labels, label
        )
        row: dict[str, Any] = {
            "push": k + 1,
            "segmentation_ratio": ratio,
            "false_positive_rate": fp,
            "status": status,
            "out_of_reach": ep.out_of_reach,
            "changed": a.changed,
            "seconds": a.seconds,
        }
        if a.changed:
            rows["analysis_s"].append(a.seconds)
        gt_moved = float(np.linalg.norm(T_obj_after[:3, 3] - T_obj_before[:3, 3]))
        row["object_moved_m"] = gt_moved
        cos_tilt = float(np.clip(T_obj_after[:3, 2] @ T_obj_before[:3, 2], -1.0, 1.0))
        row["tilt_deg"] = float(np.degrees(np.arccos(cos_tilt)))
        o = tracked_outcome(a)
        if o is not None and o.before is not None:
            cloud_a = organise(after)
            on_obj = cloud_a.points_world[(after.labels.reshape(-1) == label) & cloud_a.valid]
            T_true = T_obj_after @ np.linalg.inv(T_obj_before)
            ok = relocalisation_ok(
                o.T_motion, o.before, before.labels, on_obj, label, T_true=T_true
            )
            if ok is not None:
                rows["reloc"].append(ok)
                row["relocalised"] = ok
                ctx = tracker.last_context
                if (
                    not args.no_open3d
                    and ctx is not None
                    and (args.open3d_all or not any("relocalised_o3d" in r for r in per_push))
                ):
                    hyp = o.before
                    starts = [
                        ("old_pose", np.eye(4)),
                        *initial_poses(
                            hyp.points_world, hyp.chroma, ctx.regions, ctx.up, tracker.config.icp
                        ),
                    ]
                    valid = ctx.after.valid
                    T_o3d, _fit, secs = relocalise_open3d(
                        hyp.points_world,
                        hyp.rgb,
                        ctx.after.points_world[valid],
                        ctx.after.rgb[valid],
                        starts,
                    )
                    ok3 = relocalisation_ok(T_o3d, hyp, before.labels, on_obj, label, T_true=T_true)
                    rows["reloc_o3d"].append(bool(ok3))
                    row["relocalised_o3d"] = bool(ok3)
                    rows["reloc_o3d_pair"].append(ok)
                    rows["reloc_o3d_s"].append(secs)
                    rows["reloc_ours_s"].append(o.seconds)
        per_push.append(row)
        if args.dump is not None:
            _dump(args.dump / f"{stem}_push{k + 1}.png", after, a, label)
            _save_frame(
                args.dump / f"{stem}_push{k + 1}.npz",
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
            scene.name,
            label,
            k + 1,
            status,
            ratio,
            fp,
            a.message,
        )
    rows["objects"].append(
        {
            "scene": scene.name,
            "label": label,
            "name": scene.objects[i_obj].urdf,
            "per_push": per_push,
        }
    )
    if model is not None:
        spec = scene.objects[i_obj]
        cam_xy = before.T_world_cam[:2, 3]
        place, yaw, tilt = learned_view(spec.position, spec.yaw_deg, T_start, T_learned, cam_xy)
        tilt_deg = _tilt_deg(T_learned, T_start[:3, 2])
        rec, hidden, cleared = _recognition_trials(
            ep,
            scene,
            i_obj,
            model,
            after3,
            None if args.dump is None else args.dump / stem,
            yaw,
            tilt,
            place,
        )
        for key, val in rec.items():
            rows["recognition"][key].append(val)
        rows["objects"][-1]["recognition"] = rec
        for key, n in hidden.items():
            rows["skipped"].append(f"{scene.name}/{label} {key}: not visible ({n} pixels)")
        if cleared:
            rows["objects"][-1]["occluders_left_out"] = cleared
        rows["objects"][-1]["learned_tilt_deg"] = tilt_deg
    elif not args.no_recognition and not out_of_reach(per_push):
        for key in ("similar_view", "different_view", "occluded", "after_push_3"):
            rows["recognition"][key].append(False)


def _save_frame(
    path: Path,
    frame: RgbdFrame,
    pushed_id: int,
    T_world_obj: np.ndarray,
    copies: list[int] | None = None,
    push_vector: np.ndarray | None = None,
    label: int | None = None,
) -> None:
    """The frame (with its labels, the object's pose, after a push the push's intended
    displacement, and for a Table I frame the labels a recognition may land on, empty for
    the scene without the object, and the object's own label, which differs from the
    trial's where objects were left out) as ``.npz``, to replay offline."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, Any] = {
        "rgb": frame.rgb,
        "depth": frame.depth,
        "K": frame.K,
        "T_world_cam": frame.T_world_cam,
        "labels": frame.labels if frame.labels is not None else np.zeros(0, np.int32),
        "pushed_id": np.int64(pushed_id),
        "T_world_obj": np.asarray(T_world_obj, dtype=np.float64),
    }
    if push_vector is not None:
        arrays["push_vector_world"] = np.asarray(push_vector, dtype=np.float64)
    if copies is not None:
        arrays["copies"] = np.asarray(copies, dtype=np.int64)
    if label is not None:
        arrays["label"] = np.int64(label)
    np.savez_compressed(path, **arrays)


def _dump(path: Path, frame: RgbdFrame, a: PushAnalysis, label: int) -> None:
    """Overlay: segmentation green, other changed pixels magenta, the object outlined."""
    img = frame.rgb.astype(np.float64)
    h, w = frame.shape
    seg = a.segment_mask.reshape(h, w) if a.segment_mask is not None else np.zeros((h, w), bool)
    ch = a.change.changed_after.reshape(h, w) if a.change is not None else np.zeros((h, w), bool)
    img[seg] = 0.5 * img[seg] + [0, 127, 0]
    img[ch & ~seg] = 0.5 * img[ch & ~seg] + [127, 0, 127]
    out = np.ascontiguousarray(img.astype(np.uint8)[:, :, ::-1])
    if frame.labels is not None:
        m = (frame.labels == label).astype(np.uint8)
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, (255, 255, 255), 1)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), out)


def learning_pushes(statuses: list[str]) -> list[int]:
    """Which pushes (0-based) of those with ``statuses`` Table I's model is learned from: the
    first two the hand made (status ``pushed…``; one refused or stopped on contact is no
    push). The model is learned after the second, or after the first when the second did
    not verify the object moving (:func:`~perception.push.descriptor.learn_after_push`), as
    :class:`~perception.push.session.PushSession` learns it."""
    return [k for k, st in enumerate(statuses) if str(st).startswith("pushed")][:2]


def out_of_reach(per_push: list[dict[str, Any]]) -> bool:
    """Whether a trial's every push was refused before the arm moved because no arm can
    reach the object: it was never pushed, so it is no pushed object of Fig. 6 or Table I
    (the issue measures "each pushed object")."""
    return bool(per_push) and all(r.get("out_of_reach", False) for r in per_push)


def _fig6(objects: list[dict[str, Any]], pushes: int) -> list[dict[str, Any]]:
    """Mean segmentation ratio and false-positive rate after each push over ``objects``."""
    per_push = []
    for k in range(pushes):
        rs = [o["per_push"][k] for o in objects if len(o["per_push"]) > k]
        per_push.append(
            {
                "push": k + 1,
                "segmentation_ratio": _mean([r["segmentation_ratio"] for r in rs]),
                "false_positive_rate": _mean([r["false_positive_rate"] for r in rs]),
            }
        )
    return per_push


def _mean(xs: list[Any]) -> float:
    return float(np.mean(xs)) if xs else 0.0


def empty_rows() -> dict[str, Any]:
    """What a run collects, before its first trial (see :func:`summarise`)."""
    return {
        "objects": [],
        "skipped": [],
        "no_hypothesis": 0,
        "analysis_s": [],
        "reloc": [],
        "reloc_o3d": [],
        "reloc_o3d_pair": [],
        "reloc_o3d_s": [],
        "reloc_ours_s": [],
        "recognition": {
            "similar_view": [],
            "different_view": [],
            "occluded": [],
            "false_positive": [],
            "after_push_3": [],
        },
    }


def summarise(rows: dict[str, Any], args: argparse.Namespace, t0: float) -> dict[str, Any]:
    """The JSON result from the rows collected so far (objects out of the arms' reach are
    left out of the means and listed; ``details.per_push_all_objects`` counts them as 0)."""
    reached = [o for o in rows["objects"] if not out_of_reach(o["per_push"])]
    rec = rows["recognition"]
    result: dict[str, Any] = {
        "per_push": _fig6(reached, args.pushes),
        "relocalisation_success": _mean(rows["reloc"]),
        "seconds_per_analysis": float(np.median(rows["analysis_s"])) if rows["analysis_s"] else 0.0,
        "recognition": {k: _mean(v) for k, v in rec.items()},
        "details": {
            "n_object_trials": len(rows["objects"]),
            "n_relocalisations": len(rows["reloc"]),
            "open3d_coloured_icp_success": _mean(rows["reloc_o3d"]),
            "ours_success_on_open3d_pushes": _mean(rows["reloc_o3d_pair"]),
            "n_open3d_comparisons": len(rows["reloc_o3d"]),
            "open3d_coloured_icp_median_s": float(np.median(rows["reloc_o3d_s"]))
            if rows["reloc_o3d_s"]
            else 0.0,
            "ours_median_s_per_hypothesis": float(np.median(rows["reloc_ours_s"]))
            if rows["reloc_ours_s"]
            else 0.0,
            "mean_seconds_per_analysis": _mean(rows["analysis_s"]),
            "pushes_not_pushed": sum(
                not str(r["status"]).startswith("pushed")
                for o in rows["objects"]
                for r in o["per_push"]
            ),
            "pushes_toppled": sum(
                r.get("tilt_deg", 0.0) > 30.0 for o in rows["objects"] for r in o["per_push"]
            ),
            "recognition_counts": {k: len(v) for k, v in rec.items()},
            "objects_without_hypothesis": rows["no_hypothesis"],
            "views_without_occluders": sum(
                len(o.get("occluders_left_out", {})) for o in rows["objects"]
            ),
            "out_of_reach": [
                f"{o['scene']}/{o['label']} {o.get('name', '')}".strip()
                for o in rows["objects"]
                if out_of_reach(o["per_push"])
            ],
            "per_push_all_objects": _fig6(rows["objects"], args.pushes),
            "skipped": rows["skipped"],
            "objects": rows["objects"],
            "wall_s": time.perf_counter() - t0,
            "twin": "free-running" if args.free_running else "lockstep",
        },
    }
    return result


def run(args: argparse.Namespace) -> int:
    """Run the evaluation; prints a summary and writes ``--json`` and the plot."""
    from sim.twin import Twin, TwinConfig

    if args.pushes < 1 or args.trials < 1:
        raise InputError("eval push: --pushes and --trials must be at least 1")
    for path, flag in ((args.json, "--json"), (args.plot, "--plot")):
        if path is not None:
            output_file(path, flag)
    if args.dump is not None:
        output_dir(args.dump, "--dump")
    scenes = _scenes(args)
    cfg = TwinConfig(
        models_dir=None if args.models is None else str(args.models),
        # lockstep: between moves the world only changes in run_for, so what the camera sees
        # does not depend on how long the analysis took on a loaded machine
        idle_speed_factor=1.0 if args.free_running else 0.0,
    )
    rows = empty_rows()
    t0 = time.perf_counter()
    n_done = 0
    app = load_config(getattr(args, "config", None))
    with Twin(scenes[0], config=cfg) as twin:
        ep = _Episode(twin, args, PushSetup.of(app, args, float(twin.config.table_top_z_m)))
        for scene in scenes:
            for i_obj in range(len(scene.objects)):
                if args.max_objects and n_done >= args.max_objects:
                    break
                for trial in range(args.trials):
                    _trial(ep, _jitter(scene, trial), i_obj, args, rows)
                n_done += 1
                if args.json is not None:  # partial results survive an interrupted run
                    args.json.parent.mkdir(parents=True, exist_ok=True)
                    args.json.write_text(
                        json.dumps(summarise(rows, args, t0), indent=2, default=float)
                    )
                print(
                    f"object {n_done}: {scene.name} #{i_obj + 1} done "
                    f"({time.perf_counter() - t0:.0f} s)",
                    flush=True,
                )
    result = summarise(rows, args, t0)
    per_push = result["per_push"]
    for r in per_push:
        print(
            f"push {r['push']}: segmentation ratio {r['segmentation_ratio']:.3f}, "
            f"false positive rate {r['false_positive_rate']:.3f}"
        )
    d = result["details"]
    if d["out_of_reach"]:
        last = d["per_push_all_objects"][-1]
        print(
            f"{len(d['out_of_reach'])} object trial(s) out of every arm's reach, never pushed "
            f"and left out above: {', '.join(d['out_of_reach'])}; counted as 0, push "
            f"{last['push']} would be {last['segmentation_ratio']:.3f} / "
            f"{last['false_positive_rate']:.3f}"
        )
    print(
        f"relocalisation success {result['relocalisation_success']:.3f} "
        f"(n={d['n_relocalisations']}); on the {d['n_open3d_comparisons']} pushes compared: "
        f"ours {d['ours_success_on_open3d_pushes']:.3f}, Open3D coloured ICP "
        f"{d['open3d_coloured_icp_success']:.3f}"
    )
    print(
        f"relocalisation time per hypothesis: ours {d['ours_median_s_per_hypothesis']:.3f} s, "
        f"Open3D {d['open3d_coloured_icp_median_s']:.3f} s (medians)"
    )
    print(f"analysis per push: median {result['seconds_per_analysis']:.3f} s")
    print(
        "recognition: "
        + ", ".join(
            f"{k} {v:.3f} (n={d['recognition_counts'][k]})"
            for k, v in result["recognition"].items()
        )
    )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2, default=float))
    plot = args.plot or (args.json.with_suffix(".png") if args.json is not None else None)
    if plot is not None:
        plot_fig6(per_push, plot)
        print(f"Fig. 6 written to {plot}")
    return 0
