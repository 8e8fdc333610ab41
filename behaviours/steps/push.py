"""The leaves that push: where to, the push itself, tracking what moved, stopping the arm."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
from behaviours.leaves import Board, BusContext, Call, StepFailed
from behaviours.steps.decide import push_budget
from behaviours.steps.state import (
    PushedObject,
    SceneState,
    board_frame,
    board_get,
    board_scene,
    points_of,
    pushed_object,
    seen_through,
)
from bus.keys import Node
from bus.manipulation_msgs import PushOutcome, PushRequest, PushStatus
from bus.messages import Ack, ArmRequest, RgbdFrame
from bus.perception_msgs import (
    PushTrackPhase,
    PushTrackReply,
    PushTrackRequest,
)
from bus.wording import counted, prefixed
from manipulation.push_ask import PushMemory


def free_destination(
    st: SceneState, target: int, distance_m: float, lo: np.ndarray, hi: np.ndarray, n: int = 24
) -> np.ndarray | None:
    """Where to push ``target`` so it ends up away from the other segments.

    Candidates lie ``distance_m`` from the target's centroid (``n`` directions on the table,
    inside the workspace ``lo``…``hi`` with a margin); each is scored by how close the other
    segments come to the straight path of the push (centroid distance minus half their
    footprint); the best-scored one wins.

    Returns:
        (3,) float64 world point, or ``None`` when there is no other segment or no candidate.
    """
    seg = {s.id: s for s in st.segments}
    if target not in seg or len(seg) < 2:
        return None
    c = np.asarray(seg[target].centroid_world, np.float64)
    others = [
        (np.asarray(s.centroid_world[:2], np.float64), 0.5 * float(np.max(s.box_extent[:2])))
        for s in st.segments
        if s.id != target
    ]
    half = 0.5 * float(np.max(seg[target].box_extent[:2]))
    best, best_score = None, -np.inf
    for a in np.linspace(0.0, 2 * np.pi, n, endpoint=False):
        d = np.array([np.cos(a), np.sin(a)])
        end = c[:2] + distance_m * d
        margin = half + 0.02
        if np.any(end < lo[:2] + margin) or np.any(end > hi[:2] - margin):
            continue
        score = np.inf
        for centre, r in others:
            t = float(np.clip((centre - c[:2]) @ d, 0.0, distance_m))
            gap = float(np.linalg.norm(c[:2] + t * d - centre)) - r - half
            score = min(score, gap)
        if score > best_score:
            best, best_score = end, score
    if best is None:
        return None
    return np.array([best[0], best[1], c[2]], np.float64)


#: Stages of a push after which the object has been pushed, even if the push then failed.
PUSHED_STAGES = frozenset({"lift", "retreat"})


def scene_points(frame: RgbdFrame, lo: np.ndarray, hi: np.ndarray, stride: int = 2) -> np.ndarray:
    """(M, 3) float32 world points of ``frame`` over the workspace ``lo``…``hi`` (3,) each,
    above its table (``lo[2]``) and below its top: what the hand must keep clear of on a push.

    Every ``stride``-th pixel in x and y (the obstacle map's 1 cm cells need no more), so the
    request stays small.
    """
    mask = np.zeros(frame.shape, bool)
    mask[:: max(stride, 1), :: max(stride, 1)] = True
    pts = points_of(frame, mask)
    keep = np.all((pts[:, :2] >= lo[:2]) & (pts[:, :2] <= hi[:2]), axis=1)
    keep &= (pts[:, 2] > lo[2] + 0.005) & (pts[:, 2] <= hi[2])
    return np.ascontiguousarray(pts[keep], dtype=np.float32)


def push_points(bb: Board, st: SceneState, target: int) -> np.ndarray:
    """(N, 3) what a push of ``target`` pushes: the points of the object its tracking session
    follows, or the segment's own points when the session has none or its points are not
    where the object is now (the camera sees through most of those in view of the segmented
    frame: the object fell over or went where the session did not follow it)."""
    obj = pushed_object(bb)
    if obj is not None and len(obj.points_world) >= 10:
        in_view, through = seen_through(st.frame, obj.points_world)
        if through <= 0.5 * in_view:
            return obj.points_world
    return points_of(st.frame, st.labels == target)


def _push_request(cfg: AppConfig, bb: Board) -> PushRequest:
    """The ``manipulation/push`` request of the target (see :func:`push_call`)."""
    st = board_scene(bb)
    target = board_get(bb, bbk.TARGET)
    if target is None:
        raise StepFailed("nothing to push: no target segment")
    pts = push_points(bb, st, int(target))
    if len(pts) < 10:
        raise StepFailed(f"{st.describe(target)} has too few points to push ({len(pts)})")
    lo, hi = cfg.workspace.arrays()
    h, w = st.frame.shape
    bb.set(bbk.FRAME_BEFORE_PUSH, st.frame, overwrite=True)
    dest = None
    if cfg.workspace.push_into_free_space:
        dest = free_destination(st, int(target), cfg.workspace.push_distance_m, lo, hi)
    obj = pushed_object(bb)
    memory = obj.memory if obj is not None else PushMemory()
    pushes = int(board_get(bb, bbk.PUSHES, 0) or 0)
    ask = memory.ask(pts, keep_pushable=pushes + 1 < push_budget(bb))
    avoid = np.array(ask.avoid_directions_world, np.float64).reshape(-1, 2)
    turn = turn_from(bb, int(target))
    return PushRequest(
        lo,
        hi,
        target_points_world=pts,
        K=st.frame.K,
        T_world_cam=st.frame.T_world_cam,
        image_width=w,
        image_height=h,
        push_distance_m=cfg.workspace.push_distance_m,
        central_point_world=dest,
        scene_points_world=scene_points(st.frame, lo, hi),
        push_index=ask.push_index,
        keep_pushable=ask.keep_pushable,
        repeat=ask.repeat,
        avoid_directions_world=avoid if ask.repeat else None,
        turn_from_world=turn,
    )


def turn_from(bb: Board, target: int) -> np.ndarray | None:
    """(1, 2) the direction (x, y) of the last push of an object whose segment ``target``
    took another segment under that one push direction (``/segment/joined``: a neighbour
    pushed along, or a piece of it; a join or merge the perception service holds as a
    hypothesis until a push in another direction): the next push turns from it. None when
    the segment holds no such object."""
    sessions = set((board_get(bb, bbk.JOINED, {}) or {}).get(target, []))
    for event in reversed(list(board_get(bb, bbk.PUSH_EVENTS, []) or [])):
        if not isinstance(event, dict) or event.get("session") not in sessions:
            continue
        v = np.asarray(event.get("vector_m") or [0.0, 0.0], np.float64)[:2]
        if np.linalg.norm(v) > 1e-6:
            return (v / np.linalg.norm(v)).reshape(1, 2)
    return None


def has_pushed(out: PushOutcome) -> bool:
    """Whether the push moved the object: it pushed, or it failed after the push stage itself
    (lift, retreat)."""
    return out.status is PushStatus.PUSHED or (
        out.status is PushStatus.FAILED and out.stage in PUSHED_STAGES
    )


def pushes_made(events: list[Any]) -> int:
    """How many of the run's push events (``/push/events``) the hand made (as
    :func:`has_pushed`); the budget's count (``/budget/pushes``) also holds the pushes that met
    something on the way down or were stopped."""
    return sum(
        1
        for e in events
        if isinstance(e, dict)
        and (
            e.get("status") == PushStatus.PUSHED.value
            or (e.get("status") == PushStatus.FAILED.value and e.get("stage") in PUSHED_STAGES)
        )
    )


def moved_something(event: Any) -> bool:
    """Whether a push event's analysis accepted a motion: of the pushed object (``moved``) or
    of another object (``accepted`` hypotheses); a push the hand made that moved nothing, or
    one not analysed, did not."""
    if not isinstance(event, dict):
        return False
    return bool(event.get("moved")) or int(event.get("accepted") or 0) > 0


def pushes_moved(events: list[Any]) -> int:
    """How many of the run's push events moved something (:func:`moved_something`): the
    run's ``pushes``."""
    return sum(1 for e in events if moved_something(e))


