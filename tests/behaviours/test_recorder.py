"""The run recorder on a small tree: what is written, when, and what is published."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from behaviours import blackboard as bbk
from behaviours.leaves import Compute
from behaviours.recorder import Recorder, RunFolderInUse, load_run, snapshot_data, summarise
from bus.acts import ActKind, DialogAct
from bus.codec import decode, encode
from bus.errors import InputError
from bus.messages import TreeSnapshot
from hw.fakes import synthetic_frame

pytestmark = pytest.mark.usefixtures("clean_blackboard")


def _tree() -> tuple[py_trees.trees.BehaviourTree, py_trees.behaviour.Behaviour]:
    def count(bb: py_trees.blackboard.Client) -> str:
        n = int(bbk.get(bbk.ROUND, 0) or 0) + 1
        bb.set(bbk.ROUND, n, overwrite=True)
        return f"round {n}"

    root = py_trees.composites.Sequence(
        name="Root",
        memory=True,
        children=[
            py_trees.behaviours.StatusQueue(
                name="Wait",
                queue=[Status.RUNNING, Status.RUNNING, Status.RUNNING],
                eventually=Status.SUCCESS,
            ),
            Compute("Count", count, reads=(bbk.ROUND,), writes=(bbk.ROUND,)),
        ],
    )
    return py_trees.trees.BehaviourTree(root), root


def test_only_ticks_that_change_something_are_written(tmp_path: Path) -> None:
    tree, root = _tree()
    published: list[TreeSnapshot] = []
    rec = Recorder(root, tmp_path, published.append, snapshot_every=100)
    rec.attach(tree)
    for _ in range(6):
        tree.tick()
    rec.close("done", {"objects": 0})
    records = load_run(tmp_path / "run.jsonl")
    assert records[0]["kind"] == "tree" and [n["name"] for n in records[0]["nodes"]] == [
        "Root",
        "Wait",
        "Count",
    ]
    ticks = [r for r in records if r["kind"] == "tick"]
    # tick 0: Wait running; ticks 1-2 unchanged; tick 3: Wait and Count succeed, round 1;
    # from then on the queue is used up, Wait succeeds at once and every tick is a new round
    assert [r["tick"] for r in ticks] == [0, 3, 4, 5]
    assert ticks[1]["status"]["2"] == ["S", "round 1"] and ticks[1]["bb"] == {bbk.ROUND: 1}
    assert ticks[0]["tip"] == 1
    assert records[-1] == {**records[-1], "kind": "end", "verdict": "done"}
    # every changed tick was published, as JSON text, with the structure in the first one
    datas = [snapshot_data(decode(encode(s), TreeSnapshot)) for s in published]
    assert [d["tick"] for d in datas[:-1]] == [0, 3, 4, 5]
    assert "nodes" in datas[0] and "nodes" not in datas[1]
    # and last the end record, so a viewer on the bus learns the run is over and its verdict
    assert datas[-1]["kind"] == "end" and datas[-1]["verdict"] == "done"


def test_the_wrench_readings_are_the_same_in_the_file_the_snapshots_and_the_report(
    tmp_path: Path,
) -> None:
    """The report plots :attr:`Recorder.forces`; the viewer the ticks carrying ``force_N``
    (from the file or the snapshots): each reading kept is one such tick, no more."""
    from behaviours.viewer import ViewerState

    root = py_trees.behaviours.StatusQueue("Wait", queue=[Status.RUNNING] * 20, eventually=None)
    tree = py_trees.trees.BehaviourTree(root)
    readings = iter([1.0, 1.01, 1.04, 1.2, 1.2, 2.0, None, 2.02, float("nan"), 0.5, 0.5, 0.5])
    published: list[TreeSnapshot] = []
    rec = Recorder(root, tmp_path, published.append, snapshot_every=4, force=lambda: next(readings))
    rec.attach(tree)
    for _ in range(12):
        tree.tick()
    rec.close("done")
    assert [f for _, f in rec.forces] == [1.0, 1.2, 2.0, 0.5]
    in_file = [r["force_N"] for r in load_run(tmp_path / "run.jsonl") if "force_N" in r]
    assert in_file == [1.0, 1.2, 2.0, 0.5]
    live = ViewerState()
    for snap in published:
        live.feed(snapshot_data(snap))
    assert [r["force_N"] for r in live.ticks() if r["force_N"] is not None] == in_file
    assert live.mode == "run" and live.current["end"]["verdict"] == "done"
    replayed = ViewerState.from_run(tmp_path / "run.jsonl")
    assert [r["force_N"] for r in replayed.ticks() if "force_N" in r] == in_file
    # the timeline fed from the bus holds the file's ticks, not the heartbeats between them
    assert any(snapshot_data(s).get("unchanged") for s in published)
    assert [r["tick"] for r in live.ticks()] == [r["tick"] for r in replayed.ticks()]


def test_segmentation_changes_are_drawn_and_linked(tmp_path: Path) -> None:
    from bh_fakes import seg_msg

    from behaviours.steps import SceneState

    root = py_trees.behaviours.Running(name="Idle")
    tree = py_trees.trees.BehaviourTree(root)
    rec = Recorder(root, tmp_path, None)
    rec.attach(tree)
    frame = synthetic_frame()
    state = SceneState.of(frame, seg_msg(frame.labels, "scene-1"), "segment")  # type: ignore[arg-type]
    writer = py_trees.blackboard.Client(name="w")
    for k in (bbk.SEGMENTATION, bbk.CONFIDENT, bbk.ANSWER):
        writer.register_key(k, access=py_trees.common.Access.WRITE)
    writer.set(bbk.SEGMENTATION, state)
    writer.set(bbk.ANSWER, DialogAct(ActKind.ASSERT_SCENE, nobjects=3, speaker="user"))
    tree.tick()
    tree.tick()  # nothing changed: no record
    writer.set(bbk.CONFIDENT, {1: "pushed"})
    tree.tick()
    rec.close()
    ticks = [r for r in load_run(tmp_path / "run.jsonl") if r["kind"] == "tick"]
    assert len(ticks) == 2
    first = ticks[0]
    assert first["links"]["answer"]["act"] == "AssertScene"
    assert first["bb"][bbk.SEGMENTATION]["segments"][0]["color"] == "red"
    assert (tmp_path / first["links"]["image"]).read_bytes()[:4] == b"\x89PNG"
    assert ticks[1]["links"]["image"] != first["links"]["image"]  # redrawn with the trust mark
    assert [im["confident"] for im in rec.images] == [[], [1]]
    # the viewer names and colours each segment's uncertainty line by these
    assert first["links"]["names"]["1"] == "red"
    assert first["links"]["tracks"] == rec.images[0]["tracks"]


def test_summaries_are_small_and_json_friendly() -> None:
    frame = synthetic_frame()
    s = summarise(
        {
            "frame": frame,
            "arr": np.zeros((100, 100)),
            "acts": [DialogAct(ActKind.CHECK_SCENE, nobjects=2)],
            "n": 3,
        }
    )
    text = json.dumps(s)
    assert len(text) < 400
    assert s["frame"]["size"] == [64, 48] and s["arr"] == {"array": [100, 100], "dtype": "float64"}
    assert s["acts"][0]["act"] == "CheckScene"


def test_a_truncated_run_file_still_loads(tmp_path: Path) -> None:
    tree, root = _tree()
    rec = Recorder(root, tmp_path, None)
    rec.attach(tree)
    tree.tick()
    rec.close()
    path = tmp_path / "run.jsonl"
    path.write_text(path.read_text() + '{"kind": "tick", "tick": 9, "sta')
    assert [r["kind"] for r in load_run(path)] == ["tree", "tick", "end"]
    (tmp_path / "bad.jsonl").write_text('{"kind": "tick"}\n')
    with pytest.raises(InputError, match="not a run file"):
        load_run(tmp_path / "bad.jsonl")


def test_a_run_folder_in_use_is_refused_and_left_as_its_run_writes_it(tmp_path: Path) -> None:
    tree, root = _tree()
    rec = Recorder(root, tmp_path, None)
    rec.attach(tree)
    tree.tick()
    with pytest.raises(RunFolderInUse, match=rf"another run \(pid {os.getpid()}\)"):
        Recorder(_tree()[1], tmp_path, None)
    tree.tick()
    rec.close("done")
    rec.close("again")  # a second close writes nothing
    kinds = [r["kind"] for r in load_run(tmp_path / "run.jsonl")]
    assert kinds.count("tree") == 1 and kinds.count("end") == 1 and kinds[-1] == "end"
    Recorder(root, tmp_path, None).close()  # free again once the run ended


@pytest.mark.slow
def test_a_run_folder_locked_by_another_process_is_refused_before_anything_is_written(
    tmp_path: Path, sessions: list[Any]
) -> None:
    from behaviours.config import AppConfig
    from behaviours.wiring import run_tree

    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; from pathlib import Path; from behaviours.recorder import RunFolderLock;"
            "lock = RunFolderLock(Path(sys.argv[1])); print('locked', flush=True);"
            "sys.stdin.readline()",
            str(tmp_path),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        with pytest.raises(RunFolderInUse, match=rf"pid {holder.pid}\)") as err:
            run_tree(sessions[0], AppConfig(), tmp_path)
        assert isinstance(err.value, InputError)  # the CLI's clear message and exit 2
        assert sorted(p.name for p in tmp_path.iterdir()) == [".lock"]
    finally:
        assert holder.stdin is not None
        holder.stdin.close()
        holder.wait(timeout=10)
    # the holder is gone, however it ended: the folder is free
    Recorder(_tree()[1], tmp_path, None).close()


# ------------------------------------------------------------------ pictures a person sees


def _dominant(img: np.ndarray, mask: np.ndarray) -> str:
    """The channel (r, g or b) strongest on average over ``mask``."""
    mean = img[mask].reshape(-1, 3).mean(axis=0)
    return "rgb"[int(np.argmax(mean))]


def _writer(*keys: str) -> py_trees.blackboard.Client:
    writer = py_trees.blackboard.Client(name="w")
    for k in keys:
        writer.register_key(k, access=py_trees.common.Access.WRITE)
    return writer


def test_each_segment_is_tinted_in_the_colour_the_robot_calls_it(tmp_path: Path) -> None:
    """The segment perception (and so the dialog) calls "blue" is tinted blue in the run's
    pictures and in `interseg segment`'s overlay, whatever its number; the label beside it
    says the name."""
    import cv2
    from bh_fakes import seg_msg

    from behaviours.commands.segment import overlay as segment_overlay
    from behaviours.images import NAME_RGB, overlay
    from behaviours.steps import SceneState
    from perception.types import COLOR_NAMES

    assert set(NAME_RGB) == set(COLOR_NAMES)  # every name the robot can say has its tint
    frame = synthetic_frame(160, 120)
    frame.rgb[:] = 128  # a grey world: what is seen of a segment is its tint
    labels = frame.labels.copy()
    names = {1: "blue", 2: "red"}  # 1 is called blue although the first palette colour is red
    img = overlay(frame.rgb, labels, names=names)
    k = img.shape[1] // labels.shape[1]
    big = cv2.resize(labels, None, fx=k, fy=k, interpolation=cv2.INTER_NEAREST)
    inner = {sid: cv2.erode((big == sid).astype(np.uint8), np.ones((7, 7))) > 0 for sid in names}
    assert _dominant(img, inner[1]) == "b" and _dominant(img, inner[2]) == "r"
    bgr = segment_overlay(frame.rgb, labels, names)
    assert _dominant(bgr[..., ::-1], inner[1]) == "b" and _dominant(bgr[..., ::-1], inner[2]) == "r"
    # the recorder names them from the segmentation (seg_msg: 1 red, 2 blue)
    root = py_trees.behaviours.Running(name="Idle")
    tree = py_trees.trees.BehaviourTree(root)
    rec = Recorder(root, tmp_path, None)
    rec.attach(tree)
    state = SceneState.of(frame, seg_msg(labels, "s"), "segment")  # type: ignore[arg-type]
    _writer(bbk.SEGMENTATION).set(bbk.SEGMENTATION, state)
    tree.tick()
    rec.close()
    drawn = cv2.imread(str(tmp_path / rec.images[0]["path"]))[..., ::-1]
    assert _dominant(drawn, inner[1]) == "r" and _dominant(drawn, inner[2]) == "b"
    assert rec.images[0]["names"] == {"1": "red", "2": "blue"}


def test_after_a_push_the_picture_is_the_world_now_and_each_push_has_before_and_after(
    tmp_path: Path,
) -> None:
    """A new look after a push is shown at once (not the segmentation of the frame before
    it), and the push's analysis links the frames before and after it."""
    from types import SimpleNamespace

    from bh_fakes import seg_msg

    from behaviours.steps import SceneState

    root = py_trees.behaviours.Running(name="Idle")
    tree = py_trees.trees.BehaviourTree(root)
    published: list[TreeSnapshot] = []
    rec = Recorder(root, tmp_path, published.append)
    rec.attach(tree)
    w = _writer(
        bbk.FRAME,
        bbk.SEGMENTATION,
        bbk.FRAME_BEFORE_PUSH,
        bbk.PUSH_ANALYSIS,
        bbk.PUSHES,
        bbk.PUSH_EVENTS,
    )
    before = synthetic_frame(seed=1)
    w.set(bbk.FRAME, before)
    w.set(bbk.SEGMENTATION, SceneState.of(before, seg_msg(before.labels, "s"), "segment"))  # type: ignore[arg-type]
    tree.tick()
    # the push: the frame before it kept, then a new look
    after = synthetic_frame(seed=2)
    after.rgb[:] = 10  # another world
    w.set(bbk.FRAME_BEFORE_PUSH, before)
    w.set(bbk.PUSHES, 1)
    w.set(bbk.PUSH_EVENTS, [{"target_name": "segment 1 (red)", "status": "pushed"}])
    tree.tick()
    w.set(bbk.FRAME, after)
    tree.tick()
    mask = (after.labels == 1).astype(np.uint8)
    w.set(bbk.PUSH_ANALYSIS, SimpleNamespace(mask=mask, moved=True, motion_m=0.04, summary=dict))
    tree.tick()
    rec.close()
    ticks = [r for r in load_run(tmp_path / "run.jsonl") if r["kind"] == "tick"]
    look = next(r for r in ticks if bbk.FRAME in r["bb"] and r["tick"] > 0)
    import cv2

    shown = cv2.imread(str(tmp_path / look["links"]["image"]))
    assert shown is not None and shown.mean() < 40  # the dark new world, not the old frame
    pair = next(r["links"]["push_images"] for r in ticks if "push_images" in r["links"])
    assert pair["push"] == 1 and pair["moved"] is True and pair["motion_m"] == 0.04
    assert pair["target"] == "segment 1 (red)"
    b = cv2.imread(str(tmp_path / pair["before"]))
    a = cv2.imread(str(tmp_path / pair["after"]))
    assert b.mean() > 100 and a.mean() < 60  # before: the bright old world; after: the new
    assert (a == 255).all(axis=2).any()  # what moved is outlined in white
    assert rec.pushes == [pair]
    # the live snapshots carry every picture saved, by name
    carried = {n for s in published for n in snapshot_data(s).get("images_data", {})}
    assert {look["links"]["image"], pair["before"], pair["after"]} <= carried


