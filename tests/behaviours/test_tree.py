"""The tree: its shape (golden), the ask-or-push policy, and whole runs against fake services."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import py_trees
import pytest
from bh_fakes import FakeWorld, publish_wrench, run_board, serve_world

from behaviours import blackboard as bbk
from behaviours import steps
from behaviours.config import AppConfig, BudgetConfig, PolicyConfig, TimeoutConfig
from behaviours.leaves import StepFailed
from behaviours.recorder import load_run
from behaviours.trees import create_root
from behaviours.wiring import run_tree
from bus.acts import ActKind, DialogAct
from bus.errors import ConfigError
from bus.keys import Node
from bus.node import NodeHandle
from bus.perception_msgs import SegmentRequest
from hw.fakes import synthetic_frame

HERE = Path(__file__).parent


pytestmark = pytest.mark.usefixtures("clean_blackboard")


def test_tree_shape_is_pinned() -> None:
    golden = (HERE / "golden_tree.txt").read_text(encoding="utf-8")
    assert py_trees.display.ascii_tree(create_root()) == golden


def test_every_node_has_a_human_name_and_builds_without_a_bus() -> None:
    root = create_root(AppConfig(person=True))
    names = [n.name for n in root.iterate()]
    assert all(n == "interseg" or n[0].isupper() for n in names), names
    assert "Ask or push" in names and "While no unexpected wrench" in names


# ------------------------------------------------------------------------------ policy


def test_ask_only_with_a_person_and_a_doubtful_enough_segment() -> None:
    policy = PolicyConfig(ask_above=0.6)
    bb = run_board(AppConfig(person=False, policy=policy), TARGET=1, RANKING=[(1, 0.9)])
    assert steps.can_ask(bb) == (False, "nobody to ask")
    bb = run_board(AppConfig(person=True, policy=policy), TARGET=1, RANKING=[(1, 0.9)])
    assert steps.can_ask(bb)[0]
    bb = run_board(AppConfig(person=True, policy=policy), TARGET=1, RANKING=[(1, 0.55)])
    ok, why = steps.can_ask(bb)
    assert not ok and "0.55 < 0.60" in why


def test_push_needs_budget_and_doubt() -> None:
    cfg = AppConfig(budget=BudgetConfig(max_pushes=2), policy=PolicyConfig(push_above=0.5))
    bb = run_board(cfg, TARGET=2, RANKING=[(2, 0.7)])
    assert steps.can_push(bb)[0]
    bb.set(bbk.PUSHES, 2, overwrite=True)
    ok, why = steps.can_push(bb)
    assert not ok and "budget spent" in why
    # a segment the ranker is sure of is not worth a push only when the ranker is trusted
    bb = run_board(cfg, TARGET=2, RANKING=[(2, 0.3)], RANKER_TRUSTED=True)
    assert not steps.can_push(bb)[0]
    bb = run_board(cfg, TARGET=2, RANKING=[(2, 0.3)], RANKER_TRUSTED=False)
    assert steps.can_push(bb)[0]


def test_a_run_that_may_not_push_says_so_not_a_zero_budget() -> None:
    """A replay (``session --replay``: no arm) runs with ``max_pushes=0``: its tree says
    "no pushes", not "≤ 0 pushes", and why no push is tried."""
    bb = py_trees.blackboard.Client(name="test")
    for k in bbk.ALL_KEYS:
        bb.register_key(k, access=py_trees.common.Access.WRITE)
    bb.set(bbk.CONFIG, AppConfig(person=True, budget=BudgetConfig(max_pushes=0)))
    said = steps.start_run(bb)
    assert "no pushes" in said and "≤ 0" not in said, said
    bb.set(bbk.TARGET, 1, overwrite=True)
    bb.set(bbk.RANKING, [(1, 0.9)], overwrite=True)
    assert steps.can_push(bb) == (False, "this run may not push")
    bb.set(bbk.CONFIG, AppConfig(budget=BudgetConfig(max_pushes=3)), overwrite=True)
    assert "≤ 3 pushes" in steps.start_run(bb)
    bb.set(bbk.CONFIG, AppConfig(budget=BudgetConfig(pushes_per_segment=2)), overwrite=True)
    assert "≤ 2 pushes a segment (≤ 24)" in steps.start_run(bb)


def test_a_segment_pushed_its_share_without_being_verified_is_left() -> None:
    budget = BudgetConfig(pushes_per_segment=2)
    ranking = [(1, 0.9), (2, 0.8)]
    bb = run_board(AppConfig(person=False, budget=budget))
    _scene(bb)
    bb.set(bbk.RANKING, ranking, overwrite=True)
    bb.set(bbk.PUSH_ATTEMPTS, {1: 1}, overwrite=True)
    steps.pick_target(bb)
    assert bb.get(bbk.TARGET) == 1  # one push aimed at it so far: it may have another
    bb.set(bbk.PUSH_ATTEMPTS, {1: 2}, overwrite=True)
    steps.pick_target(bb)
    assert bb.get(bbk.TARGET) == 2  # two pushes moved something else: leave it
    bb.set(bbk.PUSH_ATTEMPTS, {1: 2, 2: 2}, overwrite=True)
    assert steps.take_stock(bb) == "nothing left to try"
    # with a person in the loop it can still be asked about
    bb = run_board(AppConfig(person=True, budget=budget))
    _scene(bb)
    bb.set(bbk.RANKING, ranking, overwrite=True)
    bb.set(bbk.PUSH_ATTEMPTS, {1: 2}, overwrite=True)
    steps.pick_target(bb)
    assert bb.get(bbk.TARGET) == 1


def test_pushes_aimed_at_a_segment_follow_it_to_the_next_segmentation() -> None:
    bb = run_board(AppConfig())
    _scene(bb)
    first = bb.get(bbk.SEGMENTATION)
    bb.set(bbk.PUSH_ATTEMPTS, {first.ids[0]: 1}, overwrite=True)
    again = dataclasses.replace(first, labels=first.labels.copy(), scene_id="later")
    steps.adopt(bb, again)
    assert bb.get(bbk.PUSH_ATTEMPTS) == {first.ids[0]: 1}
    gone = dataclasses.replace(first, labels=np.zeros_like(first.labels), scene_id="empty")
    steps.adopt(bb, gone)
    assert bb.get(bbk.PUSH_ATTEMPTS) == {}


def test_the_push_budget_follows_the_segments_seen() -> None:
    auto = BudgetConfig(max_pushes=None, pushes_per_segment=2, push_cap=10)
    assert [auto.pushes_allowed(n) for n in (0, 1, 3, 8)] == [2, 2, 6, 10]
    assert BudgetConfig(max_pushes=3).pushes_allowed(8) == 3
    bb = run_board(AppConfig(budget=auto), TARGET=1, RANKING=[(1, 0.9)])
    _scene(bb)  # two segments
    bb.set(bbk.PUSHES, 3, overwrite=True)
    assert steps.can_push(bb)[0]
    bb.set(bbk.PUSHES, 4, overwrite=True)
    assert not steps.can_push(bb)[0]
    with pytest.raises(ConfigError, match="max_pushes"):
        BudgetConfig(max_pushes=-1)


def test_the_ranker_alone_is_trusted_only_calibrated_or_with_a_person() -> None:
    p = PolicyConfig()
    assert p.ranker_alone == "calibrated"
    assert not p.ranker_trusted(person=False, calibration_shown=False)
    assert p.ranker_trusted(person=False, calibration_shown=True)
    assert p.ranker_trusted(person=True, calibration_shown=False)
    assert not PolicyConfig(ranker_alone="never").ranker_trusted(False, True)
    with pytest.raises(ConfigError, match="ranker_alone"):
        PolicyConfig(ranker_alone="sometimes")


def test_a_verified_object_is_known_where_the_depth_did_not_change() -> None:
    frame = synthetic_frame()
    mask = frame.labels == 1
    obj = steps.PushedObject("s1", mask, frame, np.zeros((0, 3)), verified=True, n_verified=50)
    assert [s for s, _ in steps.known_objects(frame, {"s1": obj})] == ["s1"]
    later = dataclasses.replace(frame, depth=frame.depth.copy())
    assert [s for s, _ in steps.known_objects(later, {"s1": obj})] == ["s1"]
    moved = dataclasses.replace(frame, depth=np.where(mask, frame.depth + 0.05, frame.depth))
    assert steps.known_objects(moved, {"s1": obj}) == []
    unverified = dataclasses.replace(obj, verified=False)
    assert steps.known_objects(frame, {"s1": unverified}) == []


def test_a_verified_object_no_longer_where_it_was_is_followed() -> None:
    frame = synthetic_frame()
    mask = frame.labels == 1
    obj = steps.PushedObject("s1", mask, frame, np.zeros((0, 3)), verified=True, n_verified=50)
    other = dataclasses.replace(obj, session_id="s2", n_verified=80)
    moved = dataclasses.replace(frame, depth=np.where(mask, frame.depth + 0.05, frame.depth))
    both = {"s1": obj, "s2": other}
    known = {s for s, _ in steps.known_objects(moved, both)}
    assert known == set()
    assert steps.lost_objects(moved, both, known) == ["s2", "s1"]  # most verified first
    assert steps.lost_objects(frame, both, {"s1", "s2"}) == []
    turned = np.eye(4)
    turned[:3, 3] = (0.1, 0.0, 0.0)
    elsewhere = dataclasses.replace(moved, T_world_cam=frame.T_world_cam @ turned)
    assert steps.lost_objects(elsewhere, both, set()) == []  # another view: not comparable
    assert steps.lost_objects(moved, {"s1": dataclasses.replace(obj, verified=False)}, set()) == []


def test_silence_or_find_out_yourself_hand_over_to_pushing() -> None:
    cfg = AppConfig(person=True)
    for kind in (ActKind.NO_ANSWER, ActKind.EXPLORE):
        bb = run_board(cfg, ANSWER=DialogAct(kind, speaker="user"), TARGET=1, RANKING=[(1, 0.9)])
        assert not steps.answered(bb)[0]
    # without pushes, "find out yourself" goes to the scene analysis
    cfg = AppConfig(person=True, budget=BudgetConfig(max_pushes=0))
    bb = run_board(
        cfg, ANSWER=DialogAct(ActKind.EXPLORE, speaker="user"), TARGET=1, RANKING=[(1, 0.9)]
    )
    assert steps.answered(bb)[0]
    bb = run_board(cfg, ANSWER=DialogAct(ActKind.ASSERT_SCENE, nobjects=3, speaker="user"))
    assert steps.answered(bb)[0]


def _scene(bb: py_trees.blackboard.Client, n: int = 2) -> None:
    frame = synthetic_frame()
    from bh_fakes import seg_msg

    st = steps.SceneState.of(frame, seg_msg(frame.labels, "scene-1"), "segment")  # type: ignore[arg-type]
    steps.adopt(bb, st)
    del n


def test_take_stock_stops_when_confident_or_spent() -> None:
    cfg = AppConfig(budget=BudgetConfig(max_pushes=1), policy=PolicyConfig(confident_below=0.5))
    bb = run_board(cfg)
    _scene(bb)
    bb.set(bbk.RANKING, [(1, 0.9), (2, 0.1)], overwrite=True)
    bb.set(bbk.CONFIDENT, {2: "ranker"}, overwrite=True)
    assert steps.take_stock(bb) == "1 uncertain segment left"
    bb.set(bbk.PUSHES, 1, overwrite=True)
    assert steps.take_stock(bb).startswith("budget spent")
    bb.set(bbk.PUSHES, 0, overwrite=True)
    bb.set(bbk.CONFIDENT, {1: "pushed", 2: "ranker"}, overwrite=True)
    assert steps.take_stock(bb) == "every segment is confident"
    # a person who ended the run with "yes": the one verdict every output shows says so
    yes = [{"speaker": "user", "text": "yes", "act": "ConfirmScene"}]
    bb.set(bbk.TRANSCRIPT, yes, overwrite=True)
    assert steps.take_stock(bb) == "the person confirmed the scene (every segment is confident)"
    assert bbk.get(bbk.VERDICT) == steps.take_stock(bb)
    bb.set(bbk.TRANSCRIPT, [], overwrite=True)
    bb.set(bbk.CONFIDENT, {2: "ranker"}, overwrite=True)
    bb.set(bbk.GIVEN_UP, [1], overwrite=True)
    assert steps.take_stock(bb) == "nothing left to try"


def test_out_of_time_is_done_at_any_tick() -> None:
    cfg = AppConfig(budget=BudgetConfig(max_seconds=1e-9))
    bb = run_board(cfg)
    ok, why = steps.done(bb)
    assert ok and why.startswith("out of time")


def test_pick_target_skips_confident_and_given_up() -> None:
    bb = run_board(AppConfig())
    _scene(bb)
    bb.set(bbk.RANKING, [(1, 0.9), (2, 0.8)], overwrite=True)
    bb.set(bbk.GIVEN_UP, [1], overwrite=True)
    steps.pick_target(bb)
    assert bb.get(bbk.TARGET) == 2
    bb.set(bbk.CONFIDENT, {2: "pushed"}, overwrite=True)
    with pytest.raises(StepFailed):
        steps.pick_target(bb)


# ------------------------------------------------------------------------------ whole runs


def _cfg(ranker_alone: str = "always", **budget: float) -> AppConfig:
    """The fake world's ranker stands for a calibrated one unless ``ranker_alone`` says."""
    b = dataclasses.replace(BudgetConfig(max_seconds=30.0), **budget)  # type: ignore[arg-type]
    policy = PolicyConfig(ranker_alone=ranker_alone)
    return AppConfig(budget=b, policy=policy, tick_period_s=0.005)


