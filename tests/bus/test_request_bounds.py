"""Requests out of physical bounds are refused at decode, as a CodecError (an error reply)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from bus.codec import decode, encode
from bus.errors import CodecError
from bus.messages import (
    MAX_FORCE_LIMIT_N,
    MAX_SCENE_YAML_CHARS,
    MAX_SPEED_MPS,
    MAX_WAYPOINTS,
    ArmRequest,
    CartesianMove,
    LookAtRequest,
    ResetRequest,
    check_look_at_target,
)


def _move(**changes: Any) -> CartesianMove:
    """A valid move with ``changes`` forced in after construction (as a peer could send)."""
    move = CartesianMove(np.array([[0.5, 0.0, 0.8]]))
    for name, value in changes.items():
        setattr(move, name, value)
    return move


def _decode_fails(msg: Any, match: str) -> None:
    with pytest.raises(CodecError, match=match):
        decode(encode(msg), type(msg))


def test_a_valid_move_round_trips() -> None:
    move = CartesianMove(
        np.array([[0.5, 0.0, 0.8], [0.6, 0.1, 0.8]]),
        orientations_xyzw=np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]),
        speed_mps=MAX_SPEED_MPS,
        force_limit_N=MAX_FORCE_LIMIT_N,
        guarded=True,
    )
    back = decode(encode(move), CartesianMove)
    np.testing.assert_array_equal(back.waypoints_world, move.waypoints_world)
    assert back.speed_mps == MAX_SPEED_MPS and back.force_limit_N == MAX_FORCE_LIMIT_N


@pytest.mark.parametrize("limit", [float("inf"), float("nan"), -1.0, 0.0, 1e6])
def test_a_force_limit_that_would_switch_the_guard_off_is_refused(limit: float) -> None:
    _decode_fails(_move(force_limit_N=limit, guarded=True), "force_limit_N")


@pytest.mark.parametrize("speed", [100.0, float("inf"), float("nan"), 0.0, -0.1, 1e-9])
def test_a_speed_out_of_bounds_is_refused(speed: float) -> None:
    _decode_fails(_move(speed_mps=speed), "speed_mps")


def test_too_many_waypoints_are_refused() -> None:
    wps = np.tile([0.5, 0.0, 0.8], (2000, 1))
    _decode_fails(_move(waypoints_world=wps), f"at most {MAX_WAYPOINTS} waypoints")
    assert len(CartesianMove(wps[:MAX_WAYPOINTS]).waypoints_world) == MAX_WAYPOINTS


@pytest.mark.parametrize("value", [np.nan, np.inf, 1e308, -1e308, 550.0])
def test_waypoints_not_finite_or_metres_away_are_refused(value: float) -> None:
    _decode_fails(_move(waypoints_world=np.array([[0.5, value, 0.8]])), "waypoints_world")


def test_orientations_are_normalised_and_zero_or_nan_ones_refused() -> None:
    move = CartesianMove(
        np.array([[0.5, 0.0, 0.8]]), orientations_xyzw=np.array([[0.0, 0.0, 0.0, 2.0]])
    )
    np.testing.assert_allclose(move.orientations_xyzw, [[0.0, 0.0, 0.0, 1.0]])
    huge = CartesianMove(
        np.array([[0.5, 0.0, 0.8]]), orientations_xyzw=np.array([[1e308, 0.0, 0.0, 1e308]])
    )
    np.testing.assert_allclose(huge.orientations_xyzw, [[2**-0.5, 0.0, 0.0, 2**-0.5]])
    for bad in ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1e-9, 0.0], [np.nan, 0.0, 0.0, 1.0]):
        _decode_fails(_move(orientations_xyzw=np.array([bad])), "orientations_xyzw")


@pytest.mark.parametrize("value", [1e308, -1e308, np.nan, np.inf, 20.0])
def test_look_at_targets_not_finite_or_far_are_refused(value: float) -> None:
    req = LookAtRequest(np.array([0.5, 0.0, 0.6]))
    req.target_world = np.array([value, 0.0, 0.6])
    _decode_fails(req, "target_world")
    with pytest.raises(ValueError, match="target_world"):
        check_look_at_target([value, 0.0, 0.6])


def test_check_look_at_target_takes_any_sequence_of_three_numbers() -> None:
    t = check_look_at_target([0.5, 0, 0.6])
    assert t.dtype == np.float64 and t.tolist() == [0.5, 0.0, 0.6]
    for bad in ([0.5, 0.6], "abc", [[0.5, 0.0, 0.6]], None):
        with pytest.raises(ValueError, match="target_world"):
            check_look_at_target(bad)


def test_arm_ids_and_scene_texts_are_bounded() -> None:
    arm = ArmRequest()
    arm.arm_id = "a" * 10_000
    _decode_fails(arm, "arm_id")
    _decode_fails(_move(arm_id="a" * 10_000), "arm_id")
    assert decode(encode(ArmRequest("*")), ArmRequest).arm_id == "*"
    reset = ResetRequest()
    reset.scene_yaml = "#" * (MAX_SCENE_YAML_CHARS + 1)
    _decode_fails(reset, "scene_yaml")
