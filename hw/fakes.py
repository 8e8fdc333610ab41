"""In-memory devices that honour the hw interfaces, shipped for tests and dry runs.

They behave like simple devices, not like mocks: the fake arm moves its end effector along
the waypoints at the requested speed (in simulated time), refuses waypoints outside its
workspace before moving, and a guarded move stops on contact with a virtual surface, where
the fake force-torque sensor then reads the contact force.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence

import numpy as np

from bus.messages import ArmState, CartesianMove, MoveOutcome, MoveStatus, RgbdFrame, Wrench
from hw.interfaces import look_at_target


def synthetic_frame(
    width: int = 64, height: int = 48, seed: int = 0, stamp_s: float | None = None
) -> RgbdFrame:
    """A small frame of a table plane at 1 m with two coloured boxes, labels 1 and 2."""
    rng = np.random.default_rng(seed)
    f = 0.8 * width
    K = np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1]], np.float64)
    depth = np.full((height, width), 1.0, np.float32)
    rgb = np.full((height, width, 3), 200, np.uint8)
    labels = np.zeros((height, width), np.int32)
    boxes = [((0.3, 0.45, 0.3, 0.7), (200, 30, 30)), ((0.55, 0.75, 0.35, 0.65), (30, 60, 200))]
    for i, ((x0, x1, y0, y1), colour) in enumerate(boxes, start=1):
        sl = (slice(int(y0 * height), int(y1 * height)), slice(int(x0 * width), int(x1 * width)))
        depth[sl] = 0.9
        rgb[sl] = colour
        labels[sl] = i
    noise = rng.integers(-5, 6, rgb.shape)
    rgb = np.clip(rgb.astype(int) + noise, 0, 255).astype(np.uint8)
    return RgbdFrame(
        rgb, depth, K, np.eye(4), time.time() if stamp_s is None else stamp_s, labels, "fake"
    )


class FakeHead:
    """A head that serves given frames in turn (or a synthetic one)."""

    def __init__(self, frames: Sequence[RgbdFrame] | None = None) -> None:
        self.frames = list(frames) if frames else [synthetic_frame()]
        self.target_world = np.array([0.5, 0.0, 0.0])
        self.captures = 0

    def capture(self) -> RgbdFrame:
        """The next frame, stamped now."""
        f = self.frames[self.captures % len(self.frames)]
        self.captures += 1
        return RgbdFrame(f.rgb, f.depth, f.K, f.T_world_cam, time.time(), f.labels, f.frame_id)

    def look_at(self, target_world: np.ndarray) -> None:
        """Remember the target (checked as every head checks it)."""
        self.target_world = look_at_target(target_world)

    def __enter__(self) -> FakeHead:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


class FakeForceTorque:
    """A sensor whose raw reading is set by the fake arm (or a test); bias subtracts it."""

    def __init__(self) -> None:
        self.raw_force_N = np.zeros(3)
        self.raw_torque_Nm = np.zeros(3)
        self._bias_f = np.zeros(3)
        self._bias_t = np.zeros(3)
        self._lock = threading.Lock()

    def set_raw(self, force_N: np.ndarray, torque_Nm: np.ndarray | None = None) -> None:
        """Set what the sensor measures (before bias)."""
        with self._lock:
            self.raw_force_N = np.asarray(force_N, np.float64).copy()
            self.raw_torque_Nm = (
                np.zeros(3) if torque_Nm is None else np.asarray(torque_Nm, np.float64).copy()
            )

    def read(self) -> Wrench:
        """The latest wrench, bias removed."""
        with self._lock:
            return Wrench(
                self.raw_force_N - self._bias_f, self.raw_torque_Nm - self._bias_t, time.time()
            )

    def bias(self) -> None:
        """Take the current reading as zero."""
        with self._lock:
            self._bias_f = self.raw_force_N.copy()
            self._bias_t = self.raw_torque_Nm.copy()

    def __enter__(self) -> FakeForceTorque:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


class FakeArm:
    """A kinematic arm: straight-line Cartesian moves in simulated time.

    Args:
        workspace_min, workspace_max: (3,) metres; waypoints outside are refused.
        contact_z: a virtual surface; a guarded move that goes below it stops there.
        contact_stiffness_N_per_m: force per metre of penetration on the sensor.
        (:meth:`contact_force` is the contact model: a subclass overrides it for other
        obstacles.)
        ft: the sensor that reads contact forces.
        time_scale: simulated seconds per wall second (moves sleep ``duration / time_scale``).
    """

    def __init__(
        self,
        arm_id: str = "arm0",
        workspace_min: Sequence[float] = (0.2, -0.5, 0.0),
        workspace_max: Sequence[float] = (0.9, 0.5, 0.8),
        home_world: Sequence[float] = (0.3, 0.0, 0.6),
        contact_z: float | None = None,
        contact_stiffness_N_per_m: float = 2000.0,
        ft: FakeForceTorque | None = None,
        time_scale: float = 50.0,
    ) -> None:
        self._arm_id = arm_id
        self.lo = np.asarray(workspace_min, np.float64)
        self.hi = np.asarray(workspace_max, np.float64)
        self.home_world = np.asarray(home_world, np.float64)
        self.position = self.home_world.copy()
        self.contact_z = contact_z
        self.stiffness = contact_stiffness_N_per_m
        self.ft = ft or FakeForceTorque()
        self.time_scale = time_scale
        self.moves: list[CartesianMove] = []
        self._stop = threading.Event()
        self._moving = False
        self._lock = threading.Lock()

    @property
    def arm_id(self) -> str:
        """The arm's name."""
        return self._arm_id

    def _pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # gripper pointing down
        T[:3, 3] = self.position
        return T

    def state(self) -> ArmState:
        """Joint positions (a 3-dof Cartesian stand-in) and the end-effector pose."""
        with self._lock:
            return ArmState(
                self.position.copy(), self._pose(), self._moving, self._arm_id, time.time()
            )

    def stop(self) -> None:
        """Stop the current move."""
        self._stop.set()

    def home(self) -> MoveOutcome:
        """Move to the home position."""
        return self.move(CartesianMove(self.home_world[None, :].copy(), speed_mps=0.5))

    def move(self, request: CartesianMove) -> MoveOutcome:
        """Move along the waypoints; see the class docstring."""
        wp = request.waypoints_world
        outside = np.any((wp < self.lo - 1e-9) | (wp > self.hi + 1e-9), axis=1)
        if outside.any():
            i = int(np.argmax(outside))
            return MoveOutcome(
                MoveStatus.FAILED,
                f"waypoint {i} {wp[i].round(3).tolist()} is outside the workspace",
                self.ft.read(),
                self._pose(),
                0,
            )
        self.moves.append(request)
        self._stop.clear()
        self._moving = True
        peak = 0.0
        dt = 0.005
        try:
            for i, target in enumerate(wp):
                while True:
                    if self._stop.is_set():
                        return MoveOutcome(
                            MoveStatus.STOPPED, "stopped", self.ft.read(), self._pose(), i, peak
                        )
                    delta = target - self.position
                    dist = float(np.linalg.norm(delta))
                    step = request.speed_mps * dt
                    with self._lock:
                        self.position = (
                            target.copy() if dist <= step else (self.position + delta / dist * step)
                        )
                    force = self.contact_force(self.position.copy())
                    self.ft.set_raw(force)
                    wrench = self.ft.read()
                    peak = max(peak, wrench.force_magnitude_N)
                    if request.guarded and wrench.force_magnitude_N > request.force_limit_N:
                        return MoveOutcome(
                            MoveStatus.CONTACT,
                            f"contact: |F| {wrench.force_magnitude_N:.1f} N",
                            wrench,
                            self._pose(),
                            i,
                            peak,
                        )
                    time.sleep(dt / self.time_scale)
                    if dist <= step:
                        break
            return MoveOutcome(MoveStatus.REACHED, "", self.ft.read(), self._pose(), len(wp), peak)
        finally:
            self._moving = False

    def contact_force(self, position_world: np.ndarray) -> np.ndarray:
        """(3,) force in newtons, world frame, on the hand at ``position_world`` (3,) metres:
        the surface at ``contact_z`` pushing up in proportion to the depth below it."""
        if self.contact_z is None or position_world[2] >= self.contact_z:
            return np.zeros(3)
        return np.array([0.0, 0.0, self.stiffness * (self.contact_z - position_world[2])])

    def __enter__(self) -> FakeArm:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