def pushes_tally(events: list[Any], attempts: int) -> str:
    """``2 of 3 pushes so far moved something (1 moved nothing; 4 attempts)``: the run's
    pushes as the log says them, from its push events and the budget's count (``attempts``)."""
    made = pushes_made(events)
    moved = pushes_moved(events)
    out = f"{moved} of {counted(made, 'push')} so far moved something"
    notes = []
    if made > moved:
        notes.append(f"{made - moved} moved nothing")
    if attempts > made:
        notes.append(counted(attempts, "attempt"))
    return out + (f" ({'; '.join(notes)})" if notes else "")


def _count_push(bb: Board, target: int, out: PushOutcome) -> None:
    """Count a push that moved the arm (pushed, met something, or was stopped) in the
    budget's pushes and in the target's push attempts; a failed one is not counted."""
    moved_arm = has_pushed(out) or out.status in (PushStatus.CONTACT, PushStatus.STOPPED)
    pushes = int(board_get(bb, bbk.PUSHES, 0) or 0) + (1 if moved_arm else 0)
    bb.set(bbk.PUSHES, pushes, overwrite=True)
    if not moved_arm:
        return
    attempts = dict(board_get(bb, bbk.PUSH_ATTEMPTS, {}) or {})
    attempts[target] = attempts.get(target, 0) + 1
    bb.set(bbk.PUSH_ATTEMPTS, attempts, overwrite=True)


