"""The eval-push command: its metrics and plot, and a short run in the twin."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import cv2
import numpy as np
import pytest

from behaviours.commands.eval_push import (
    Collected,
    EvalPushConfig,
    Fig6Point,
    ObjectTrial,
    PushRow,
    halve,
    hidden_pixels,
    learned_view,
    learned_view_tilt_xyzw,
    learned_view_yaw_deg,
    learning_pushes,
    occluders,
    ratio_fp,
    relocalisation_ok,
    summarise,
    table_one_scenes,
    without_objects,
)
from behaviours.plotting import plot_fig6
from bus.errors import InputError
from perception.push.cloud import organise
from perception.push.hypotheses import hypothesis_from_pixels

from . import push_scenes as ps


def test_ratio_and_false_positive_rate() -> None:
    labels = np.zeros((4, 4), dtype=np.int32)
    labels[:2, :2] = 5
    seg = np.zeros((4, 4), dtype=bool)
    seg[0, :] = True  # 2 on the object, 2 off it
    assert ratio_fp(seg, labels, 5) == (0.5, 0.5)
    assert ratio_fp(np.zeros((4, 4), bool), labels, 5) == (0.0, 0.0)


def test_halving_keeps_points_in_place() -> None:
    f = ps.scene()
    h = halve(f)
    assert h.shape == (f.shape[0] // 2, f.shape[1] // 2)
    full, half = organise(f), organise(h)
    np.testing.assert_allclose(
        half.points_world.reshape(*h.shape, 3)[10, 20],
        full.points_world.reshape(*f.shape, 3)[20, 40],
        atol=1e-9,
    )


def _pushed_red_box() -> tuple[Any, Any, np.ndarray]:
    """The synthetic push of the red box: before frame, its hypothesis, its points after."""
    before, after = ps.push_pair(0.07, 0.03, 0.4)
    cb, ca = organise(before), organise(after)
    assert before.labels is not None and after.labels is not None
    pix = np.flatnonzero((before.labels.reshape(-1) == 1) & cb.valid)
    hyp = hypothesis_from_pixels(cb, pix, "test", 1)
    return before, hyp, ca.points_world[(after.labels.reshape(-1) == 1) & ca.valid]


def test_relocalisation_check_uses_where_the_points_land() -> None:
    before, hyp, on_obj = _pushed_red_box()
    assert relocalisation_ok(ps.gt_motion(ps.RED, 0.07, 0.03, 0.4), hyp, before.labels, on_obj, 1)
    assert not relocalisation_ok(np.eye(4), hyp, before.labels, on_obj, 1)
    assert relocalisation_ok(np.eye(4), hyp, before.labels, on_obj, 7) is None


def test_relocalisation_check_judges_only_points_still_in_view() -> None:
    before, hyp, on_obj = _pushed_red_box()
    seen = on_obj[on_obj[:, 0] < np.median(on_obj[:, 0])]  # half the object hidden after
    T_gt = ps.gt_motion(ps.RED, 0.07, 0.03, 0.4)
    assert not relocalisation_ok(T_gt, hyp, before.labels, seen, 1)  # hidden points count
    assert relocalisation_ok(T_gt, hyp, before.labels, seen, 1, T_true=T_gt)
    assert not relocalisation_ok(np.eye(4), hyp, before.labels, seen, 1, T_true=T_gt)
    off = T_gt.copy()
    off[:3, 3] += [0.02, 0.0, 0.0]
    assert not relocalisation_ok(off, hyp, before.labels, seen, 1, T_true=T_gt)


@pytest.mark.slow
def test_fig6_plot_is_written(tmp_path: Path) -> None:
    rows = [Fig6Point(1, 0.7, 0.02, 5), Fig6Point(2, 0.9, 0.04, 4)]
    out = tmp_path / "fig6.png"
    plot_fig6(rows, out)
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 300 and img.shape[1] > 500
    b, g, r = (img[:, :, c].astype(int) for c in range(3))
    assert ((r > 180) & (g < 90) & (b < 90)).any()  # the red line: segmentation ratio
    assert ((g > 100) & (r < 90) & (b < 90)).any()  # the green line: false positives


def test_fig6_counts_the_objects_behind_each_mean() -> None:
    from behaviours.commands.eval_push.results import fig6_points

    def trial(ratios: list[float]) -> ObjectTrial:
        rows = [PushRow(k + 1, r, 0.0, "pushed") for k, r in enumerate(ratios)]
        return ObjectTrial("s", 1, rows)

    points = fig6_points([trial([0.5, 1.0]), trial([0.7])], 2)
    assert [(p.push, p.n) for p in points] == [(1, 2), (2, 1)]
    assert points[0].segmentation_ratio == pytest.approx(0.6)
    assert points[1].to_json()["n"] == 1


def _pose(x: float, y: float, yaw_deg: float, tilt_deg: float = 0.0) -> np.ndarray:
    a, t = np.radians(yaw_deg), np.radians(tilt_deg)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Rx
    T[:3, 3] = (x, y, 0.65)
    return T


def test_the_learned_view_is_the_pushes_turn_less_the_bearing_change() -> None:
    cam = np.array([1.0, 0.0])
    start = _pose(0.5, 0.0, 20.0, tilt_deg=90.0)  # a model lying on its side: yaw is about z
    # pushed straight away from the camera and turned 30°: the same bearing
    assert learned_view_yaw_deg(20.0, (0.5, 0.0), start, _pose(0.4, 0.0, 50.0, 90.0), cam) == (
        pytest.approx(50.0)
    )
    # pushed sideways without turning: seen 45° more from the side, so turned back 45°
    # at its place to show the camera the same face
    assert learned_view_yaw_deg(20.0, (0.5, 0.0), start, _pose(0.5, -0.5, 20.0, 90.0), cam) == (
        pytest.approx(20.0 - 45.0)
    )


def test_a_model_learned_lying_down_is_laid_so_at_its_place() -> None:
    from scipy.spatial.transform import Rotation

    cam = np.array([1.0, 0.0])
    start = _pose(0.5, 0.0, 20.0)
    learned = _pose(0.5, -0.5, 70.0, tilt_deg=90.0)  # pushed sideways, toppled and turned
    yaw = learned_view_yaw_deg(20.0, (0.5, 0.0), start, learned, cam)
    tilt = learned_view_tilt_xyzw(yaw, (0.5, 0.0), learned, cam)
    placed = Rotation.from_euler("z", yaw, degrees=True) * Rotation.from_quat(tilt)
    # as learned, turned by the bearing change (-45°)
    want = Rotation.from_euler("z", -45, degrees=True) * Rotation.from_matrix(learned[:3, :3])
    assert (want.inv() * placed).magnitude() < 1e-9


def test_an_object_that_fell_over_and_rolled_when_dropped_is_put_back_where_it_lay() -> None:
    from scipy.spatial.transform import Rotation

    cam = np.array([1.0, 0.0])
    # settled 3 mm from its scene place, upright, and pushed without toppling: as before
    start = _pose(0.503, 0.0, 20.0)
    xy, yaw, tilt = learned_view((0.5, 0.0), 20.0, start, _pose(0.4, 0.0, 50.0), cam)
    assert xy == (0.5, 0.0) and tilt is None
    assert yaw == pytest.approx(50.0)  # the pushes' turn; the same bearing
    # fell over when dropped and rolled 11 cm; pushed on, still lying: laid so where it lay
    start = _pose(0.5, 0.11, 20.0, tilt_deg=90.0)
    learned = _pose(0.45, 0.11, 35.0, tilt_deg=90.0)
    xy, yaw, tilt = learned_view((0.5, 0.0), 20.0, start, learned, cam)
    assert xy == pytest.approx((0.5, 0.11))
    assert tilt is not None
    placed = Rotation.from_euler("z", yaw, degrees=True) * Rotation.from_quat(tilt)
    # as learned, turned by the change of bearing from where it was learned to its place
    shift = np.arctan2(0.11, -0.5) - np.arctan2(0.11, -0.55)
    want = Rotation.from_euler("z", shift) * Rotation.from_matrix(learned[:3, :3])
    assert (want.inv() * placed).magnitude() < 1e-9
    # upright from the start, leaning 15° on a neighbour when learned: stands as modelled
    leaning = _pose(0.45, 0.0, 20.0, tilt_deg=15.0)
    assert learned_view((0.5, 0.0), 20.0, _pose(0.5, 0.0, 20.0), leaning, cam)[2] is None


def test_the_model_is_learned_from_the_first_two_pushes_the_hand_made() -> None:
    assert learning_pushes(["pushed", "pushed", "pushed"]) == [0, 1]
    # two pushes stopped on contact while lowering: the third is the first push made
    contact = "contact: contact during lower at 16.1 N"
    assert learning_pushes([contact, contact, "pushed (try 2)"]) == [2]
    assert learning_pushes([contact, "pushed", "refused: beyond reach; pushed"]) == [1]
    assert learning_pushes(["refused: out of reach", contact]) == []


def test_a_view_that_hides_the_object_is_no_test() -> None:
    from perception.push.tracker import TrackerConfig

    least = TrackerConfig().hypotheses.min_points
    labels = np.zeros((20, 2 * least), np.int32)
    labels[:2, : least - 1] = 3  # 2 * (least - 1) pixels of object 3, 0 of object 2
    assert hidden_pixels(labels, 2) == 0
    assert hidden_pixels(labels, 3) is None
    labels[1] = 0
    assert hidden_pixels(labels, 3) == least - 1
    assert hidden_pixels(None, 3) == 0


def test_occluders_are_the_objects_hiding_part_of_what_the_camera_sees_alone() -> None:
    alone = np.zeros((10, 10), bool)
    alone[2:8, 2:8] = True  # 36 pixels of object 2 when it is the only one
    labels = np.zeros((10, 10), np.int32)
    labels[2:8, 2:8] = 2
    labels[7, 2:8] = 3  # object 3 hides 6 of them (17 %)
    labels[2, 2] = 4  # object 4 one (3 %)
    labels[0, :] = 5  # object 5 shows beside it, hiding nothing
    labels[3, 3] = 0  # a pixel of the table is no object
    assert occluders(alone, labels, 2) == [3]
    assert occluders(alone, labels, 2, min_share=0.02) == [3, 4]
    assert occluders(np.zeros_like(alone), labels, 2) == []


@pytest.mark.slow
def test_objects_left_out_of_a_view_renumber_the_labels() -> None:
    from sim.random_scenes import random_scene

    scene = random_scene(4, 5)
    out, label, copies = without_objects(scene, 2, [1, 4], {3, 4})
    assert out.objects == (scene.objects[1], scene.objects[2])
    assert label == 2 and copies == {2}  # the copy left out is no copy in the view
    assert without_objects(scene, 0, [], {1}) == (scene, 1, {1})
    with pytest.raises(InputError, match="its own view"):
        without_objects(scene, 2, [3], {3})


@pytest.mark.sim
@pytest.mark.slow
def test_the_similar_and_different_views_leave_out_what_hides_the_object(tmp_path: Path) -> None:
    """A big block between the object and the camera is left out of the learned and turned
    views (the paper's "partly occluded by other objects" is the occluded view's condition);
    an object beside it stays, and the dumped frames carry the object's label in them."""
    from behaviours.commands.eval_push import (
        OPPOSITE_CAMERA,
        Episode,
        PushSetup,
        recognition_trials,
    )
    from behaviours.config import AppConfig
    from perception.push.descriptor import learn
    from sim.scene import ObjectSpec, Scene
    from sim.twin import Twin
    from sim.twin_config import TwinConfig

    cube = "pybullet_data:cube_small.urdf"
    me = ObjectSpec(cube, (0.55, 0.0), 10.0, 1.5, (0.85, 0.15, 0.15, 1.0))
    block = ObjectSpec(cube, (0.68, 0.0), 0.0, 3.0, (0.2, 0.3, 0.8, 1.0))
    beside = ObjectSpec(cube, (0.55, 0.2), 0.0, 1.5, (0.2, 0.7, 0.3, 1.0))
    scene = Scene(objects=(block, me, beside), name="blocked")
    args = EvalPushConfig(scene_camera=False, full_res=False)
    with Twin(scene, config=TwinConfig(idle_speed_factor=0.0)) as twin:
        setup = PushSetup.of(AppConfig(), args, float(twin.config.table_top_z_m))
        ep = Episode(twin, args, setup)
        seen = ep.reset(Scene(objects=(me,), name="alone"))
        assert seen.labels is not None and seen.T_world_cam[0, 3] == pytest.approx(
            OPPOSITE_CAMERA[0][0]
        )
        model = learn(organise(seen), seen.labels.reshape(-1) == 1)
        blocked = ep.reset(scene)
        assert blocked.labels is not None
        hid = occluders(seen.labels == 1, blocked.labels, 2)
        assert hid == [1]  # the block hides part of it where the scene puts it
        ep.reset(scene)
        rec, _, cleared = recognition_trials(ep, scene, 1, model, None, tmp_path / "t")
        # nothing hides the object beside: its views keep every object
        ep.reset(scene)
        _, _, none = recognition_trials(ep, scene, 2, model, None, tmp_path / "u")
    assert none == {}
    z = np.load(tmp_path / "u_similar_view.npz")
    assert int(z["label"]) == 3 and {1, 3} <= set(np.unique(z["labels"]))
    assert set(cleared) == {"similar_view", "different_view"}
    assert cleared["similar_view"] == [cube]
    assert rec["similar_view"]
    z = np.load(tmp_path / "t_similar_view.npz")
    assert int(z["label"]) == 1 and list(z["copies"]) == [1]  # the block gone: it is label 1
    assert set(np.unique(z["labels"])) == {0, 1, 2}  # the object and the one beside it
    z = np.load(tmp_path / "t_occluded.npz")
    assert int(z["label"]) == 2  # the occluded view keeps every object


