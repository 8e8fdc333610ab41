"""The push retry policy: central points, refusals, contacts, repeats, the memory of pushes."""

from __future__ import annotations

from typing import Any

import manip_scene as ms
import numpy as np
import pytest

from bus.errors import InputError
from bus.messages import MoveOutcome, MoveStatus
from manipulation import retry
from manipulation.executor import ExecReport, ExecStatus
from manipulation.planner import PushConfig, PushPlan, PushRefusedError, PushTarget, Stage
from manipulation.retry import (
    PushAsk,
    PushMemory,
    PushResult,
    RetryConfig,
    push_with_retries,
    standing_target,
)

BOX = np.array([[0.5, 0.0, 0.0], [0.55, 0.05, 0.08]])


def _target() -> PushTarget:
    return standing_target(BOX, 0.0)


class _Planner:
    """A fake ``plan_push``: records each try's settings, refuses the first ``refuse``."""

    def __init__(self, refuse: int = 0, beyond_reach: bool = False) -> None:
        self.cfgs: list[PushConfig] = []
        self.refuse = refuse
        self.beyond_reach = beyond_reach

    def __call__(self, target: Any, arms: Any, ws: Any, cam: Any, cfg: PushConfig, obs: Any) -> Any:
        self.cfgs.append(cfg)
        if len(self.cfgs) <= self.refuse:
            raise PushRefusedError("no arm reaches it", beyond_reach=self.beyond_reach)
        k = len(self.cfgs)
        d = np.array([np.cos(k), np.sin(k), 0.0]) * cfg.push_distance_m
        return PushPlan("arm0", (), d, d, safe_z_m=0.3, deviation_rad=0.0, limit_margin=0.5)


def _executor(*statuses: ExecStatus) -> tuple[list[Any], Any]:
    done: list[Any] = []

    def execute(plan: Any) -> ExecReport:
        status = statuses[min(len(done), len(statuses) - 1)]
        done.append(plan)
        hit = MoveOutcome(MoveStatus.CONTACT, "contact", T_world_ee=np.eye(4))
        outcomes = ((Stage.LOWER, hit),) if status is ExecStatus.CONTACT else ()
        stage = Stage.LOWER if status is ExecStatus.CONTACT else Stage.PUSH
        return ExecReport(status, status.value, stage, None, outcomes, True)

    return done, execute


def _push(
    monkeypatch: pytest.MonkeyPatch, planner: _Planner, ask: PushAsk, *statuses: ExecStatus
) -> tuple[PushResult, list[Any]]:
    monkeypatch.setattr(retry, "plan_push", planner)
    done, execute = _executor(*statuses)
    out = push_with_retries(
        _target(),
        ms.table(),
        None,
        None,
        PushConfig(push_distance_m=0.15),
        ask,
        RetryConfig(),
        lambda: [ms.arm()],
        execute,
    )
    return out, done


