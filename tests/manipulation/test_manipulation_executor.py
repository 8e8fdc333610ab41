"""Executor: stage order, contact handling, refusal before motion, failures."""

from __future__ import annotations

import dataclasses

import manip_scene
import numpy as np

from bus.errors import RequestTimeout
from bus.messages import CartesianMove, MoveOutcome, MoveStatus, Wrench
from manipulation.executor import ExecStatus, execute_plan
from manipulation.planner import PushPlan, PushTarget, Stage, plan_push

WS = manip_scene.table()


def plan() -> PushPlan:
    target = PushTarget.from_centroid(np.array([0.45, 0.2, 0.04]), np.array([0.06, 0.06, 0.08]))
    return plan_push(target, [manip_scene.arm()], WS, manip_scene.camera())


class ScriptedArm:
    """Reaches every waypoint, except for scripted outcomes at given move indices."""

    def __init__(self, script: dict[int, MoveStatus] | None = None) -> None:
        self.script = script or {}
        self.moves: list[CartesianMove] = []
        self.homes = 0

    def move(self, request: CartesianMove) -> MoveOutcome:
        i = len(self.moves)
        self.moves.append(request)
        T = np.eye(4)
        T[:3, 3] = request.waypoints_world[-1]
        status = self.script.get(i, MoveStatus.REACHED)
        if status is MoveStatus.CONTACT:
            T[2, 3] += 0.03  # stopped above the target height
            wrench = Wrench(np.array([0.0, 0.0, 9.5]), np.zeros(3))
            return MoveOutcome(status, "contact: |F| 9.5 N", wrench, T, 0, 9.5)
        if status is MoveStatus.FAILED:
            return MoveOutcome(status, "joint limit", None, T, 0)
        return MoveOutcome(status, "", Wrench.zero(), T, len(request.waypoints_world))

    def home(self) -> MoveOutcome:
        self.homes += 1
        return MoveOutcome(MoveStatus.REACHED)


def test_full_push_runs_every_stage_in_order() -> None:
    p = plan()
    arm = ScriptedArm()
    report = execute_plan(p, WS, arm.move, arm.home)
    assert report.status is ExecStatus.PUSHED
    sent = [m for m in p.moves if m.move is not None]
    assert arm.moves == [m.move for m in sent]
    assert [s for s, _ in report.outcomes] == [m.stage for m in p.moves]


def test_contact_while_lowering_stops_before_the_push() -> None:
    p = plan()
    arm = ScriptedArm({1: MoveStatus.CONTACT})  # move 0 approach, move 1 lower
    report = execute_plan(p, WS, arm.move, arm.home)
    assert report.status is ExecStatus.CONTACT
    assert report.stage is Stage.LOWER
    assert report.wrench is not None and report.wrench.force_magnitude_N == 9.5
    assert "9.5 N" in report.reason
    push_move = next(m.move for m in p.moves if m.stage is Stage.PUSH)
    assert push_move is not None
    assert all(not np.array_equal(m.waypoints_world, push_move.waypoints_world) for m in arm.moves)
    # after the stop: straight up to the safe height, then home
    lift = arm.moves[2]
    assert lift.waypoints_world[0, 2] == p.safe_z_m and not lift.guarded
    assert arm.homes == 1 and report.recovered
    for m in arm.moves:
        assert WS.check_move(m) is None


def test_contact_during_the_push_is_reported_with_its_stage() -> None:
    arm = ScriptedArm({2: MoveStatus.CONTACT})
    report = execute_plan(plan(), WS, arm.move, arm.home)
    assert report.status is ExecStatus.CONTACT and report.stage is Stage.PUSH


def test_wrench_from_the_sensor_when_the_outcome_has_none() -> None:
    def move(req: CartesianMove) -> MoveOutcome:
        return MoveOutcome(MoveStatus.CONTACT, "bump")

    reading = Wrench(np.array([3.0, 4.0, 0.0]), np.zeros(3))
    report = execute_plan(plan(), WS, move, None, lambda: reading)
    assert report.status is ExecStatus.CONTACT and report.stage is Stage.APPROACH
    assert report.wrench is reading and "5.0 N" in report.reason


def test_plan_outside_the_workspace_is_refused_before_any_motion() -> None:
    p = plan()
    bad = dataclasses.replace(
        p.moves[2].move,
        waypoints_world=np.array([[1.5, 0.0, 0.05]]),  # type: ignore[type-var]
    )
    moves = list(p.moves)
    moves[2] = dataclasses.replace(moves[2], move=bad)
    arm = ScriptedArm()
    report = execute_plan(dataclasses.replace(p, moves=tuple(moves)), WS, arm.move, arm.home)
    assert report.status is ExecStatus.UNREACHABLE
    assert "outside the workspace" in report.reason and report.stage is None
    assert arm.moves == [] and arm.homes == 0


def test_failed_move_and_transport_errors_are_failures_with_reasons() -> None:
    arm = ScriptedArm({0: MoveStatus.FAILED, 1: MoveStatus.FAILED})
    report = execute_plan(plan(), WS, arm.move, arm.home)
    assert report.status is ExecStatus.FAILED and "joint limit" in report.reason
    # approach, home, approach again, recovery lift, home
    assert report.stage is Stage.APPROACH and len(arm.moves) == 3 and arm.homes == 2

    def timeout(req: CartesianMove) -> MoveOutcome:
        raise RequestTimeout("arm/move: no reply within 30 s")

    report = execute_plan(plan(), WS, timeout)
    assert report.status is ExecStatus.FAILED and "no reply" in report.reason