@pytest.mark.slow
def test_table_one_scenes_turn_the_object_to_the_view_it_was_learned_from() -> None:
    from sim.random_scenes import random_scene

    scene = random_scene(3, 5)
    out = table_one_scenes(scene, 1, yaw_deg=33.0)
    assert set(out) == {"similar_view", "different_view", "occluded", "false_positive"}
    for cond, turn in (("similar_view", 33.0), ("different_view", 123.0), ("occluded", 33.0)):
        objs = out[cond].objects
        assert objs[1].yaw_deg == pytest.approx(turn)
        assert objs[1].position == scene.objects[1].position
        assert [o.yaw_deg for i, o in enumerate(objs[:3]) if i != 1] == [
            o.yaw_deg for i, o in enumerate(scene.objects) if i != 1
        ]
    assert len(out["occluded"].objects) == 4 and len(out["similar_view"].objects) == 3
    assert table_one_scenes(scene, 1)["similar_view"].objects[1].yaw_deg == pytest.approx(
        scene.objects[1].yaw_deg
    )
    # a learned yaw of 270.4 (the scene's and the pushes' turn) plus the quarter turn is 360.4,
    # which a scene refuses: the same view, wrapped into [-180, 180)
    late = table_one_scenes(scene, 1, yaw_deg=270.4)
    assert late["different_view"].objects[1].yaw_deg == pytest.approx(0.4)
    assert late["similar_view"].objects[1].yaw_deg == pytest.approx(-89.6)
    tilt = (0.5, 0.5, 0.5, 0.5)
    lying = table_one_scenes(scene, 1, 33.0, tilt)
    assert all(lying[c].objects[1].tilt_xyzw == tilt for c in ("similar_view", "occluded"))
    assert all(o.tilt_xyzw is None for o in lying["false_positive"].objects)
    moved = table_one_scenes(scene, 1, 33.0, None, (0.61, -0.07))
    for cond in ("similar_view", "different_view", "occluded"):
        assert moved[cond].objects[1].position == (0.61, -0.07)
    # the occluder stands between the camera and where the object is put back
    occ = np.array(moved["occluded"].objects[-1].position)
    assert np.linalg.norm(occ - (0.61, -0.07)) == pytest.approx(0.085)