@pytest.mark.slow
def test_exploration_pushes_the_doubtful_segment_and_trusts_what_moved(sessions, tmp_path) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    world = FakeWorld(p_wrong=[[0.9, 0.2], [0.9, 0.2]])
    lines: list[str] = []
    with serve_world(a, world):
        result = run_tree(b, _cfg(max_pushes=2), tmp_path, lines.append)
    assert result.verdict == "every segment is confident", lines
    assert world.calls["push"] == 1 and world.calls["track"] == 1
    assert world.calls["home"] == 1  # out of the camera's view before looking again
    assert result.metrics["pushes"] == 1 and result.metrics["segmented"] == 2
    assert any("moved as one object" in ln for ln in lines)
    # a tracking session began on the pushed segment, before the push
    begin, after = world.tracks
    assert begin.phase.value == "begin" and begin.frame is not None
    assert begin.target_mask is not None and begin.target_mask.shape == begin.frame.shape
    assert begin.target_mask.any() and not begin.target_mask.all()
    # the push was aimed at the points of the object the session follows, with the camera
    req = world.pushes[0]
    assert req.target_points_world is not None and len(req.target_points_world) == 20
    assert req.K is not None and req.image_width == 64
    # the session was given the frame after the push and the push's vector
    assert after.phase.value == "after" and after.session_id == "push-1"
    assert after.push_vector_world is not None
    np.testing.assert_allclose(after.push_vector_world, [0.0, 0.1, 0.0])
    # the object verified by the push, with its mask, on the blackboard
    verified = bbk.get(bbk.VERIFIED)
    assert isinstance(verified, dict) and list(verified) == ["push-1"]
    obj = verified["push-1"]
    assert obj.verified and obj.segment == 1 and obj.mask.shape == (48, 64) and obj.mask.any()
    # the run file and the report
    records = load_run(tmp_path / "run.jsonl")
    assert records[0]["kind"] == "tree" and records[-1]["kind"] == "end"
    ticks = [r for r in records if r["kind"] == "tick"]
    assert any(r["links"].get("push") for r in ticks)
    images = [r["links"]["image"] for r in ticks if r["links"].get("image")]
    assert images and all((tmp_path / p).is_file() for p in images)
    changed = set().union(*(r["bb"].keys() for r in ticks))
    assert {bbk.FRAME, bbk.SEGMENTATION, bbk.RANKING, bbk.PUSH_EVENTS, bbk.VERIFIED} <= changed
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert {"objects", "segmented", "overlap_f", "pushes", "questions", "seconds"} <= set(metrics)
    assert (tmp_path / "report.html").read_text().count("<img") >= len(images)


