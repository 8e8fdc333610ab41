"""Benchmark: push planning and Panda IK times.

Random box targets (3–15 cm, 2–25 cm tall) on a 70 × 90 cm table in front of one Panda (and of
two Pandas), a head camera opposite; plans and refusals are timed separately, and so are
single IK queries and the push choice over 20 hypotheses. Prints medians (and 95th
percentiles); also plans among three touching neighbours, with the obstacle map.

With ``--twin K`` it also plans and executes K rounds of pushes on the pybullet twin (a cube
and six YCB models, one object per scene at a random place) and prints how many were pushed,
the median displacement and how many toppled.

    .venv/bin/python bench/bench_manipulation.py [--n 200] [--seed 0] [--twin 0]
"""

from __future__ import annotations

import sys
from pathlib import Path

# this checkout's code, not whichever copy is installed in the environment
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import argparse
import time

import numpy as np

from manipulation.choice import ChoiceConfig, Hypothesis, choose_push
from manipulation.kinematics import ArmModel
from manipulation.planner import (
    CameraModel,
    PushRefusedError,
    PushTarget,
    Workspace,
    obstacle_map,
    plan_push,
    reachability_check,
)


def _arm(arm_id: str, y: float, yaw: float) -> ArmModel:
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[1, 3] = y
    return ArmModel(arm_id, T)


def _camera() -> CameraModel:
    eye, target = np.array([1.45, 0.0, 0.85]), np.array([0.55, 0.0, 0.0])
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, eye
    K = np.array([[525.0, 0.0, 319.5], [0.0, 525.0, 239.5], [0.0, 0.0, 1.0]])
    return CameraModel(K, T, 640, 480)


def _stats(name: str, times_s: list[float]) -> None:
    if not times_s:
        print(f"{name:<34} (none)")
        return
    t = np.asarray(times_s) * 1e3
    print(
        f"{name:<34} n={len(t):4d}  median {np.median(t):7.2f} ms  "
        f"p95 {np.percentile(t, 95):7.2f} ms"
    )