def _log_push(bb: Board, st: SceneState, target: int, out: PushOutcome) -> None:
    """Append the push to ``/push/events``."""
    events = list(board_get(bb, bbk.PUSH_EVENTS, []) or [])
    events.append(
        {
            "t": time.time(),
            "target": target,
            "target_name": st.describe(target),
            "status": out.status.value,
            "reason": out.reason,
            "arm": out.arm_id,
            "stage": out.stage,
            "vector_m": [round(float(v), 3) for v in out.push_vector_world],
            "step": st.step,
            "round": int(board_get(bb, bbk.ROUND, 0) or 0),
        }
    )
    bb.set(bbk.PUSH_EVENTS, events, overwrite=True)


def _push_reply(bb: Board, out: PushOutcome) -> str:
    """Take the push's outcome (see :func:`push_call`); fails when it did not push."""
    st = board_scene(bb)
    target = int(board_get(bb, bbk.TARGET) or 0)
    obj = pushed_object(bb)
    if obj is not None:  # what the next push of the object must know of this one
        obj.memory.record(
            push_points(bb, st, target),
            tuple((float(x), float(y)) for x, y in out.planned_directions_world),
            tuple((float(x), float(y)) for x, y in out.tried_directions_world),
        )
    _count_push(bb, target, out)
    bb.set(bbk.PUSH_OUTCOME, out, overwrite=True)
    _log_push(bb, st, target, out)
    what = f"push of {st.describe(target)}: {prefixed(out.status.value, out.reason)}"
    if out.status is PushStatus.STOPPED:
        # Someone stopped the arm (Ctrl-C, the wrench guard, an operator's arm/stop): the
        # run ends here; nothing pushes again. A push that failed inside manipulation (a
        # time-out, the arm's IK, a lost reply) is FAILED and the tree goes on.
        bb.set(bbk.VERDICT, prefixed("stopped", what), overwrite=True)
    if not has_pushed(out):
        raise StepFailed(what)
    d = float(np.linalg.norm(out.push_vector_world))
    done = f"pushed {st.describe(target)} by {d * 100:.0f} cm with {out.arm_id}"
    return done if out.status is PushStatus.PUSHED else f"{done}, then {out.reason}"