def _one_push(out: Path) -> list[str]:
    """eval-push arguments: one object of a random scene, one trial, one push."""
    return [
        "eval", "push", "--random", "1", "--objects", "2", "--max-objects", "1",
        "--trials", "1", "--pushes", "1", "--no-open3d", "--no-recognition",
        "--json", str(out),
    ]  # fmt: skip


@pytest.mark.sim
@pytest.mark.slow
def test_eval_push_runs_in_the_twin(tmp_path: Path) -> None:
    from behaviours.cli import main

    out = tmp_path / "push.json"
    assert main(_one_push(out)) == 0
    res = json.loads(out.read_text())
    assert set(res) >= {
        "per_push", "relocalisation_success", "seconds_per_analysis", "recognition"
    }  # fmt: skip
    assert res["per_push"][0]["push"] == 1
    assert 0.0 <= res["per_push"][0]["segmentation_ratio"] <= 1.0
    assert set(res["recognition"]) == {
        "similar_view",
        "different_view",
        "occluded",
        "false_positive",
        "after_push_3",
    }
    assert out.with_suffix(".png").is_file()


@pytest.mark.sim
@pytest.mark.slow
def test_eval_push_replays_exactly_in_lockstep(tmp_path: Path) -> None:
    """The default lockstep twin: two runs of the same trial give the same figures, however
    long the analysis took (a free-running twin lets objects settle for as long as that)."""
    from behaviours.cli import main

    def run(name: str) -> list[dict[str, object]]:
        out = tmp_path / f"{name}.json"
        assert main(_one_push(out)) == 0
        res = json.loads(out.read_text())
        assert res["details"]["twin"] == "lockstep"
        rows = [dict(r) for o in res["details"]["objects"] for r in o["per_push"]]
        for r in rows:
            r.pop("seconds", None)
        return rows

    first = run("a")
    assert first and first[0]["status"] == "pushed"
    assert run("b") == first