def main() -> None:
    """Run the benchmark and print medians."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--twin", type=int, default=0, help="rounds of pushes on the twin")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    ws = Workspace(np.array([0.2, -0.45, 0.0]), np.array([0.9, 0.45, 0.6]))
    cam = _camera()
    one = [_arm("arm0", 0.0, 0.0)]
    two = [_arm("left", 0.4, -0.5), _arm("right", -0.4, 0.5)]
    targets = []
    for _ in range(args.n):
        size, height = rng.uniform(0.03, 0.15), rng.uniform(0.02, 0.25)
        c = np.array([rng.uniform(0.25, 0.85), rng.uniform(-0.4, 0.4), height / 2])
        targets.append(PushTarget.from_centroid(c, np.array([size, size, height])))
    for label, arms in (("1 arm", one), ("2 arms", two)):
        planned, refused = [], []
        for t in targets:
            t0 = time.perf_counter()
            try:
                plan_push(t, arms, ws, cam)
                planned.append(time.perf_counter() - t0)
            except PushRefusedError:
                refused.append(time.perf_counter() - t0)
        _stats(f"plan_push, {label}: planned", planned)
        _stats(f"plan_push, {label}: refused", refused)
        _stats(f"plan_push, {label}: all", planned + refused)
    # Cluttered: each target with four neighbours touching it (gap 0-8 mm), seen from above.
    cluttered, blocked = [], 0
    for t in targets[: max(1, args.n // 4)]:
        c, half = t.centre_world, t.half_extent_m
        tops = []
        for side in rng.permutation(4)[:3]:
            d = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]][side], dtype=np.float64)
            n_half = rng.uniform(0.02, 0.06)
            centre = c[:2] + d * (half[:2] @ np.abs(d) + n_half + rng.uniform(0, 0.008))
            g = np.linspace(-n_half, n_half, 7)
            h = rng.uniform(0.03, 0.2)
            tops += [[centre[0] + x, centre[1] + y, h] for x in g for y in g]
        obstacles = obstacle_map(np.asarray(tops), ws, t)
        t0 = time.perf_counter()
        try:
            plan_push(t, one, ws, cam, obstacles=obstacles)
        except PushRefusedError:
            blocked += 1
        cluttered.append(time.perf_counter() - t0)
    _stats(f"plan_push, 1 arm, cluttered (refused {blocked})", cluttered)
    ik = []
    arm = one[0]
    for _ in range(args.n):
        r, a = rng.uniform(0.3, 0.7), rng.uniform(-1.0, 1.0)
        p = np.array([r * np.cos(a), r * np.sin(a), rng.uniform(0.03, 0.4)])
        t0 = time.perf_counter()
        arm.ik_world(p)
        ik.append(time.perf_counter() - t0)
    _stats("Panda DLS IK (one query)", ik)
    reachable = reachability_check(one)
    choice = []
    for _ in range(max(1, args.n // 10)):
        hyps = [
            Hypothesis(
                np.array([rng.uniform(0.25, 0.85), rng.uniform(-0.4, 0.4), 0.0])
                + rng.random((300, 3)) * [0.06, 0.06, 0.08],
                hypothesis_id=i,
            )
            for i in range(20)
        ]
        t0 = time.perf_counter()
        choose_push(hyps, ChoiceConfig(), reachable)
        choice.append(time.perf_counter() - t0)
    _stats("choose_push (20 hypotheses)", choice)
    if args.twin > 0:
        _twin_pushes(args.twin, args.seed)


TWIN_MODELS = (
    ("pybullet_data:cube_small.urdf", 1.6),
    ("pybullet_data:cube_small.urdf", 1.2),
    ("ycb:005_tomato_soup_can", 1.0),
    ("ycb:010_potted_meat_can", 1.0),
    ("ycb:003_cracker_box", 1.0),
    ("ycb:006_mustard_bottle", 1.0),
    ("ycb:025_mug", 1.0),
    ("ycb:061_foam_brick", 1.0),
)


def _twin_pushes(rounds: int, seed: int) -> None:
    """Plan and execute pushes on the twin; print outcomes, displacement and toppling."""
    from manipulation.executor import ExecStatus, execute_plan
    from sim.scene import TABLE_TOP_Z_M, ObjectSpec, Scene
    from sim.twin import Twin

    rng = np.random.default_rng(seed)
    z0 = TABLE_TOP_Z_M
    ws = Workspace(np.array([0.2, -0.5, z0]), np.array([0.9, 0.5, z0 + 0.5]))
    outcomes: dict[str, int] = {}
    moved, toppled, times = [], 0, []
    for _ in range(rounds):
        for i, (model, scale) in enumerate(TWIN_MODELS):
            pos = (float(rng.uniform(0.35, 0.7)), float(rng.uniform(-0.3, 0.3)))
            spec = ObjectSpec(model, pos, yaw_deg=float(rng.uniform(0, 90)), scale=scale)
            with Twin(Scene((spec,), seed=i)) as twin:
                twin.run_for(0.5)
                T0 = twin.ground_truth().objects[0].T_world_obj
                with twin.locked() as client:  # the object's box stands in for a hypothesis
                    lo, hi = client.getAABB(twin.objects[0])
                st = twin.arm.state()
                arm = ArmModel.from_state("arm0", st.q, st.T_world_ee)
                cam = CameraModel(twin.head.K, twin.head.T_world_cam, 640, 480)
                t0 = time.perf_counter()
                try:
                    plan = plan_push(PushTarget(np.array(lo), np.array(hi)), [arm], ws, cam)
                except PushRefusedError:
                    outcomes["refused"] = outcomes.get("refused", 0) + 1
                    continue
                times.append(time.perf_counter() - t0)
                rep = execute_plan(plan, ws, twin.arm.move, twin.arm.home, twin.ft.read)
                twin.run_for(0.5)
                T1 = twin.ground_truth().objects[0].T_world_obj
            outcomes[rep.status.value] = outcomes.get(rep.status.value, 0) + 1
            if rep.status is ExecStatus.PUSHED:
                moved.append(float(np.linalg.norm(T1[:2, 3] - T0[:2, 3])))
                toppled += int(float(T1[:3, 2] @ T0[:3, 2]) < np.cos(np.radians(20)))
    print(f"twin pushes: {outcomes}")
    if moved:
        d = np.asarray(moved) * 100
        print(
            f"twin displacement: median {np.median(d):.1f} cm, min {d.min():.1f} cm, "
            f">= 10 cm: {int(np.sum(d >= 10))}/{len(d)}; toppled: {toppled}/{len(d)}"
        )
    _stats("plan_push on the twin", times)


if __name__ == "__main__":
    main()