def test_a_push_heads_for_the_central_point_of_its_index_and_keeps_the_object_pushable(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    planner = _Planner()
    out, done = _push(monkeypatch, planner, PushAsk(push_index=1), ExecStatus.PUSHED)
    assert out.status is ExecStatus.PUSHED and out.reason == "pushed" and len(done) == 1
    cfg = planner.cfgs[0]
    np.testing.assert_allclose(cfg.central_point_world, [0.6, 0.15, 0.0])
    assert cfg.keep_pushable and cfg.avoid_directions_world == ()
    assert cfg.tip_height_fraction == PushConfig().tip_height_fraction  # not a repeat
    assert len(out.planned_directions) == 1 and out.tried_directions == out.planned_directions
    # the caller's own central point comes first; the last push need not keep it pushable
    planner = _Planner()
    own = np.array([0.7, -0.2, 0.0])
    ask = PushAsk(push_index=0, keep_pushable=False, central_point_world=own)
    _push(monkeypatch, planner, ask, ExecStatus.PUSHED)
    np.testing.assert_allclose(planner.cfgs[0].central_point_world, own)
    assert not planner.cfgs[0].keep_pushable


def test_a_refused_push_tries_the_next_central_point_and_every_refusal_is_unreachable(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    planner = _Planner(refuse=1)
    out, done = _push(monkeypatch, planner, PushAsk(push_index=3), ExecStatus.PUSHED)
    assert out.status is ExecStatus.PUSHED and out.reason == "pushed (try 2)" and len(done) == 1
    centres = [c.central_point_world[:2].tolist() for c in planner.cfgs]  # type: ignore[index]
    assert centres == [[0.5, 0.0], [0.6, 0.0]]  # (3 + i) mod 4
    planner = _Planner(refuse=9, beyond_reach=True)
    out, done = _push(monkeypatch, planner, PushAsk(), ExecStatus.PUSHED)
    assert out.status is ExecStatus.UNREACHABLE and out.beyond_reach and not done
    assert out.tries == 3 and not out.planned_directions
    # the same refusal three times is said once, and counted
    assert out.reason.count("refused") == 1 and out.reason.endswith("(and 2 more like it)")


def test_a_contact_plans_again_from_another_side_and_a_failure_or_stop_ends_the_push(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    planner = _Planner()
    out, done = _push(monkeypatch, planner, PushAsk(), ExecStatus.CONTACT, ExecStatus.PUSHED)
    assert out.status is ExecStatus.PUSHED and out.reason == "pushed (try 2)" and len(done) == 2
    first = out.planned_directions[0]
    assert planner.cfgs[1].avoid_directions_world == (first,)
    for end in (ExecStatus.FAILED, ExecStatus.STOPPED):
        planner = _Planner()
        out, done = _push(monkeypatch, planner, PushAsk(), end, ExecStatus.PUSHED)
        assert out.status is end and len(done) == 1
        assert out.reason == end.value  # said once (was "stopped: stopped")


def test_a_repeat_avoids_the_directions_tried_and_lowers_the_finger_tips(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    planner = _Planner()
    tried = ((1.0, 0.0),)
    ask = PushAsk(push_index=1, repeat=True, avoid_directions_world=tried)
    out, _ = _push(monkeypatch, planner, ask, ExecStatus.PUSHED)
    cfg = planner.cfgs[0]
    assert cfg.avoid_directions_world == tried
    assert cfg.tip_height_fraction == RetryConfig().repeat_tip_height_fraction
    assert cfg.tip_engagement_m == RetryConfig().repeat_tip_engagement_m
    assert cfg.raised_push_heights_m == ()
    assert out.tried_directions == (tried[0], out.planned_directions[0])
    # directions to avoid are only for a repeat
    planner = _Planner()
    _push(
        monkeypatch, planner, PushAsk(push_index=1, avoid_directions_world=tried), ExecStatus.PUSHED
    )
    assert planner.cfgs[0].avoid_directions_world == ()


def test_the_memory_makes_a_push_of_the_same_points_a_repeat() -> None:
    pts = BOX.copy()
    memory = PushMemory()
    assert not memory.ask(pts, 0).repeat
    memory.record(pts, ((0.0, 1.0),), ((0.0, 1.0),))
    ask = memory.ask(pts.copy())
    assert ask.push_index == 1 and ask.repeat and ask.avoid_directions_world == ((0.0, 1.0),)
    assert not memory.ask(pts, 0).repeat  # the first push of an object never is
    assert not memory.ask(pts + 0.01).repeat  # the tracker moved the object's points
    memory.record(pts + 0.01, (), ())  # refused: nothing ran
    ask = memory.ask(pts)
    assert ask.push_index == 2 and ask.repeat


def test_a_standing_target_reaches_down_to_the_table() -> None:
    t = standing_target(BOX, -0.01)
    np.testing.assert_allclose(t.min_world, [0.5, 0.0, -0.01])
    np.testing.assert_allclose(t.max_world, [0.55, 0.05, 0.08])
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        standing_target(np.zeros((3, 2)), 0.0)
    with pytest.raises(InputError, match="tries"):
        RetryConfig(tries=0)


def test_the_policy_pushes_a_box_on_the_planner_and_a_fake_arm() -> None:
    """The real planner: a free box is planned and pushed on the first try."""
    done, execute = _executor(ExecStatus.PUSHED)
    out = push_with_retries(
        standing_target(np.array([[0.55, -0.03, 0.0], [0.61, 0.03, 0.06]]), 0.0),
        ms.table(),
        ms.camera(),
        None,
        PushConfig(push_distance_m=0.15),
        PushAsk(central_point_world=np.array([0.45, 0.0, 0.0])),
        RetryConfig(),
        lambda: [ms.arm()],
        execute,
    )
    assert out.status is ExecStatus.PUSHED and out.plan is done[0]
    assert np.linalg.norm(out.plan.push_vector_world) == pytest.approx(0.15, abs=0.06)


def _failing(stage: Stage, recovered: bool = True, unanswered: bool = False) -> Any:
    done: list[Any] = []

    def execute(plan: Any) -> ExecReport:
        done.append(plan)
        if len(done) > 1:
            return ExecReport(ExecStatus.PUSHED, "pushed", Stage.RETREAT, None, (), True)
        return ExecReport(
            ExecStatus.FAILED, f"{stage.value} failed", stage, None, (), recovered, unanswered
        )

    return done, execute


@pytest.mark.parametrize(
    ("stage", "recovered", "unanswered", "again"),
    [
        (Stage.APPROACH, True, False, True),  # the arm's IK or path: another side
        (Stage.LOWER, True, False, True),
        (Stage.LOWER, False, False, False),  # the hand did not get back up
        (Stage.APPROACH, True, True, False),  # no answer (a time-out): not again
        (Stage.PUSH, True, False, False),  # the object may have moved
        (Stage.LIFT, True, False, False),
    ],
)
def test_a_failure_before_the_push_is_tried_again_from_another_side(
    monkeypatch: pytest.MonkeyPatch, stage: Stage, recovered: bool, unanswered: bool, again: bool
) -> None:
    planner = _Planner()
    monkeypatch.setattr(retry, "plan_push", planner)
    done, execute = _failing(stage, recovered, unanswered)
    out = push_with_retries(
        _target(),
        ms.table(),
        None,
        None,
        PushConfig(push_distance_m=0.15),
        PushAsk(),
        RetryConfig(),
        lambda: [ms.arm()],
        execute,
    )
    if again:
        assert out.status is ExecStatus.PUSHED and out.reason == "pushed (try 2)"
        assert planner.cfgs[1].avoid_directions_world == (out.planned_directions[0],)
    else:
        assert out.status is ExecStatus.FAILED and len(done) == 1


def test_every_try_turns_from_the_directions_of_an_open_hypothesis(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The directions to turn from (a segment that moved with another under one direction)
    reach the planner on every try, the one after a contact too, repeat or not."""
    planner = _Planner()
    turn = ((0.0, 1.0),)
    ask = PushAsk(push_index=1, turn_from_world=turn)
    _push(monkeypatch, planner, ask, ExecStatus.CONTACT, ExecStatus.PUSHED)
    assert len(planner.cfgs) == 2 and all(c.turn_from_world == turn for c in planner.cfgs)
    planner = _Planner()
    _push(monkeypatch, planner, PushAsk(push_index=1), ExecStatus.PUSHED)
    assert planner.cfgs[0].turn_from_world == ()


def test_the_service_reads_the_directions_to_turn_from_off_the_request() -> None:
    from bus.manipulation_msgs import PushRequest
    from manipulation.service import ManipulationServiceConfig, _request_to_problem

    lo, hi = np.array([0.25, -0.5, 0.0]), np.array([0.95, 0.5, 0.5])
    req = PushRequest(lo, hi, target_points_world=BOX, turn_from_world=np.array([[0.0, 1.0]]))
    ask = _request_to_problem(req, ManipulationServiceConfig())[-1]
    assert ask.turn_from_world == ((0.0, 1.0),)
    req = PushRequest(lo, hi, target_points_world=BOX)
    assert _request_to_problem(req, ManipulationServiceConfig())[-1].turn_from_world == ()