def test_objects_out_of_reach_are_no_pushed_objects_and_are_listed() -> None:
    def trial(label: int, ratio: float, far: bool) -> ObjectTrial:
        status = "refused: beyond reach" if far else "pushed"
        pushes = [PushRow(k + 1, ratio, 0.1 * ratio, status, out_of_reach=far) for k in range(2)]
        return ObjectTrial("s", label, pushes, name="box")

    rows = Collected()
    # out of reach at both pushes; at the second only (it was pushed once); never
    rows.objects = [trial(1, 0.0, True), trial(2, 0.8, False), trial(3, 0.6, False)]
    refused = rows.objects[1].per_push[1]
    refused.out_of_reach, refused.status = True, "refused: beyond reach"
    out = summarise(rows, 2, 0.0, free_running=False).to_json()
    # the second push of the second object was refused: it is not scored as a push
    assert [p["segmentation_ratio"] for p in out["per_push"]] == pytest.approx([0.7, 0.6])
    assert [p["n"] for p in out["per_push"]] == [2, 1]
    assert out["per_push"][0]["false_positive_rate"] == pytest.approx(0.07)
    assert out["details"]["out_of_reach_trials"] == ["s/1 box"]
    assert out["details"]["out_of_reach"] == ["s/1 box push 1", "s/1 box push 2", "s/2 box push 2"]
    d = out["details"]
    assert (d["pushes_tried"], d["pushes_made"], d["pushes_not_pushed"]) == (6, 3, 3)
    every = out["details"]["per_push_all_objects"]
    assert [p["segmentation_ratio"] for p in every] == pytest.approx([1.4 / 3, 0.6 / 3])


