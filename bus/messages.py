"""Platform messages: frames, arm, wrench, moves, ground truth, generic replies.

Every message is a frozen-ish dataclass registered with :func:`bus.codec.message`; its
``__post_init__`` validates shapes, dtypes and, for requests, physical bounds (the constants
below), so a malformed or absurd message fails at the boundary with a message that shows what
was received: decoding turns the ``ValueError`` into a :class:`~bus.errors.CodecError`, and the
service answers with an error reply and keeps serving.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from bus.codec import message
from bus.limits import MAX_FORCE_LIMIT_N as MAX_FORCE_LIMIT_N
from bus.limits import MAX_WORLD_COORD_M as MAX_WORLD_COORD_M

#: Most waypoints in one CartesianMove: a push stage has one or two; 256 holds a densely sampled
#: path and bounds what one request can make an arm plan.
MAX_WAYPOINTS = 256
#: Slowest CartesianMove.speed_mps, m/s: at 1 mm/s one Panda reach (0.855 m) already takes 14 min.
MIN_SPEED_MPS = 0.001
#: Fastest CartesianMove.speed_mps, m/s: below the Panda's 1.7 m/s Cartesian limit, above any
#: approach or push here (0.2 m/s at most).
MAX_SPEED_MPS = 1.0
#: Shortest quaternion taken (and normalised): a shorter one is a zero quaternion plus rounding,
#: its direction no rotation the sender meant.
MIN_QUATERNION_NORM = 1e-3
#: Longest arm name, characters: names are short identifiers ("arm0", "*" for every arm).
MAX_ARM_ID_CHARS = 64
#: Longest scene text, characters: a 64-object scene is about 10 kB; this bounds what the YAML
#: parser is given.
MAX_SCENE_YAML_CHARS = 1_000_000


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


def check_world_points(name: str, points: np.ndarray) -> None:
    """Check that world points, metres, are finite and within :data:`MAX_WORLD_COORD_M`.

    Raises:
        ValueError: naming the first bad value.
    """
    bad = np.flatnonzero(~np.isfinite(points))
    if bad.size:
        raise ValueError(f"{name} must be finite, got {points.flat[bad[0]]}")
    peak = float(np.max(np.abs(points), initial=0.0))
    if peak > MAX_WORLD_COORD_M:
        raise ValueError(
            f"{name} must lie within {MAX_WORLD_COORD_M:g} m of the world origin on each axis, "
            f"got a coordinate of {peak:g} m"
        )


def check_look_at_target(target_world: Any) -> np.ndarray:
    """A look-at target as a new (3,) float64 array, metres, world frame.

    Raises:
        ValueError: it is not 3 finite numbers within :data:`MAX_WORLD_COORD_M` of the origin.
    """
    try:
        target = np.array(target_world, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"target_world must be 3 numbers, got {target_world!r:.60}") from exc
    check_array("target_world", target, (3,))
    check_world_points("target_world", target)
    return target


def unit_quaternions(name: str, quats: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions scaled to unit length (overflow-safe).

    Raises:
        ValueError: one is not finite or shorter than :data:`MIN_QUATERNION_NORM`.
    """
    bad = np.flatnonzero(~np.all(np.isfinite(quats), axis=1))
    if bad.size:
        raise ValueError(f"{name}[{bad[0]}] must be finite, got {quats[bad[0]].tolist()}")
    peak = np.max(np.abs(quats), axis=1, keepdims=True)
    scaled = quats / np.where(peak > 0.0, peak, 1.0)  # every entry in [-1, 1]: no overflow
    lengths = np.linalg.norm(scaled, axis=1, keepdims=True)
    short = np.flatnonzero((peak * lengths)[:, 0] < MIN_QUATERNION_NORM)
    if short.size:
        raise ValueError(
            f"{name}[{short[0]}] must be a rotation (norm >= {MIN_QUATERNION_NORM:g}), "
            f"got {quats[short[0]].tolist()}"
        )
    return np.asarray(scaled / lengths)


