"""Pushes replayed offline from an ``eval push --dump`` folder: the dumped frames loaded, a fresh
push tracker fed them as the evaluation does (:func:`replay`), and Table I replayed from the
dumped views (:func:`replay_recognition`) — seconds instead of a twin run.
``bench/bench_push_offline.py`` is their command line; the dump's layout is described there.
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from behaviours.commands.eval_push.episode import hidden_pixels
from behaviours.commands.eval_push.frames import ratio_fp, relocalisation_ok
from behaviours.commands.eval_push.results import learning_pushes, out_of_reach
from behaviours.commands.eval_push.table_one import recognised
from bus.messages import RgbdFrame
from perception.push.cloud import organise
from perception.push.descriptor import DescriptorConfig, ObjectModel, learn_after_push
from perception.push.session import tracked_outcome
from perception.push.tracker import PushTracker, TrackerConfig, pushed_hypothesis
from perception.push.types import Hypothesis, PushAnalysis

STEM = re.compile(r"^(?P<index>\d+)_(?P<scene>.+)_obj(?P<label>\d+)$")


def load(path: Path) -> tuple[RgbdFrame, int, np.ndarray | None, np.ndarray | None]:
    """A dumped frame, the id of the hypothesis pushed first, the object's pose and the
    intended displacement of the push before the frame (each None when not recorded)."""
    z = np.load(path)
    labels = z["labels"] if z["labels"].size else None
    frame = RgbdFrame(
        rgb=z["rgb"], depth=z["depth"], K=z["K"], T_world_cam=z["T_world_cam"], labels=labels
    )
    pose = np.asarray(z["T_world_obj"]) if "T_world_obj" in z.files else None
    push = np.asarray(z["push_vector_world"]) if "push_vector_world" in z.files else None
    return frame, int(z["pushed_id"]), pose, push


def label_shift_m(before: RgbdFrame, after: RgbdFrame, label: int) -> float:
    """Shift of the centroid of the object's labelled points, metres (motion estimate)."""
    assert before.labels is not None and after.labels is not None
    cb, ca = organise(before), organise(after)
    pb = cb.points_world[(before.labels.reshape(-1) == label) & cb.valid]
    pa = ca.points_world[(after.labels.reshape(-1) == label) & ca.valid]
    if len(pb) == 0 or len(pa) == 0:
        return 0.0
    return float(np.linalg.norm(pa.mean(axis=0) - pb.mean(axis=0)))


def choose(hyps: list[Hypothesis], labels: np.ndarray | None, label: int) -> int | None:
    """Id of the hypothesis eval-push pushes: most points on the object, at least half on it."""
    if labels is None:
        return None
    return pushed_hypothesis(hyps, labels.reshape(-1) == label)


def trials(dump: Path) -> Iterator[tuple[Path, str, int, int]]:
    """The object trials dumped in ``dump``: the frame before the first push, the trial's file
    stem, its index in the run and the object's label."""
    for p0 in sorted(dump.glob("*_push0.npz")):
        stem = p0.name[: -len("_push0.npz")]
        m = STEM.match(stem)
        if m is not None:
            yield p0, stem, int(m["index"]), int(m["label"])


def start(
    p0: Path, label: int, config: TrackerConfig
) -> tuple[PushTracker, int, RgbdFrame, np.ndarray | None]:
    """A tracker on a trial's first frame, the id of the hypothesis to push, the frame and
    the object's pose."""
    frame, pushed_id, pose, _ = load(p0)
    tracker = PushTracker(config)
    hyps = tracker.observe_before(frame)
    # the hypothesis the evaluation would push with this code (the dumped id names one
    # of the hypotheses of the code that made the dump)
    chosen = choose(hyps, frame.labels, label)
    if chosen is not None:
        pushed_id = chosen
    return tracker, pushed_id, frame, pose