def test_a_refused_push_between_made_ones_is_no_push_and_the_next_made_one_is_scored() -> None:
    """Push 2 refused (not out of reach: stopped on contact), push 3 made: push 3 is the
    object's second push of Fig. 6; the refusal is listed with its status."""
    rows = Collected()
    pushes = [
        PushRow(1, 0.5, 0.2, "pushed"),
        PushRow(2, 1.0, 0.0, "contact: |force| 9 N > 8 N", out_of_reach=False),
        PushRow(3, 0.9, 0.05, "pushed (try 2)"),
    ]
    rows.objects = [ObjectTrial("s", 1, pushes, name="can")]
    out = summarise(rows, 3, 0.0, free_running=False).to_json()
    assert [p["segmentation_ratio"] for p in out["per_push"]] == pytest.approx([0.5, 0.9, 0.0])
    assert [p["n"] for p in out["per_push"]] == [1, 1, 0]
    assert out["details"]["not_made"] == ["s/1 can push 2: contact: |force| 9 N > 8 N"]
    assert out["details"]["out_of_reach"] == []
    from behaviours.commands.eval_push import tally_line

    line = tally_line(out["details"])
    assert line.startswith("pushes: 2 made of 3 tried; 1 not made otherwise (s/1 can push 2")


def test_an_object_showing_fewer_pixels_than_the_smallest_hypothesis_is_skipped() -> None:
    from behaviours.commands.eval_push import run_trial

    frame = ps.scene()
    labels = ps.lab(frame).copy()
    keep = np.flatnonzero(labels.reshape(-1) == 1)[:39]  # a sliver behind a taller object
    labels.reshape(-1)[np.setdiff1d(np.flatnonzero(labels.reshape(-1) == 1), keep)] = 0
    shown = dataclasses.replace(frame, labels=labels)
    from behaviours.commands.eval_push import PushSetup
    from behaviours.config import AppConfig

    setup = PushSetup.of(AppConfig(), EvalPushConfig(), 0.62)
    ep = SimpleNamespace(reset=lambda scene: shown, setup=setup)
    rows = Collected()
    scene = SimpleNamespace(name="s")
    run_trial(ep, scene, 0, EvalPushConfig(pushes=3), rows)  # type: ignore[arg-type]
    assert rows.skipped == ["s/1: not visible (39 pixels)"] and not rows.objects


