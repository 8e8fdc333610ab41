"""The run recorder on a small tree: what is written, when, and what is published."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Iterator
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


@pytest.fixture(autouse=True)
def _clean_blackboard() -> Iterator[None]:
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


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
    assert [d["tick"] for d in datas] == [0, 3, 4, 5]
    assert "nodes" in datas[0] and "nodes" not in datas[1]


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