def replay(
    dump: Path, config: TrackerConfig, moved_json: dict[int, list[float]], verbose: bool
) -> list[dict[str, Any]]:
    """Rows (one per push) of every object trial in ``dump``."""
    rows: list[dict[str, Any]] = []
    for p0, stem, index, label in trials(dump):
        tracker, pushed_id, frame, pose = start(p0, label, config)
        before = frame
        k = 1
        while (pk := dump / f"{stem}_push{k}.npz").exists():
            after, _, pose_after, push = load(pk)
            t0 = time.perf_counter()
            c0 = time.process_time()
            a = tracker.observe_after(
                after, None if tracker.tracked else pushed_id, push_vector=push
            )
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            assert after.labels is not None and before.labels is not None
            seg = a.segment_mask if a.segment_mask is not None else np.zeros(1, bool)
            ratio, fp = ratio_fp(seg, after.labels, label)
            T_true = None
            if pose is not None and pose_after is not None:
                T_true = pose_after @ np.linalg.inv(pose)
                moved = float(np.linalg.norm(pose_after[:3, 3] - pose[:3, 3]))
            elif index in moved_json and len(moved_json[index]) >= k:
                moved = moved_json[index][k - 1]
            else:
                moved = label_shift_m(before, after, label)
            row: dict[str, Any] = {
                "stem": stem,
                "push": k,
                "ratio": ratio,
                "fp": fp,
                "moved_m": moved,
                "changed": a.changed,
                "wall_s": wall,
                "cpu_s": cpu,
                "reloc": None,
            }
            o = tracked_outcome(a)
            if o is not None and o.before is not None:
                ca = organise(after)
                on_obj = ca.points_world[(after.labels.reshape(-1) == label) & ca.valid]
                row["reloc"] = relocalisation_ok(
                    o.T_motion, o.before, before.labels, on_obj, label, T_true=T_true
                )
            rows.append(row)
            if verbose:
                print(
                    f"{stem} push {k}: moved {moved * 100:5.1f} cm ratio {ratio:.3f} "
                    f"fp {fp:.3f} reloc {row['reloc']} {wall:.2f} s — {a.message}",
                    flush=True,
                )
            before, pose = after, pose_after
            k += 1
    return rows


#: Table I's conditions, in the eval's order (false positives: found at all, in the scene
#: without the object).
#: ``after_push_3``: in dumps made before it was scored apart, ``similar_view`` holds that frame
CONDITIONS = ("similar_view", "different_view", "occluded", "false_positive", "after_push_3")


def load_table_one(
    dump: Path, stem: str, label: int
) -> dict[str, tuple[RgbdFrame, set[int] | None, int]]:
    """A trial's dumped Table I frames with the labels a recognition may land on (None for
    the scene without the object: anything found there counts) and the object's own label
    (``label`` unless the eval left objects out of the view and saved another); absent
    conditions left out."""
    out: dict[str, tuple[RgbdFrame, set[int] | None, int]] = {}
    for cond in CONDITIONS:
        path = dump / f"{stem}_{cond}.npz"
        if not path.exists():
            continue
        frame, _, _, _ = load(path)
        z = np.load(path)
        if "copies" not in z.files:
            raise ValueError(f"{path}: no 'copies' (written by an older eval-push --dump)")
        copies = {int(c) for c in z["copies"]}
        own = int(z["label"]) if "label" in z.files else label
        out[cond] = (frame, None if cond == "false_positive" else copies, own)
    return out


def why_missed(ok: bool, cond: str, detail: dict[str, Any]) -> str:
    """One line on a recognition's outcome in ``cond`` and the check behind it."""
    rec = detail["recognition"]
    c = rec.check
    check = (
        "no check"
        if c is None
        else f"vis {c.visible:.2f} d {c.score_m * 1000:.1f} mm in {c.inliers:.2f} "
        f"viol {c.violations:.2f} (own colour {c.colour_violations:.2f}) out {c.outside:.2f} "
        f"lift {c.lift_m * 1000:.1f} mm sunk {c.sunk:.2f}"
    )
    if not rec.found:
        what = "not found"
    elif cond == "false_positive":
        what = "found (false positive)"
    elif ok:
        what = f"found on label {detail['landed']}"
    else:
        what = f"found on the wrong object (label {detail['landed']})"
    return f"{what}; inter {rec.intersection:.2f}, {check}"


def learn_as_eval(
    pushes: list[tuple[RgbdFrame, PushAnalysis]], label: int, dconfig: DescriptorConfig
) -> tuple[ObjectModel | None, str]:
    """The Table I model learned from the pushes' analyses as the eval learns it, and a note
    of each push's segmentation (ratio, false-positive rate) and of the push learned from
    (the last one whose segmentation made or changed the model); ``push-k`` is the k-th of
    ``pushes`` (the pushes made)."""
    model = None
    notes = []
    source = 0
    for k, (frame, a) in enumerate(pushes, start=1):
        new = learn_after_push(model, organise(frame), a, dconfig)
        if new is not model:
            source = k
        model = new
        assert frame.labels is not None
        seg = a.segment_mask if a.segment_mask is not None else np.zeros(1, bool)
        ratio, fp = ratio_fp(seg, frame.labels, label)
        notes.append(f"push-{k} mask ratio {ratio:.2f} fp {fp:.2f}")
    if source and model is not None:
        notes.append(
            f"model from push {source} (its own surface {model.outside_learned:.2f} outside "
            "its box)"
        )
    return model, "; ".join(notes)