def push_call(cfg: AppConfig) -> Call:
    """``manipulation/push`` of the target: the points of the object its tracking session
    follows (the hypothesis standing for the segment, or the object verified so far; the
    segment's own points when it has none), with the segmented frame's points (see
    :func:`scene_points`) so the service plans around the other objects, and what the
    session's earlier pushes tell the service's retry policy (``manipulation.retry``: which
    push of the object it is, whether it is the last the budget allows, whether it repeats a
    push that moved nothing); counts the push and logs the event. Only a ``stopped`` push
    ends the run."""

    def stop_arms(bus: BusContext) -> None:
        bus.client(Node.ARM, "stop", Ack).request(ArmRequest("*"), cfg.timeouts.stop_s)

    return Call(
        Node.MANIPULATION,
        "push",
        PushOutcome,
        lambda bb: _push_request(cfg, bb),
        _push_reply,
        cfg.timeouts.push_s,
        reads=(
            bbk.CONFIG,
            bbk.SEGMENTATION,
            bbk.TARGET,
            bbk.PUSH_SESSION,
            bbk.PUSH_TRACKED,
            bbk.PUSHES,
            bbk.MOST_SEGMENTS,
            bbk.PUSH_EVENTS,
            bbk.PUSH_ATTEMPTS,
            bbk.JOINED,
        ),
        # (the verdict: a stopped push ends the run)
        writes=(
            bbk.FRAME_BEFORE_PUSH,
            bbk.PUSH_ATTEMPTS,
            bbk.PUSHES,
            bbk.PUSH_OUTCOME,
            bbk.PUSH_EVENTS,
            bbk.VERDICT,
        ),
        on_cancel=stop_arms,
        # the arm's driver (the arm and its force-torque sensor): a push sent while it is
        # away would fail at once; the leaf waits for it to come back
        waits_for=(Node.ARM, Node.FT),
    )


def track_target(bb: Board) -> str:
    """Continue the tracking session whose object is the target segment → ``/push/session``:
    the open session whose object's mask covers the segment's pixels with intersection over
    union ≥ 0.5, best first; fails when there is none (a new session begins)."""
    st = board_scene(bb)
    target = board_get(bb, bbk.TARGET)
    bb.set(bbk.PUSH_SESSION, None, overwrite=True)
    if target is None:
        raise StepFailed("no target segment")
    seg = st.labels == int(target)
    best, best_iou = None, 0.0
    for sid, obj in (board_get(bb, bbk.PUSH_TRACKED, {}) or {}).items():
        if not isinstance(obj, PushedObject) or obj.mask.shape != seg.shape:
            continue
        union = int(np.count_nonzero(obj.mask | seg))
        iou = float(np.count_nonzero(obj.mask & seg)) / float(max(union, 1))
        if iou > best_iou:
            best, best_iou = sid, iou
    if best is None or best_iou < 0.5:
        raise StepFailed(f"no tracking session follows {st.describe(int(target))}")
    bb.set(bbk.PUSH_SESSION, best, overwrite=True)
    return f"{best} follows {st.describe(int(target))} (IoU {best_iou:.2f})"


def begin_track_call(cfg: AppConfig) -> Call:
    """``perception/push_track`` begin on the segmented frame and the target segment → a new
    session in ``/push/tracked``, ``/push/session``."""

    def request(bb: Board) -> PushTrackRequest:
        st = board_scene(bb)
        target = board_get(bb, bbk.TARGET)
        if target is None:
            raise StepFailed("no target segment to track")
        mask = (st.labels == int(target)).astype(np.uint8)
        return PushTrackRequest(PushTrackPhase.BEGIN, frame=st.frame, target_mask=mask)

    def on_reply(bb: Board, reply: PushTrackReply) -> str:
        st = board_scene(bb)
        obj = PushedObject.of(reply, st.frame)
        seg = next((s for s in st.segments if s.id == board_get(bb, bbk.TARGET)), None)
        if seg is not None:  # the name its segment keeps (state.keep_names)
            obj.name, obj.named_points = seg.color, seg.n_points
        tracked = dict(board_get(bb, bbk.PUSH_TRACKED, {}) or {})
        tracked[obj.session_id] = obj
        bb.set(bbk.PUSH_TRACKED, tracked, overwrite=True)
        bb.set(bbk.PUSH_SESSION, obj.session_id, overwrite=True)
        target = board_get(bb, bbk.TARGET)
        on = f" on {st.describe(int(target))}" if target is not None else ""
        return f"{reply.session_id}{on}: {reply.message} ({reply.seconds:.1f} s)"

    return Call(
        Node.PERCEPTION,
        "push_track",
        PushTrackReply,
        request,
        on_reply,
        cfg.timeouts.track_s,
        reads=(bbk.SEGMENTATION, bbk.TARGET, bbk.PUSH_TRACKED),
        writes=(bbk.PUSH_TRACKED, bbk.PUSH_SESSION),
    )