def test_a_file_that_is_not_a_run_is_one_error_not_a_warning_a_line(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = tmp_path / "README.md"
    path.write_text("# a title\n\nsome prose\n" * 50)
    with pytest.raises(InputError, match="not a run file"):
        load_run(path)
    assert not caplog.records


def test_a_question_is_recorded_with_its_words_when_it_is_set(tmp_path: Path) -> None:
    root = py_trees.behaviours.Running(name="Idle")
    tree = py_trees.trees.BehaviourTree(root)
    rec = Recorder(root, tmp_path, None)
    rec.attach(tree)
    writer = py_trees.blackboard.Client(name="w")
    writer.register_key(bbk.QUESTION, access=py_trees.common.Access.WRITE)
    writer.set(bbk.QUESTION, DialogAct(ActKind.CHECK_SCENE, nobjects=3))
    tree.tick()
    rec.close()
    (tick,) = [r for r in load_run(tmp_path / "run.jsonl") if r["kind"] == "tick"]
    # the dialog node words it only as it asks; the viewer shows it now
    assert tick["bb"][bbk.QUESTION]["text"] == "I think there are three objects."
    assert tick["links"]["question"]["text"] == "I think there are three objects."


def test_the_run_start_is_recorded_as_a_time_of_day(tmp_path: Path) -> None:
    import re
    import time

    root = py_trees.behaviours.Running(name="Idle")
    tree = py_trees.trees.BehaviourTree(root)
    rec = Recorder(root, tmp_path, None)
    rec.attach(tree)
    writer = py_trees.blackboard.Client(name="w")
    writer.register_key(bbk.STARTED_S, access=py_trees.common.Access.WRITE)
    writer.set(bbk.STARTED_S, time.monotonic())
    tree.tick()
    rec.close()
    (tick,) = [r for r in load_run(tmp_path / "run.jsonl") if r["kind"] == "tick"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC", tick["bb"][bbk.STARTED_S])
