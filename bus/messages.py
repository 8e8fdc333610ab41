"""Platform messages: frames, arm, wrench, moves, ground truth, generic replies.

Every message is a frozen-ish dataclass registered with :func:`bus.codec.message`; its
``__post_init__`` validates shapes and dtypes so a malformed message fails at the boundary
with a message that shows what was received.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from bus.codec import message


def check_array(
    name: str,
    arr: Any,
    shape: tuple[int | None, ...],
    dtype: type[Any] | np.dtype[Any] | None = None,
) -> np.ndarray:
    """Validate an array's rank, fixed dimensions and dtype; return it.

    Args:
        name: what the array is, for the error message.
        arr: the value.
        shape: expected shape; ``None`` dimensions may be anything.
        dtype: expected dtype, or ``None`` for any.

    Raises:
        ValueError: with the shape and dtype received.
    """
    if not isinstance(arr, np.ndarray):
        raise ValueError(f"{name} must be a numpy array, got {type(arr).__name__}")
    if arr.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(arr.shape, shape, strict=True)
    ):
        want_s = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want_s}, got {arr.shape}")
    if dtype is not None and arr.dtype != np.dtype(dtype):
        raise ValueError(f"{name} must be {np.dtype(dtype)}, got {arr.dtype}")
    return arr


@message(version=1)
@dataclass
class Empty:
    """A request or reply without content."""


@message(version=1)
@dataclass
class Ack:
    """A plain success/failure reply."""

    ok: bool = True
    message: str = ""


@message(version=1)
@dataclass
class ErrorReply:
    """What a service sends back instead of a reply when a request fails."""

    kind: str
    message: str


@message(version=1)
@dataclass
class RgbdFrame:
    """One RGB-D frame.

    Attributes:
        rgb: (H, W, 3) uint8 colour image.
        depth: (H, W) float32 depth in metres along the optical axis; 0 or NaN = invalid.
        K: (3, 3) float64 pinhole intrinsics.
        T_world_cam: (4, 4) float64 pose of the camera (x right, y down, z forward) in the world.
        stamp_s: capture time, seconds.
        labels: optional (H, W) int32 instance labels (0 = none / background).
        frame_id: where the frame came from (a file name, ``twin``, a device).
    """

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    T_world_cam: np.ndarray
    stamp_s: float = 0.0
    labels: np.ndarray | None = None
    frame_id: str = ""

    def __post_init__(self) -> None:
        check_array("rgb", self.rgb, (None, None, 3), np.uint8)
        h, w = self.rgb.shape[:2]
        check_array("depth", self.depth, (h, w), np.float32)
        check_array("K", self.K, (3, 3), np.float64)
        check_array("T_world_cam", self.T_world_cam, (4, 4), np.float64)
        if self.labels is not None:
            check_array("labels", self.labels, (h, w), np.int32)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the images."""
        return (int(self.rgb.shape[0]), int(self.rgb.shape[1]))


@message(version=1)
@dataclass
class CaptureRequest:
    """Ask the head for a frame; ``with_labels`` asks for ground truth where it exists."""

    with_labels: bool = True


@message(version=1)
@dataclass
class LookAtRequest:
    """Point the head at ``target_world`` (3,) float64, metres, world frame."""

    target_world: np.ndarray

    def __post_init__(self) -> None:
        check_array("target_world", self.target_world, (3,), np.float64)


@message(version=1)
@dataclass
class ArmState:
    """The state of one arm.

    Attributes:
        q: (n,) float64 joint positions, rad.
        T_world_ee: (4, 4) float64 end-effector pose in the world.
        moving: whether a move is in progress.
        arm_id: which arm.
        stamp_s: time of the reading, seconds.
    """

    q: np.ndarray
    T_world_ee: np.ndarray
    moving: bool = False
    arm_id: str = "arm0"
    stamp_s: float = 0.0

    def __post_init__(self) -> None:
        check_array("q", self.q, (None,), np.float64)
        check_array("T_world_ee", self.T_world_ee, (4, 4), np.float64)