def replay_recognition(
    dump: Path,
    config: TrackerConfig,
    dconfig: DescriptorConfig,
    verbose: bool,
    eval_json: dict[str, Any] | None = None,
) -> tuple[dict[str, list[bool]], int, list[tuple[str, str, bool, bool]]]:
    """Table I of every object trial in ``dump``, as ``interseg eval push`` scores it.

    The tracker is replayed up to the second push the hand made (push 2 unless one was
    refused or stopped on contact) and a model learned from the segmentations of the pushes
    made (from the first when the second did not verify the object moving, as the eval does)
    is looked for in
    the dumped Table I frames (scored by the eval's own ``recognised``); a trial without a
    model counts as a miss where the object is in view. Returns the outcomes per condition,
    the number of trials skipped (a model but no Table I frames: the eval had none) and, with
    the eval's JSON, ``(stem, condition, eval, replay)`` per outcome both have."""
    res: dict[str, list[bool]] = {c: [] for c in CONDITIONS}
    skipped = 0
    pairs: list[tuple[str, str, bool, bool]] = []
    objects = eval_json["details"]["objects"] if eval_json is not None else []
    # a trial without a model misses where the object is in view (after_push_3 in dumps
    # that score it)
    scored_apart = next(dump.glob("*_after_push_3.npz"), None) is not None
    missed = [
        c for c in CONDITIONS if c != "false_positive" and (c != "after_push_3" or scored_apart)
    ]
    for p0, stem, index, label in trials(dump):
        per_push = objects[index]["per_push"] if index < len(objects) else []
        if out_of_reach(per_push):  # never pushed: no pushed object of Table I, as in the eval
            if verbose:
                print(f"{stem} left out: every push refused, out of reach")
            continue
        # the eval learns from the first two pushes the hand made (from the JSON's statuses;
        # without it every push counts as made)
        statuses = [str(r["status"]) for r in per_push]
        made = [k + 1 for k in learning_pushes(statuses or ["pushed", "pushed"])]
        pushes = _replayed_pushes(dump, stem, p0, label, config, made)
        if not pushes and made:  # no push frames dumped
            continue
        # (no push made: no model, a miss as in the eval)
        model, mask_note = learn_as_eval(pushes, label, dconfig)
        tests = load_table_one(dump, stem, label)
        ev = objects[index].get("recognition") if index < len(objects) else None
        if model is None:
            for cond in missed:
                res[cond].append(False)
                if verbose:
                    print(f"{stem} {cond:15s} miss: no model; {mask_note}")
            if index < len(objects):  # the eval counts a trial without a model as missed
                pairs += [(stem, c, bool(ev.get(c)) if ev else False, False) for c in missed]
            continue
        if not tests:
            skipped += 1
            if verbose:
                print(f"{stem} skipped: a model but no Table I frames; {mask_note}")
            continue
        pairs += _score_table_one(stem, model, tests, ev, dconfig, res, verbose, mask_note)
    return res, skipped, pairs


def _replayed_pushes(
    dump: Path,
    stem: str,
    p0: Path,
    label: int,
    config: TrackerConfig,
    made: list[int],
) -> list[tuple[RgbdFrame, PushAnalysis]]:
    """The tracker replayed on the trial's dumped push frames up to the last of ``made`` (the
    pushes the hand made, 1-based); the frames and analyses of those pushes."""
    tracker, pushed_id, _, _ = start(p0, label, config)
    pushes: list[tuple[RgbdFrame, PushAnalysis]] = []
    for k in range(1, made[-1] + 1 if made else 1):
        pk = dump / f"{stem}_push{k}.npz"
        if not pk.exists():
            break
        after, _, _, push = load(pk)
        pid = None if tracker.tracked else pushed_id
        a = tracker.observe_after(after, pid, push_vector=push)
        if k in made:
            pushes.append((after, a))
    return pushes


def _score_table_one(
    stem: str,
    model: ObjectModel,
    tests: dict[str, tuple[RgbdFrame, set[int] | None, int]],
    ev: dict[str, Any] | None,
    dconfig: DescriptorConfig,
    res: dict[str, list[bool]],
    verbose: bool,
    mask_note: str,
) -> list[tuple[str, str, bool, bool]]:
    """Look for ``model`` in each visible Table I frame of the trial, appending each outcome
    to ``res``; ``(stem, condition, eval, replay)`` where the eval's record ``ev`` has one."""
    pairs: list[tuple[str, str, bool, bool]] = []
    for cond, (frame, labels, own) in tests.items():
        shown = None if labels is None else hidden_pixels(frame.labels, own)
        if shown is not None:  # no test, as in the eval
            if verbose:
                print(f"{stem} {cond:15s} left out: not visible ({shown} pixels)")
            continue
        detail: dict[str, Any] = {}
        ok = recognised(model, frame, labels, dconfig, detail)
        res[cond].append(ok)
        if ev is not None and cond in ev:
            pairs.append((stem, cond, bool(ev[cond]), ok))
        if verbose:
            mark = "miss" if ok == (cond == "false_positive") else "ok  "
            print(f"{stem} {cond:15s} {mark}: {why_missed(ok, cond, detail)}; {mask_note}")
    return pairs
