"""Messages of the manipulation service: ``manipulation/push``.

A :class:`PushRequest` names the object (its points, or its centroid and extent), the table
workspace the hand may use, the camera that must keep the object in view and, optionally, the
scene's points, from which the service maps the other objects the hand must keep clear of; the
reply is a :class:`PushOutcome`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from bus.codec import message
from bus.messages import Wrench, check_array


class PushStatus(str, Enum):
    """How a push request ended."""

    PUSHED = "pushed"
    CONTACT = "contact"
    UNREACHABLE = "unreachable"
    FAILED = "failed"
    #: an ``arm/stop`` (Ctrl-C, the wrench guard) ended the push; nothing retries it
    STOPPED = "stopped"


@message(version=3)
@dataclass
class PushRequest:
    """Push one object (tried again as :mod:`manipulation.retry` says).

    Attributes:
        workspace_min_world: (3,) float64 lower corner of the table workspace, metres, world
            frame; its z is the table surface.
        workspace_max_world: (3,) float64 upper corner (z = highest allowed hand position).
        target_points_world: optional (N, 3) float64 object points, world frame.
        target_centroid_world: optional (3,) float64 object centre (with ``target_extent_m``).
        target_extent_m: optional (3,) float64 object size along x, y, z, metres.
        K: optional (3, 3) float64 camera intrinsics (with ``T_world_cam`` and the image size).
        T_world_cam: optional (4, 4) float64 camera pose.
        image_width: image width, pixels (0 = no view constraint).
        image_height: image height, pixels.
        push_distance_m: how far to push (0.10–0.20).
        central_point_world: optional (3,) where the push heads; default the table centre.
        arm_ids: arms that may push; empty = every arm the service knows.
        scene_points_world: optional (M, 3) float32 points of the scene, metres, world frame
            (the target's may be among them): the service maps the other objects from them
            (:func:`manipulation.planner.obstacle_map`, the target's box left out) and plans
            the push around them; ``None`` = plan as if the table held nothing else.
        push_index: pushes of this object before this one (which of the service's central
            points is tried first).
        keep_pushable: keep the object where it can be pushed again (False: its last push).
        repeat: the last push of the same points moved nothing the tracker saw: the
            directions it tried (``avoid_directions_world``) come last and the finger tips
            go lower (:class:`manipulation.retry.PushMemory` says when).
        avoid_directions_world: optional (K, 2) float64 push directions (x, y) tried by that
            push.
        turn_from_world: optional (K, 2) float64 push directions (x, y) under which the
            object moved with another segment, a hypothesis only a push in another direction
            settles: directions within ``PushConfig.turn_from_rad`` of them come after the
            others (:attr:`manipulation.ranking.PushRank.unturned`).
    """

    workspace_min_world: np.ndarray
    workspace_max_world: np.ndarray
    target_points_world: np.ndarray | None = None
    target_centroid_world: np.ndarray | None = None
    target_extent_m: np.ndarray | None = None
    K: np.ndarray | None = None
    T_world_cam: np.ndarray | None = None
    image_width: int = 0
    image_height: int = 0
    push_distance_m: float = 0.15
    central_point_world: np.ndarray | None = None
    arm_ids: list[str] = field(default_factory=list)
    scene_points_world: np.ndarray | None = None
    push_index: int = 0
    keep_pushable: bool = True
    repeat: bool = False
    avoid_directions_world: np.ndarray | None = None
    turn_from_world: np.ndarray | None = None

    def __post_init__(self) -> None:
        check_array("workspace_min_world", self.workspace_min_world, (3,), np.float64)
        check_array("workspace_max_world", self.workspace_max_world, (3,), np.float64)
        if self.avoid_directions_world is not None:
            check_array(
                "avoid_directions_world", self.avoid_directions_world, (None, 2), np.float64
            )
        if self.turn_from_world is not None:
            check_array("turn_from_world", self.turn_from_world, (None, 2), np.float64)
        if self.push_index < 0:
            raise ValueError(f"push_index must be >= 0, got {self.push_index}")
        if self.scene_points_world is not None:
            check_array("scene_points_world", self.scene_points_world, (None, 3), np.float32)
        if self.target_points_world is not None:
            check_array("target_points_world", self.target_points_world, (None, 3), np.float64)
            if len(self.target_points_world) == 0:
                raise ValueError("target_points_world holds no point")
        elif self.target_centroid_world is None or self.target_extent_m is None:
            raise ValueError(
                "a push needs target_points_world or target_centroid_world + target_extent_m"
            )
        if self.target_centroid_world is not None:
            check_array("target_centroid_world", self.target_centroid_world, (3,), np.float64)
        if self.target_extent_m is not None:
            check_array("target_extent_m", self.target_extent_m, (3,), np.float64)
        if self.K is not None:
            check_array("K", self.K, (3, 3), np.float64)
        if self.T_world_cam is not None:
            check_array("T_world_cam", self.T_world_cam, (4, 4), np.float64)
        if (self.K is None) != (self.T_world_cam is None):
            raise ValueError("K and T_world_cam come together")
        if self.K is not None and (self.image_width <= 0 or self.image_height <= 0):
            raise ValueError(
                f"a camera needs a positive image size, got {self.image_width}×{self.image_height}"
            )
        if self.central_point_world is not None:
            check_array("central_point_world", self.central_point_world, (3,), np.float64)


@message(version=2)
@dataclass
class PushOutcome:
    """What a push did.

    Attributes:
        status: pushed, stopped on contact, unreachable (refused before motion), failed, or
            stopped by ``arm/stop``.
        reason: what happened, for people (each try's outcome when it was tried again).
        push_vector_world: (3,) float64 intended object displacement of the last plan
            executed, metres (zeros when no plan was made).
        predicted_end_world: (3,) float64 predicted object centre after the push.
        arm_id: the arm used ("" when none).
        stage: the stage that ended it: approach, lower, push, lift, retreat ("" when refused).
        wrench: the force-torque reading at a contact, or the last one.
        planning_s: time spent planning, seconds.
        planned_directions_world: (K, 2) float64 push directions (x, y) of the plans executed,
            in order.
        tried_directions_world: (J, 2) float64 the directions it was asked to avoid, then
            those: what a repeat of the push avoids.
        beyond_reach: every try was refused as beyond every arm's reach.
        tries: plans tried (refused or executed).
    """

    status: PushStatus
    reason: str = ""
    push_vector_world: np.ndarray = field(default_factory=lambda: np.zeros(3))
    predicted_end_world: np.ndarray = field(default_factory=lambda: np.zeros(3))
    arm_id: str = ""
    stage: str = ""
    wrench: Wrench | None = None
    planning_s: float = 0.0
    planned_directions_world: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    tried_directions_world: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    beyond_reach: bool = False
    tries: int = 0

    def __post_init__(self) -> None:
        check_array("push_vector_world", self.push_vector_world, (3,), np.float64)
        check_array("predicted_end_world", self.predicted_end_world, (3,), np.float64)
        check_array(
            "planned_directions_world", self.planned_directions_world, (None, 2), np.float64
        )
        check_array("tried_directions_world", self.tried_directions_world, (None, 2), np.float64)


@message(version=1)
@dataclass
class PushHypothesis:
    """An object hypothesis offered for pushing.

    Attributes:
        points_world: (N, 3) float64 points, metres, world frame (z up).
        colors: optional (N, 3) uint8 RGB.
        relative_height: its relative local height score (> 0: higher than its surroundings);
            ``None`` = the service computes it from ``scene_points_world`` or the others.
        hypothesis_id: the caller's name for it.
    """

    points_world: np.ndarray
    colors: np.ndarray | None = None
    relative_height: float | None = None
    hypothesis_id: int = 0

    def __post_init__(self) -> None:
        check_array("points_world", self.points_world, (None, 3), np.float64)
        if self.colors is not None:
            check_array("colors", self.colors, (len(self.points_world), 3), np.uint8)


@message(version=1)
@dataclass
class ChoosePushRequest:
    """Rank hypotheses for pushing (``manipulation/choose``).

    Attributes:
        hypotheses: the candidates.
        workspace_min_world: (3,) float64 lower corner of the table workspace (z = table top).
        workspace_max_world: (3,) float64 upper corner.
        good_location_world: optional (3,) preferred place; default the table centre.
        scene_points_world: optional (M, 3) float64 scene points for the relative height.
        min_extent_m: the smallest pushable size, metres.
        arm_ids: arms whose reach counts; empty = every arm the service knows.
    """

    hypotheses: list[PushHypothesis]
    workspace_min_world: np.ndarray
    workspace_max_world: np.ndarray
    good_location_world: np.ndarray | None = None
    scene_points_world: np.ndarray | None = None
    min_extent_m: float = 0.03
    arm_ids: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        check_array("workspace_min_world", self.workspace_min_world, (3,), np.float64)
        check_array("workspace_max_world", self.workspace_max_world, (3,), np.float64)
        if self.good_location_world is not None:
            check_array("good_location_world", self.good_location_world, (3,), np.float64)
        if self.scene_points_world is not None:
            check_array("scene_points_world", self.scene_points_world, (None, 3), np.float64)
        if not self.min_extent_m >= 0:
            raise ValueError(f"min_extent_m must be >= 0, got {self.min_extent_m}")


@message(version=1)
@dataclass
class PushCandidate:
    """One hypothesis as judged for pushing.

    Attributes:
        hypothesis_id: which hypothesis.
        accepted: whether it passed every criterion.
        reasons: why not (empty when accepted).
        distance_m: horizontal distance of its centroid to the good location, metres.
        centroid_world: (3,) float64 centroid (NaN without finite points).
        extent_m: (3,) float64 axis-aligned size.
        relative_height: the relative height score used.
    """

    hypothesis_id: int
    accepted: bool
    reasons: list[str]
    distance_m: float
    centroid_world: np.ndarray
    extent_m: np.ndarray
    relative_height: float

    def __post_init__(self) -> None:
        check_array("centroid_world", self.centroid_world, (3,), np.float64)
        check_array("extent_m", self.extent_m, (3,), np.float64)


@message(version=1)
@dataclass
class ChoosePushReply:
    """Every hypothesis ranked: accepted ones first, nearest the good location first."""

    candidates: list[PushCandidate]

    @property
    def best(self) -> PushCandidate | None:
        """The chosen hypothesis, or ``None`` when none is acceptable."""
        if self.candidates and self.candidates[0].accepted:
            return self.candidates[0]
        return None