def track_call(cfg: AppConfig) -> Call:
    """``perception/push_track`` after the push: the session's analysis of the new frame →
    ``/push/analysis``, the object in ``/push/tracked``, and in ``/push/verified`` while it is
    verified. The session ends (its descriptor kept by the service) when the push budget is
    spent."""

    def request(bb: Board) -> PushTrackRequest:
        sid = board_get(bb, bbk.PUSH_SESSION)
        if not sid:
            raise StepFailed("no tracking session for the push")
        out = board_get(bb, bbk.PUSH_OUTCOME)
        vector = None
        if isinstance(out, PushOutcome) and np.any(out.push_vector_world):
            vector = np.asarray(out.push_vector_world, dtype=np.float64)
        last = int(board_get(bb, bbk.PUSHES, 0) or 0) >= push_budget(bb)
        return PushTrackRequest(
            PushTrackPhase.AFTER, str(sid), board_frame(bb), push_vector_world=vector, end=last
        )

    def on_reply(bb: Board, reply: PushTrackReply) -> str:
        obj = PushedObject.of(reply, board_frame(bb))
        bb.set(bbk.PUSH_ANALYSIS, reply, overwrite=True)
        tracked = dict(board_get(bb, bbk.PUSH_TRACKED, {}) or {})
        verified = dict(board_get(bb, bbk.VERIFIED, {}) or {})
        old = tracked.pop(obj.session_id, None)
        if isinstance(old, PushedObject):
            obj.memory = old.memory
            obj.name, obj.named_points = old.name, old.named_points
        if not reply.ended:
            tracked[obj.session_id] = obj
        verified.pop(obj.session_id, None)
        if obj.verified and obj.mask.any():
            verified[obj.session_id] = obj
        bb.set(bbk.PUSH_TRACKED, tracked, overwrite=True)
        bb.set(bbk.VERIFIED, verified, overwrite=True)
        events = list(board_get(bb, bbk.PUSH_EVENTS, []) or [])
        if events:
            events[-1] = {
                **events[-1],
                "session": reply.session_id,
                "moved": reply.moved,
                "verified": reply.verified,
                "n_verified": reply.n_verified,
                "motion_m": round(reply.motion_m, 3),
                "changed": reply.changed,
                "accepted": reply.accepted,
                "analysis": reply.message,
            }
            bb.set(bbk.PUSH_EVENTS, events, overwrite=True)
        tally = pushes_tally(events, int(board_get(bb, bbk.PUSHES, 0) or 0))
        return f"{reply.message} ({reply.seconds:.1f} s); {tally}"

    return Call(
        Node.PERCEPTION,
        "push_track",
        PushTrackReply,
        request,
        on_reply,
        cfg.timeouts.track_s,
        reads=(
            bbk.CONFIG,
            bbk.FRAME,
            bbk.PUSH_SESSION,
            bbk.PUSH_OUTCOME,
            bbk.PUSHES,
            bbk.MOST_SEGMENTS,
            bbk.PUSH_EVENTS,
            bbk.PUSH_TRACKED,
            bbk.VERIFIED,
        ),
        writes=(bbk.PUSH_ANALYSIS, bbk.PUSH_EVENTS, bbk.PUSH_TRACKED, bbk.VERIFIED),
    )


def stop_call(cfg: AppConfig) -> Call:
    """``arm/stop`` of every arm."""
    return Call(
        Node.ARM,
        "stop",
        Ack,
        lambda bb: ArmRequest("*"),
        lambda bb, ack: "every arm stopped",
        cfg.timeouts.stop_s,
    )