@pytest.mark.slow
def test_an_uncalibrated_ranker_makes_nothing_confident_every_segment_is_pushed(sessions) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    world = FakeWorld(p_wrong=[[0.9, 0.2], [0.9, 0.2], [0.9, 0.2]])
    lines: list[str] = []
    with serve_world(a, world):
        result = run_tree(b, _cfg("calibrated", max_pushes=None), None, lines.append)
    # segment 2 looks confident to the ranker (0.2) but is pushed too; the budget followed the
    # two segments (2 × 2) and the run ended when both were verified, not when ranked
    assert world.calls["push"] == 2, lines
    assert result.verdict == "every segment is confident", lines
    assert any("≤ 2 pushes a segment" in ln for ln in lines)


@pytest.mark.slow
def test_under_segmented_push_splits_what_did_not_move(sessions, tmp_path) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    world = FakeWorld(p_wrong=[[0.9], [0.1, 0.1]], merged_scenes=2)
    with serve_world(a, world):
        result = run_tree(b, _cfg(max_pushes=1), None)
    assert world.calls.get("resegment") == 1
    assert result.verdict == "every segment is confident"
    assert result.metrics["segmented"] == 2


@pytest.mark.slow
def test_unexpected_wrench_stops_the_arm_and_still_reports(sessions, tmp_path) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    world = FakeWorld(segment_delay_s=1.5)
    with serve_world(a, world) as nodes:

        def bump() -> None:
            time.sleep(0.8)
            publish_wrench(nodes["ft"], 80.0)

        t = threading.Thread(target=bump)
        t.start()
        result = run_tree(b, _cfg(), tmp_path)
        t.join()
    assert result.verdict.startswith("stopped: unexpected wrench"), result.verdict
    assert world.stops == 1
    assert (tmp_path / "report.html").is_file()