def test_the_help_is_plain_text_with_every_default_shown() -> None:
    import argparse
    import re

    from behaviours.commands.eval_push import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    cmd = sub.choices["eval push"]
    text = cmd.format_help()
    assert "``" not in text and not re.search(r":(class|func|mod|data):", text)
    assert not re.search(r"seeds? \d{2,}", text)
    for action in cmd._actions:
        if action.option_strings and action.dest != "help":
            assert action.help is not None and "default" in action.help, action.dest


def test_progress_says_object_i_of_n_and_the_time_left() -> None:
    from behaviours.commands.eval_push import progress_line

    line = progress_line(2, 5, 120.0, "clutter", 0)
    assert line.startswith("object 2 of 5 done: clutter #1")
    assert "2 min 00 s" in line and "about 3 min 00 s left" in line  # 60 s an object, 3 left
    assert "left" not in progress_line(5, 5, 300.0, "clutter", 4)


def test_each_object_says_when_it_starts() -> None:
    from behaviours.commands.eval_push import started_line

    assert started_line(1, 5, "clutter", 0, 2) == "object 1 of 5: started (clutter #1, 2 trial(s))"


def test_a_skipped_part_prints_skipped_not_zeros(capsys: pytest.CaptureFixture[str]) -> None:
    from behaviours.commands.eval_push import print_summary
    from behaviours.commands.eval_push.results import Collected, summarise

    print_summary(summarise(Collected(), 2, 1.0, False))
    out = capsys.readouterr().out
    assert "Open3D coloured-ICP comparison: skipped" in out
    assert "analysis per push: skipped" in out
    assert "recognition (Table I):" in out and "0.000" not in out.split("recognition")[1]
