"""Device interfaces: what every head, arm and force-torque sensor offers.

Real drivers, the pybullet twin and the fakes in :mod:`hw.fakes` all implement these. They are
structural (``typing.Protocol``): a class needs the methods, not a base class.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from bus.errors import InputError
from bus.messages import (
    ArmState,
    CartesianMove,
    MoveOutcome,
    RgbdFrame,
    Wrench,
    check_look_at_target,
)


def look_at_target(target_world: Any) -> np.ndarray:
    """A :meth:`Head.look_at` target as a new (3,) float64 array, metres, world frame.

    Every head checks its target with this, fixed ones too, so a caller's bad target fails
    the same way whatever the head (and as ``head/look_at`` refuses it on the bus).

    Raises:
        InputError: it is not 3 finite numbers within
            :data:`bus.messages.MAX_WORLD_COORD_M` of the world origin on each axis.
    """
    try:
        return check_look_at_target(target_world)
    except ValueError as exc:
        raise InputError(f"look_at {exc}") from exc


@runtime_checkable
class Head(Protocol):
    """A camera head that returns RGB-D frames in the world frame."""

    def capture(self) -> RgbdFrame:
        """Take one frame (ground-truth labels included where the head has them).

        Raises:
            bus.errors.DeviceError: the device does not answer.
        """
        ...

    def look_at(self, target_world: np.ndarray) -> None:
        """Point the head at ``target_world`` (3,) metres, world frame.

        Raises:
            bus.errors.InputError: the target is not finite or metres away
                (:func:`look_at_target`), or is one this head cannot aim at.
        """
        ...


@runtime_checkable
class Arm(Protocol):
    """An arm with Cartesian moves, guarded against contact by a force-torque sensor."""

    @property
    def arm_id(self) -> str:
        """The arm's name on the bus."""
        ...

    def state(self) -> ArmState:
        """The current joint positions and end-effector pose."""
        ...

    def move(self, request: CartesianMove) -> MoveOutcome:
        """Execute a Cartesian move to the end; guarded moves stop on contact.

        A move that cannot be executed (out of reach, outside the workspace) returns
        ``MoveStatus.FAILED`` with a reason before the arm moves.
        """
        ...

    def stop(self) -> None:
        """Stop any motion now (safe to call from another thread)."""
        ...

    def home(self) -> MoveOutcome:
        """Move to the home pose, out of the camera's view."""
        ...


@runtime_checkable
class ForceTorque(Protocol):
    """A six-axis force-torque sensor."""

    def read(self) -> Wrench:
        """The latest wrench, bias removed."""
        ...

    def bias(self) -> None:
        """Take the current reading as zero."""
        ...
