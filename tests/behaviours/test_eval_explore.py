"""``interseg eval explore``: totals, a failing scene that does not end the evaluation, and a
real run of the exploration on a random scene of models nothing in the code knows."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from behaviours.cli import main
from behaviours.commands import eval_explore
from behaviours.commands.eval_explore import SceneJob, after_push_totals, step_totals, totals

FIELDS = {"objects", "segmented", "overlap_f", "pushes", "questions", "seconds", "verdict"}


def _record(name: str, objects: int, after: list[tuple[int, float]], **kw: Any) -> dict[str, Any]:
    rows = [{"pushes": k, "segmented": s, "overlap_f": f} for k, (s, f) in enumerate(after)]
    return {
        "scene": name,
        "objects": objects,
        "segmented": rows[-1]["segmented"],
        "overlap_f": rows[-1]["overlap_f"],
        "pushes": len(rows) - 1,
        "questions": 0,
        "seconds": 10.0,
        "wall_seconds": 12.0,
        "verdict": "push budget spent",
        "after_push": rows,
        "error": None,
        **kw,
    }


def test_totals_count_a_failed_scenes_objects_as_not_segmented() -> None:
    a = _record("a", 4, [(1, 0.5), (2, 0.7), (4, 0.95)])
    b = _record("b", 4, [(3, 0.8)], verdict="every segment is confident")
    failed = {"scene": "c", "objects": 4, "segmented": 0, "wall_seconds": 1.0, "verdict": "failed"}
    failed["error"] = "RuntimeError: boom"
    t = totals([a, b, failed])
    assert (t["scenes"], t["scenes_failed"], t["scenes_whole"]) == (3, 1, 1)
    assert (t["objects"], t["segmented"]) == (12, 7)
    assert t["segmented_share"] == pytest.approx(7 / 12)
    assert t["overlap_f_mean"] == pytest.approx((0.95 + 0.8) / 2)
    assert t["pushes"] == 2 and t["pushes_per_object"] == pytest.approx(2 / 8)
    assert t["verdicts"] == {"push budget spent": 1, "every segment is confident": 1, "failed": 1}
    # after k pushes: a scene that stopped keeps its last figures
    curve = after_push_totals([a, b])
    assert [r["segmented"] for r in curve] == [4, 5, 7]
    assert [r["scenes_pushing"] for r in curve] == [2, 1, 1]
    assert curve[2]["overlap_f"] == pytest.approx((0.95 + 0.8) / 2)


def test_pushes_made_and_attempts_are_counted_and_said_apart() -> None:
    """Six pushes begun, two of them stopped on contact on the way down: four made."""
    from behaviours.steps import pushes_made

    events: list[dict[str, Any]] = [{"status": "pushed"} for _ in range(3)]
    events += [{"status": "contact", "stage": "lower"}, {"status": "contact", "stage": "lower"}]
    events += [{"status": "failed", "stage": "retreat"}, {"status": "failed", "stage": "plan"}]
    assert pushes_made(events) == 4
    a = _record("a", 4, [(1, 0.5), (2, 0.7), (4, 0.95)], push_attempts=6)
    a["pushes"] = 4
    t = totals([a])
    assert (t["pushes"], t["push_attempts"]) == (4, 6)
    assert t["push_attempts_per_object"] == pytest.approx(6 / 4)
    assert "4 pushes (6 attempts)" in eval_explore._line(a)
    assert "(6 attempts)" not in eval_explore._line({**a, "push_attempts": 4})


def _steps(*rows: tuple[str, int, float, float]) -> list[dict[str, Any]]:
    return [{"step": n, "runs": r, "total_s": w, "cpu_s": c} for n, r, w, c in rows]


def test_time_per_step_is_summed_over_scenes_and_divided_by_their_objects() -> None:
    a = _record("a", 4, [(4, 0.9)], steps=_steps(("Segment", 1, 2.0, 1.5), ("Push", 3, 30.0, 6.0)))
    b = _record("b", 8, [(8, 0.9)], steps=_steps(("Push", 5, 60.0, 9.0)))
    rows = {r["step"]: r for r in step_totals([a, b])}
    assert list(rows) == ["Segment", "Push"]  # in the order first met
    push = rows["Push"]
    assert (push["runs"], push["seconds"], push["cpu_s"]) == (8, 90.0, 15.0)
    assert push["seconds_per_scene"] == pytest.approx(45.0)
    assert push["seconds_per_object"] == pytest.approx(90.0 / 12, abs=1e-3)
    assert push["cpu_s_per_object"] == pytest.approx(15.0 / 12, abs=1e-3)
    assert rows["Segment"]["seconds_per_object"] == pytest.approx(2.0 / 12, abs=1e-3)
    t = totals([a, b])
    assert t["steps"] == step_totals([a, b])
    assert t["seconds_per_object"] == pytest.approx(20.0 / 12)
    lines = eval_explore.step_lines(t["steps"])
    assert lines[1].startswith("Push") and "7.50" in lines[1] and "1.25" in lines[1]


def test_an_interrupted_scene_is_left_out_of_the_totals() -> None:
    a = _record("a", 4, [(4, 0.95)])
    cut = _record("b", 4, [(4, 0.9)], interrupted=True, verdict="interrupted (SIGTERM)")
    t = totals([a, cut])
    assert (t["scenes"], t["scenes_interrupted"], t["objects"], t["segmented"]) == (1, 1, 4, 4)
    assert t["verdicts"] == {"push budget spent": 1}


@pytest.mark.slow
def test_a_scene_that_raises_is_recorded_and_the_rest_still_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    for name in ("a", "b"):
        (tmp_path / f"{name}.yaml").write_text("objects: []\n")
    ran: list[str] = []

    def fake(job: SceneJob, cfg: Any, scene_dir: Path, report_dir: Path | None) -> dict[str, Any]:
        ran.append(job.name)
        if job.name == "a":
            raise RuntimeError("the twin fell over")
        assert cfg.budget.max_pushes == 2  # --pushes passed through
        return _record(job.name, 3, [(1, 0.4), (3, 0.9)])

    monkeypatch.setattr(eval_explore, "explore_scene", fake)
    out = tmp_path / "r.json"
    code = main(["eval", "explore", "--scenes", str(tmp_path), "--pushes", "2", "--json", str(out)])
    assert code == 1 and ran == ["a", "b"]
    result = json.loads(out.read_text())
    first, second = result["scenes"]
    assert first["error"] == "RuntimeError: the twin fell over" and first["verdict"] == "failed"
    assert second["error"] is None and result["total"]["segmented"] == 3
    assert (tmp_path / "r.png").stat().st_size > 0
    err = capfd.readouterr().err
    assert "[1/2] a: FAILED" in err and "[2/2] b: 3 of 3 segmented" in err


def test_bad_sources_fail_cleanly(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "r.json")
    assert main(["eval", "explore", "--scenes", str(tmp_path), "--json", out]) == 2
    assert "no scene YAML files" in capfd.readouterr().err
    (tmp_path / "m").mkdir()
    args = ["eval", "explore", "--random", "1", "--models", str(tmp_path / "m"), "--json", out]
    assert main(args) == 2
    assert f"no URDF models (*.urdf) in {tmp_path / 'm'}" in capfd.readouterr().err
    with pytest.raises(SystemExit):
        main(["eval", "explore", "--random", "1"])  # --json is required


_BOX = (
    '<?xml version="1.0"?><robot name="{n}"><link name="base"><inertial><mass value="0.25"/>'
    '<inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>'
    "<visual><geometry>{g}</geometry></visual><collision><geometry>{g}</geometry></collision>"
    "</link></robot>"
)


@pytest.mark.slow
@pytest.mark.sim
def test_eval_explore_runs_the_exploration_on_unseen_models(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    models = tmp_path / "models"
    models.mkdir()
    (models / "crate.urdf").write_text(_BOX.format(n="crate", g='<box size="0.07 0.05 0.06"/>'))
    (models / "tin.urdf").write_text(
        _BOX.format(n="tin", g='<cylinder radius="0.032" length="0.09"/>')
    )
    out = tmp_path / "ee.json"
    args = ["eval", "explore", "--random", "1", "--seed", "3", "--objects", "2"]
    args += ["--models", str(models), "--gap-cm", "2", "4", "--pushes", "1", "--seconds", "40"]
    code = main([*args, "--json", str(out), "--report", str(tmp_path / "rep")])
    assert code == 0, capfd.readouterr().err
    result = json.loads(out.read_text())
    (scene,) = result["scenes"]
    assert set(scene) >= FIELDS and scene["error"] is None
    assert scene["objects"] == 2 and 0 <= scene["segmented"] <= 2
    assert 0.0 <= scene["overlap_f"] <= 1.0 and scene["pushes"] <= 1 and scene["questions"] == 0
    assert scene["after_push"][-1]["segmented"] == scene["segmented"]
    assert len(scene["after_push"]) == scene["push_attempts"] + 1
    assert scene["pushes"] <= scene["push_attempts"]
    # the seconds count the report's writing: the wait the person has before the command ends
    assert scene["report_seconds"] > 0.0
    assert scene["seconds"] == pytest.approx(
        scene["run_seconds"] + scene["report_seconds"], abs=0.02
    )
    assert scene["startup_seconds"] + scene["seconds"] <= scene["wall_seconds"]
    # the time per step: the first segmentation ran over ticks, with CPU seconds of its own
    steps = {t["step"]: t for t in scene["steps"]}
    assert steps["Segment"]["runs"] == 1 and steps["Segment"]["cpu_s"] > 0.0
    assert {r["step"] for r in result["total"]["steps"]} == set(steps)
    # the run's own report says the same
    metrics = json.loads((tmp_path / "rep" / scene["scene"] / "metrics.json").read_text())
    same = ("segmented", "overlap_f", "pushes", "push_attempts")
    assert {k: metrics[k] for k in same} == {k: scene[k] for k in same}
    t = result["total"]
    assert (t["scenes"], t["scenes_failed"], t["objects"]) == (1, 0, 2)
    assert result["config"]["budget"]["max_pushes"] == 1
    assert result["random"]["gap_m"] == [0.02, 0.04]
    assert (tmp_path / "ee.png").stat().st_size > 0
    assert "[1/1] random-2-seed3:" in capfd.readouterr().err


def test_a_random_seed_without_a_layout_is_left_out_and_listed(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import argparse

    import sim.random_scenes
    from behaviours.commands.eval_explore import scene_jobs
    from sim.random_scenes import NoLayout
    from sim.scene import Scene

    def fake(n: int, seed: int, models: object, gap_m: object) -> Scene:
        if seed == 11:
            raise NoLayout(f"random scene: no free place for object {n} of {n} (seed {seed})")
        return Scene((), name=f"s{seed}", seed=seed)

    monkeypatch.setattr(sim.random_scenes, "random_scene", fake)
    args = argparse.Namespace(
        scenes=None, random=3, seed=10, objects=8, models=None, gap_cm=(0.0, 1.0)
    )
    missing: list[dict[str, object]] = []
    jobs = scene_jobs(args, missing)
    assert [j.name for j in jobs] == ["s10", "s12"]
    assert missing == [
        {"seed": 11, "why": "random scene: no free place for object 8 of 8 (seed 11)"}
    ]