def test_home_retreat_without_a_home_callable_fails_clearly() -> None:
    p = plan()
    moves = tuple(
        dataclasses.replace(m, move=None) if m.stage is Stage.RETREAT else m for m in p.moves
    )
    arm = ScriptedArm()
    report = execute_plan(dataclasses.replace(p, moves=moves), WS, arm.move, None)
    assert report.status is ExecStatus.FAILED and report.stage is Stage.RETREAT
    assert "home" in report.reason
    report = execute_plan(dataclasses.replace(p, moves=moves), WS, arm.move, arm.home)
    assert report.status is ExecStatus.PUSHED and arm.homes == 1


def test_executor_statuses_match_the_bus_push_statuses() -> None:
    from bus.manipulation_msgs import PushStatus

    assert {s.value for s in ExecStatus} == {s.value for s in PushStatus}


def test_a_failed_approach_is_tried_again_from_home() -> None:
    p = plan()
    arm = ScriptedArm({0: MoveStatus.FAILED})
    report = execute_plan(p, WS, arm.move, arm.home)
    assert report.status is ExecStatus.PUSHED and arm.homes == 1
    assert arm.moves[1] is arm.moves[0]  # the same approach, sent again after going home
    assert [s for s, _ in report.outcomes][:3] == [Stage.APPROACH, Stage.RETREAT, Stage.APPROACH]
    no_home = execute_plan(p, WS, ScriptedArm({0: MoveStatus.FAILED}).move, None)
    assert no_home.status is ExecStatus.FAILED and no_home.stage is Stage.APPROACH


def test_a_failed_retreat_falls_back_to_home() -> None:
    p = plan()
    retreat_index = sum(1 for m in p.moves if m.move is not None) - 1
    assert p.moves[-1].move is not None
    arm = ScriptedArm({retreat_index: MoveStatus.FAILED})
    report = execute_plan(p, WS, arm.move, arm.home)
    assert report.status is ExecStatus.PUSHED and arm.homes == 1
    no_home = execute_plan(p, WS, ScriptedArm({retreat_index: MoveStatus.FAILED}).move, None)
    assert no_home.status is ExecStatus.FAILED and no_home.stage is Stage.RETREAT


def test_a_stopped_move_ends_the_push_in_every_stage_with_nothing_sent_after() -> None:
    p = plan()
    sent = [m for m in p.moves if m.move is not None]
    for i, pm in enumerate(sent):
        arm = ScriptedArm({i: MoveStatus.STOPPED})
        report = execute_plan(p, WS, arm.move, arm.home)
        assert report.status is ExecStatus.STOPPED, pm.stage
        assert report.stage is pm.stage
        assert len(arm.moves) == i + 1 and arm.homes == 0  # no retry, no lift, no home


def test_an_approach_that_failed_is_not_retried_once_the_arm_is_stopped() -> None:
    p = plan()
    arm = ScriptedArm({0: MoveStatus.FAILED})

    def stopped_home() -> MoveOutcome:
        arm.homes += 1
        return MoveOutcome(MoveStatus.STOPPED, "the arm is stopped")

    report = execute_plan(p, WS, arm.move, stopped_home)
    assert report.status is ExecStatus.STOPPED and report.stage is Stage.APPROACH
    assert len(arm.moves) == 1 and arm.homes == 1
    assert "joint limit" in report.reason


def test_a_move_that_got_no_answer_fails_the_push_and_the_hand_still_recovers() -> None:
    """A time-out or a lost driver reply is a failure, not a stop: the approach is not tried
    again from home (the arm never said its path is blocked), and the hand is lifted and sent
    home as after any failure."""
    arm = ScriptedArm()
    sent: list[CartesianMove] = []

    def first_times_out(req: CartesianMove) -> MoveOutcome:
        sent.append(req)
        if len(sent) == 1:
            raise RequestTimeout("arm/move: no reply within 30 s")
        return arm.move(req)

    report = execute_plan(plan(), WS, first_times_out, arm.home)
    assert report.status is ExecStatus.FAILED and report.stage is Stage.APPROACH
    assert report.unanswered and "no reply" in report.reason
    # (where the hand is is unknown: no lift; home)
    assert [s for s, _ in report.outcomes] == [Stage.APPROACH, Stage.RETREAT]
    assert arm.homes == 1 and report.recovered
    # a failure the arm reported is tried again from home, and is not "unanswered"
    answered = execute_plan(plan(), WS, ScriptedArm({0: MoveStatus.FAILED}).move, arm.home)
    assert answered.status is ExecStatus.PUSHED and not answered.unanswered


def test_a_failure_in_every_stage_is_failed_never_stopped() -> None:
    """Whatever stage the arm fails in (its IK, its own time-out), the push ends FAILED; the
    hand recovers; only a STOPPED move makes a stopped push."""
    p = plan()
    n = sum(1 for m in p.moves if m.move is not None)
    for i in range(n):
        arm = ScriptedArm({j: MoveStatus.FAILED for j in range(i, i + 3)})
        report = execute_plan(p, WS, arm.move, arm.home)
        assert report.status in (ExecStatus.FAILED, ExecStatus.PUSHED), i
        assert report.status is not ExecStatus.STOPPED