def _serve_perception(session, world: FakeWorld) -> NodeHandle:  # type: ignore[no-untyped-def]
    from bus.perception_msgs import PushTrackRequest, RankRequest, ResegmentCommand

    perc = NodeHandle(session, Node.PERCEPTION)
    perc.serve("segment", world.segment, SegmentRequest)
    perc.serve("rank", world.rank, RankRequest)
    perc.serve("resegment", world.resegment, ResegmentCommand)
    perc.serve("push_track", world.track, PushTrackRequest)
    return perc


def _perception_process(endpoint: str) -> subprocess.Popen[str]:
    """The fake perception of ``perception_process.py`` in its own process, once it serves."""
    here = Path(__file__).resolve().parent
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(here.parents[1]), str(here)])}
    proc = subprocess.Popen(
        [sys.executable, str(here / "perception_process.py"), endpoint],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    return proc


@pytest.mark.slow
def test_perception_killed_mid_run_the_tree_waits_and_carries_on(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The perception process dies while it serves the run's first segment request (killed
    when it says it has the request, so the request is in flight whatever the load): the leaf
    fails naming perception/segment, the tree waits for the node, and once a new perception
    node is on the bus (started only after that failure) the run carries on to its end."""
    from bus.session import BusConfig, free_loopback_endpoint, open_session

    hub_ep = free_loopback_endpoint()
    hub = open_session(BusConfig(listen=(hub_ep,)))

    def peer():  # type: ignore[no-untyped-def]
        return open_session(BusConfig(connect=(hub_ep,), listen=("tcp/127.0.0.1:0",)))

    tree_s = peer()
    world = FakeWorld()
    lines: list[str] = []
    met_it = threading.Event()
    later: list = []  # type: ignore[type-arg]
    killed: list[bool] = []
    cfg = dataclasses.replace(_cfg(max_pushes=2), timeouts=TimeoutConfig(service_wait_s=30.0))

    def progress(line: str) -> None:
        lines.append(line)
        if "FAIL Segment" in line:
            met_it.set()

    proc = _perception_process(hub_ep)
    try:
        with serve_world(hub, world, with_perception=False):

            def kill_and_restart() -> None:
                assert proc.stdout is not None
                if proc.stdout.readline().strip() != "serving segment":
                    return
                proc.kill()  # the perception process dies with the request in flight
                proc.wait()
                killed.append(True)
                if met_it.wait(60.0):  # only after the tree met perception gone
                    s2 = peer()
                    later.append(s2)
                    later.append(_serve_perception(s2, world))

            t = threading.Thread(target=kill_and_restart)
            t.start()
            result = run_tree(tree_s, cfg, tmp_path, progress)
            t.join()
    finally:
        proc.kill()
        proc.wait()
        for s in [*later, tree_s, hub]:
            s.close()  # sessions and node handles
    assert killed, lines
    assert not [ln for ln in lines if "FAIL Done?" in ln]  # conditions say yes/no
    assert [ln for ln in lines if "no   Done?" in ln]
    fails = [ln for ln in lines if "FAIL Segment" in ln]
    assert fails and "perception/segment" in fails[0], lines
    assert result.verdict == "every segment is confident", lines
    assert world.calls["segment"] >= 1  # the new perception node segmented


@pytest.mark.slow
def test_interrupt_stops_the_arm_and_saves_the_run(sessions, tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    world = FakeWorld(segment_delay_s=2.0)
    calls = {"n": 0}
    real_sleep = time.sleep

    def sleepy(s: float) -> None:
        calls["n"] += 1
        if calls["n"] == 40:
            raise KeyboardInterrupt
        real_sleep(s)

    with serve_world(a, world):
        import behaviours.tree_run as tree_run

        monkeypatch.setattr(tree_run.time, "sleep", sleepy)
        result = run_tree(b, _cfg(), tmp_path)
        monkeypatch.setattr(tree_run.time, "sleep", real_sleep)
    assert result.interrupted and world.stops == 1
    assert (tmp_path / "report.html").is_file() and (tmp_path / "metrics.json").is_file()
    records = load_run(tmp_path / "run.jsonl")
    assert records[-1]["kind"] == "end" and "interrupted" in records[-1]["verdict"]
    assert np.isfinite(records[-1]["metrics"]["seconds"])


@pytest.mark.slow
def test_time_budget_preempts_a_push_and_stops_the_arm(sessions, tmp_path) -> None:  # type: ignore[no-untyped-def]
    a, b = sessions
    world = FakeWorld(p_wrong=[[0.9, 0.2]])
    real_push = world.push

    def slow_push(req):  # type: ignore[no-untyped-def]
        time.sleep(6.0)
        return real_push(req)

    world.push = slow_push  # type: ignore[method-assign]
    with serve_world(a, world):
        # (a budget long enough to reach the push on a loaded machine: with 1 s, the look,
        # segmentation and ranking alone used it up while five evals shared the 2 cores)
        result = run_tree(b, _cfg(max_seconds=2.5), None)
    assert result.verdict.startswith("out of time"), result.verdict
    assert world.stops >= 1  # the abandoned push stopped the arm


@pytest.mark.slow
def test_failed_retreat_counts_as_a_push_and_sends_the_arm_home(sessions) -> None:  # type: ignore[no-untyped-def]
    from bus.manipulation_msgs import PushOutcome, PushStatus

    a, b = sessions
    world = FakeWorld(p_wrong=[[0.9, 0.2], [0.1, 0.1]])

    def retreat_fails(req):  # type: ignore[no-untyped-def]
        world.pushes.append(req)
        return PushOutcome(
            PushStatus.FAILED,
            "retreat failed: IK",
            np.array([0.0, 0.1, 0.0]),
            np.zeros(3),
            "arm0",
            "retreat",
        )

    world.push = retreat_fails  # type: ignore[method-assign]
    lines: list[str] = []
    with serve_world(a, world):
        result = run_tree(b, _cfg(max_pushes=1), None, lines.append)
    assert world.calls.get("home") == 1
    assert result.metrics["pushes"] == 1
    assert any("then retreat failed" in ln for ln in lines), lines
    assert result.verdict == "every segment is confident"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("stage", "reason"),
    [
        ("approach", "approach failed: arm/move: no reply within 30 s"),  # the arm's time-out
        ("lower", "lower failed: waypoint 0 unreachable: IK misses it by 2.1 cm"),
        ("", "no arm answered arm/state: arm0: no reply within 3 s"),  # a lost driver reply
    ],
)
def test_a_push_that_failed_inside_manipulation_does_not_end_the_run(  # type: ignore[no-untyped-def]
    sessions, stage: str, reason: str
) -> None:
    """A failed push (a time-out, the arm's IK, a lost reply) is FAILED, not a stop: the run
    goes on to the next push and ends with a verdict of its own, not ``stopped``."""
    from bus.manipulation_msgs import PushOutcome, PushStatus

    a, b = sessions
    world = FakeWorld(p_wrong=[[0.9, 0.8], [0.9, 0.8], [0.1, 0.8], [0.1, 0.1]])
    pushed = world.push

    def first_fails(req):  # type: ignore[no-untyped-def]
        if not world.pushes:
            world.pushes.append(req)
            return PushOutcome(PushStatus.FAILED, reason, np.zeros(3), np.zeros(3), "", stage)
        return pushed(req)

    world.push = first_fails  # type: ignore[method-assign]
    with serve_world(a, world):
        result = run_tree(b, _cfg(max_pushes=3), None)
    assert not result.verdict.startswith("stopped"), result.verdict
    assert len(world.pushes) >= 2 and world.stops == 0, result.verdict


def test_a_segment_pushed_once_without_verification_is_pushed_again_then_given_up() -> None:
    bb = run_board(AppConfig(budget=BudgetConfig(pushes_per_segment=2)))
    _scene(bb)
    frame = bbk.get(bbk.SEGMENTATION).frame  # type: ignore[attr-defined]
    obj = steps.PushedObject("s1", frame.labels == 1, frame, np.zeros((0, 3)), pushes=1)
    bb.set(bbk.ROUND, 3, overwrite=True)
    bb.set(bbk.TARGET, 1, overwrite=True)
    bb.set(bbk.PUSH_SESSION, "s1", overwrite=True)
    bb.set(bbk.PUSH_TRACKED, {"s1": obj}, overwrite=True)
    bb.set(bbk.PUSH_EVENTS, [{"round": 3, "status": "pushed"}], overwrite=True)
    assert "pushed again" in steps.give_up(bb)
    assert bbk.get(bbk.GIVEN_UP) == []
    bb.set(bbk.PUSH_TRACKED, {"s1": dataclasses.replace(obj, pushes=2)}, overwrite=True)
    steps.give_up(bb)
    assert bbk.get(bbk.GIVEN_UP) == [1]
