"""The twin side of an evaluation: the scenes, one twin with a scene (:class:`Episode`) that
captures and pushes as the manipulation service does, and a tracking session on an object."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from behaviours.commands.eval_push.options import EvalPushConfig, PushSetup
from bus.errors import ConfigError
from bus.messages import RgbdFrame
from manipulation.executor import ExecReport, ExecStatus, execute_plan
from manipulation.kinematics import ArmModel
from manipulation.planner import CameraModel, PushPlan, obstacle_map
from manipulation.retry import PushMemory, push_with_retries, standing_target
from perception.push.cloud import organise
from perception.push.session import PushSession, PushTrackingConfig, subsample
from perception.push.tracker import TrackerConfig

#: Head camera opposite the arm: the scenes' default camera sits behind the Panda, whose
#: links fill most of its view.
OPPOSITE_CAMERA = ((1.15, 0.0, 1.2), (0.55, 0.0, 0.62))


def halve(frame: RgbdFrame) -> RgbdFrame:
    """Every second pixel in x and y (as the paper does), intrinsics adjusted."""
    return subsample(frame, 2)


class Episode:
    """One twin with a scene; pushes and captures."""

    def __init__(self, twin: Any, options: EvalPushConfig, setup: PushSetup) -> None:
        self.twin = twin
        self.options = options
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
        if not self.options.scene_camera:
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
        ask = self.memory.ask(points_world, k, keep_pushable=k < self.options.pushes - 1)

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


def scenes(options: EvalPushConfig) -> list[Any]:
    """The scenes of ``options``: its scene files, or its random scenes."""
    from sim.random_scenes import random_scene
    from sim.scene_file import load_scene

    if options.scenes is not None:
        files = (
            [options.scenes] if options.scenes.is_file() else sorted(options.scenes.glob("*.yaml"))
        )
        if not files:
            raise ConfigError(f"eval push: no scene YAML files in {options.scenes}")
        return [load_scene(f) for f in files]
    n = 5 if options.random is None else options.random
    return [random_scene(options.objects, options.seed + i, options.models) for i in range(n)]


def jitter(scene: Any, trial: int) -> Any:
    """Trial 0: the scene; later trials: every object turned by a few degrees."""
    if trial == 0:
        return scene
    rng = np.random.default_rng(1000 + trial)
    objs = tuple(
        dataclasses.replace(o, yaw_deg=o.yaw_deg + float(rng.uniform(-8, 8))) for o in scene.objects
    )
    return dataclasses.replace(scene, objects=objs)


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