def _check_arm_id(arm_id: str) -> None:
    if len(arm_id) > MAX_ARM_ID_CHARS:
        raise ValueError(f"arm_id must be at most {MAX_ARM_ID_CHARS} characters, got {len(arm_id)}")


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
    """Point the head at ``target_world`` (3,) float64, metres, world frame.

    The target must be finite and within :data:`MAX_WORLD_COORD_M` of the origin on each axis;
    a head may refuse more (the twin: a target far from its table, or at the camera itself).
    """

    target_world: np.ndarray

    def __post_init__(self) -> None:
        check_array("target_world", self.target_world, (3,), np.float64)
        check_world_points("target_world", self.target_world)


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
        waypoints_world: (N, 3) float64 positions, metres, world frame; 1 to
            :data:`MAX_WAYPOINTS` of them, finite, within :data:`MAX_WORLD_COORD_M` of the
            origin on each axis (the arm refuses those out of its reach with a reason).
        orientations_xyzw: optional (N, 4) float64 quaternions, normalised on construction
            (finite, no shorter than :data:`MIN_QUATERNION_NORM`); ``None`` keeps the gripper
            pointing down.
        speed_mps: Cartesian speed limit, m/s, in [:data:`MIN_SPEED_MPS`,
            :data:`MAX_SPEED_MPS`].
        force_limit_N: stop when |force| exceeds this (guarded moves only), newtons, in
            (0, :data:`MAX_FORCE_LIMIT_N`].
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
        if not 1 <= len(self.waypoints_world) <= MAX_WAYPOINTS:
            raise ValueError(
                f"waypoints_world must hold 1 to at most {MAX_WAYPOINTS} waypoints, "
                f"got {len(self.waypoints_world)}"
            )
        check_world_points("waypoints_world", self.waypoints_world)
        if self.orientations_xyzw is not None:
            check_array(
                "orientations_xyzw",
                self.orientations_xyzw,
                (len(self.waypoints_world), 4),
                np.float64,
            )
            self.orientations_xyzw = unit_quaternions("orientations_xyzw", self.orientations_xyzw)
        if not MIN_SPEED_MPS <= self.speed_mps <= MAX_SPEED_MPS:  # NaN fails too
            raise ValueError(
                f"speed_mps must be in [{MIN_SPEED_MPS:g}, {MAX_SPEED_MPS:g}] m/s, "
                f"got {self.speed_mps}"
            )
        if not 0.0 < self.force_limit_N <= MAX_FORCE_LIMIT_N:  # inf would turn the guard off
            raise ValueError(
                f"force_limit_N must be in (0, {MAX_FORCE_LIMIT_N:g}] N, got {self.force_limit_N}"
            )
        _check_arm_id(self.arm_id)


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
    """A request naming an arm (stop, resume, home, state); ``"*"`` is every arm.

    Attributes:
        arm_id: which arm.
        stops_before_unix_s: ``arm/resume`` only: release only a stop that came before this
            wall-clock time (seconds since the epoch; a stop after it keeps holding the arm);
            0 releases any stop.
    """

    arm_id: str = "arm0"
    stops_before_unix_s: float = 0.0

    def __post_init__(self) -> None:
        _check_arm_id(self.arm_id)
        t = float(self.stops_before_unix_s)
        if not (math.isfinite(t) and t >= 0.0):
            raise ValueError(f"stops_before_unix_s must be finite and >= 0, got {t}")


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
    """Reload the twin's scene; ``scene_yaml`` (at most :data:`MAX_SCENE_YAML_CHARS`) replaces
    it when not empty."""

    scene_yaml: str = ""

    def __post_init__(self) -> None:
        if len(self.scene_yaml) > MAX_SCENE_YAML_CHARS:
            raise ValueError(
                f"scene_yaml must be at most {MAX_SCENE_YAML_CHARS} characters, "
                f"got {len(self.scene_yaml)}"
            )


@message(version=1)
@dataclass
class TreeSnapshot:
    """The running tree's state at one tick (JSON-like ``data``, see behaviours.recorder)."""

    tick: int
    data: dict[str, Any]
    stamp_s: float = 0.0