@message(version=1)
@dataclass
class Wrench:
    """A force-torque reading, bias removed, in the sensor frame.

    Attributes:
        force_N: (3,) float64 force, newtons.
        torque_Nm: (3,) float64 torque, newton-metres.
        stamp_s: time of the reading, seconds.
    """

    force_N: np.ndarray
    torque_Nm: np.ndarray
    stamp_s: float = 0.0

    def __post_init__(self) -> None:
        check_array("force_N", self.force_N, (3,), np.float64)
        check_array("torque_Nm", self.torque_Nm, (3,), np.float64)

    @property
    def force_magnitude_N(self) -> float:
        """|force|, newtons."""
        return float(np.linalg.norm(self.force_N))

    @staticmethod
    def zero(stamp_s: float = 0.0) -> Wrench:
        """A zero wrench."""
        return Wrench(np.zeros(3), np.zeros(3), stamp_s)


@message(version=1)
@dataclass
class CartesianMove:
    """Move the end effector through Cartesian waypoints.

    Attributes:
        waypoints_world: (N, 3) float64 positions, metres, world frame.
        orientations_xyzw: optional (N, 4) float64 quaternions; ``None`` keeps the gripper
            pointing down.
        speed_mps: Cartesian speed limit, m/s.
        force_limit_N: stop when |force| exceeds this (guarded moves only), newtons.
        guarded: whether contact stops the move.
        arm_id: which arm.
    """

    waypoints_world: np.ndarray
    orientations_xyzw: np.ndarray | None = None
    speed_mps: float = 0.1
    force_limit_N: float = 15.0
    guarded: bool = False
    arm_id: str = "arm0"

    def __post_init__(self) -> None:
        check_array("waypoints_world", self.waypoints_world, (None, 3), np.float64)
        if len(self.waypoints_world) == 0:
            raise ValueError("waypoints_world must hold at least one waypoint")
        if not np.all(np.isfinite(self.waypoints_world)):
            raise ValueError("waypoints_world must be finite")
        if self.orientations_xyzw is not None:
            check_array(
                "orientations_xyzw",
                self.orientations_xyzw,
                (len(self.waypoints_world), 4),
                np.float64,
            )
        if not self.speed_mps > 0:
            raise ValueError(f"speed_mps must be > 0, got {self.speed_mps}")
        if not self.force_limit_N > 0:
            raise ValueError(f"force_limit_N must be > 0, got {self.force_limit_N}")


class MoveStatus(str, Enum):
    """How a move ended."""

    REACHED = "reached"
    CONTACT = "contact"
    FAILED = "failed"
    #: ended by ``arm/stop`` (or refused while the arm is stopped): never to be retried
    STOPPED = "stopped"


@message(version=1)
@dataclass
class MoveOutcome:
    """The outcome of a :class:`CartesianMove`.

    Attributes:
        status: reached, stopped on contact, failed, or stopped by ``arm/stop``.
        reason: why it stopped or failed (empty when reached).
        wrench: the wrench at the stop (contact) or the last reading.
        T_world_ee: (4, 4) float64 final end-effector pose.
        waypoints_done: how many waypoints were reached.
        peak_force_N: the largest |force| seen during the move, newtons.
    """

    status: MoveStatus
    reason: str = ""
    wrench: Wrench | None = None
    T_world_ee: np.ndarray = field(default_factory=lambda: np.eye(4))
    waypoints_done: int = 0
    peak_force_N: float = 0.0

    def __post_init__(self) -> None:
        check_array("T_world_ee", self.T_world_ee, (4, 4), np.float64)


@message(version=1)
@dataclass
class ArmRequest:
    """A request naming an arm (stop, home, state)."""

    arm_id: str = "arm0"


@message(version=1)
@dataclass
class ObjectPose:
    """Ground-truth pose of one object of the twin.

    Attributes:
        label: its instance label in the frame's ``labels`` (1…n).
        name: its model name.
        T_world_obj: (4, 4) float64 pose.
    """

    label: int
    name: str
    T_world_obj: np.ndarray

    def __post_init__(self) -> None:
        check_array("T_world_obj", self.T_world_obj, (4, 4), np.float64)


@message(version=1)
@dataclass
class GroundTruth:
    """The twin's ground truth: object poses and the latest instance-label image."""

    objects: list[ObjectPose]
    labels: np.ndarray | None = None
    stamp_s: float = 0.0


@message(version=1)
@dataclass
class ResetRequest:
    """Reload the twin's scene; ``scene_yaml`` replaces it when not empty."""

    scene_yaml: str = ""


@message(version=1)
@dataclass
class TreeSnapshot:
    """The running tree's state at one tick (JSON-like ``data``, see behaviours.recorder)."""

    tick: int
    data: dict[str, Any]
    stamp_s: float = 0.0
