"""The steps after a push: trust the segment that holds the verified object, split one that
holds more."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
from behaviours.leaves import Board, Call, StepFailed
from behaviours.steps.state import (
    SEG_READS,
    SEG_WRITES,
    PushedObject,
    SceneState,
    adopt,
    board_get,
    board_scene,
    holding_segment,
)
from bus.keys import Node
from bus.perception_msgs import (
    PushTrackReply,
    ResegmentCommand,
    ResegmentKind,
    SegmentationMsg,
)
from bus.wording import counted


def _moved_segment(st: SceneState, analysis: PushTrackReply) -> tuple[int, float]:
    """The segment holding most of the tracked object's pixels, and the share of it they
    cover."""
    held = holding_segment(st.labels, analysis.mask.astype(bool))
    if held is None:
        raise StepFailed("the moved object is not in the new segmentation")
    sid, n = held
    return sid, float(n) / float(max(int(np.count_nonzero(st.labels == sid)), 1))


def _note_segment(bb: Board, analysis: PushTrackReply, sid: int) -> None:
    """Record ``sid`` as the segment of the verified object of ``analysis``."""
    verified = dict(board_get(bb, bbk.VERIFIED, {}) or {})
    obj = verified.get(analysis.session_id)
    if isinstance(obj, PushedObject):
        verified[analysis.session_id] = replace(obj, segment=sid)
        bb.set(bbk.VERIFIED, verified, overwrite=True)


def _named(bb: Board, st: SceneState, sid: int) -> str:
    """``segment 6 (purple)``, and what it was pushed as when the re-segmentation numbered
    the object's segment otherwise (segments are numbered anew, left to right, in every
    segmentation): ``segment 6 (purple), pushed as segment 8 (pink)``."""
    now = st.describe(sid)
    events = board_get(bb, bbk.PUSH_EVENTS, []) or []
    was = events[-1].get("target_name") if events and isinstance(events[-1], dict) else None
    return now if not was or was == now else f"{now}, pushed as {was},"


def verify_push(bb: Board) -> str:
    """Trust the segment holding the object the push verified; note one that held more.

    The object's pixels after the push (its tracking session: verified by this push or an
    earlier one, ``/push/verified``) are compared with the new segmentation: the segment
    that holds most of them becomes confident ("pushed") when they cover at least half of it,
    or the re-segmentation gave it what lies on the object or a push uncovered of it
    (``/segment/extended``), it holds no other verified object (``/segment/shared``) and it
    did not take another segment by the object's motion under one push direction only
    (``/segment/joined``: kept doubtful); otherwise the segment held more than the object and
    is marked for a split (``/push/split``).
    """
    analysis = board_get(bb, bbk.PUSH_ANALYSIS)
    st = board_scene(bb)
    bb.set(bbk.SPLIT, None, overwrite=True)
    if not isinstance(analysis, PushTrackReply) or not analysis.verified:
        why = analysis.message if isinstance(analysis, PushTrackReply) else "no analysis"
        raise StepFailed(f"nothing verified: {why}")
    sid, share = _moved_segment(st, analysis)
    name = _named(bb, st, sid)
    how = "moved as one object" if analysis.moved else "is the object an earlier push verified"
    others = [
        o for o in (board_get(bb, bbk.SHARED, {}) or {}).get(sid, []) if o != analysis.session_id
    ]
    if analysis.session_id in (board_get(bb, bbk.JOINED, {}) or {}).get(sid, []):
        return (
            f"{name} {how} with another segment that moved with it under one "
            "push direction: kept doubtful until a push in another direction"
        )
    if others:
        bb.set(bbk.SPLIT, sid, overwrite=True)
        return (
            f"{name} {how} but also holds the object verified by "
            f"{', '.join(others)}: it holds more than one object"
        )
    took = analysis.session_id in (board_get(bb, bbk.EXTENDED, {}) or {}).get(sid, [])
    if share >= 0.5 or took:
        confident = dict(board_get(bb, bbk.CONFIDENT, {}) or {})
        confident[sid] = "pushed"
        bb.set(bbk.CONFIDENT, confident, overwrite=True)
        _note_segment(bb, analysis, sid)
        points = counted(analysis.n_verified, "point")
        more = "; the rest lies on it or was uncovered of it" if share < 0.5 else ""
        return f"{name} {how} ({share:.0%} of it, {points} verified{more})"
    bb.set(bbk.SPLIT, sid, overwrite=True)
    return f"only {share:.0%} of {name} moved: it holds more than one object"


def nothing_to_split(bb: Board) -> tuple[bool, str]:
    """No segment was found to hold more than the moved object."""
    sid = board_get(bb, bbk.SPLIT)
    return sid is None, "nothing to split" if sid is None else f"split segment {sid}"


def split_call(cfg: AppConfig) -> Call:
    """``perception/resegment`` split of ``/push/split`` (into as many parts as the verified
    objects it holds, at least two); the part that moved is trusted."""

    def request(bb: Board) -> ResegmentCommand:
        sid = board_get(bb, bbk.SPLIT)
        if sid is None:
            raise StepFailed("no segment to split")
        held = len((board_get(bb, bbk.SHARED, {}) or {}).get(sid, []))
        return ResegmentCommand(
            ResegmentKind.SPLIT, board_scene(bb).scene_id, int(sid), 0, max(2, held), None
        )

    def on_reply(bb: Board, reply: SegmentationMsg) -> str:
        st = board_scene(bb)
        msg = adopt(bb, SceneState.of(st.frame, reply, "split"))
        analysis = board_get(bb, bbk.PUSH_ANALYSIS)
        if isinstance(analysis, PushTrackReply):
            new_sid, share = _moved_segment(board_scene(bb), analysis)
            confident = dict(board_get(bb, bbk.CONFIDENT, {}) or {})
            confident[new_sid] = "pushed"
            bb.set(bbk.CONFIDENT, confident, overwrite=True)
            _note_segment(bb, analysis, new_sid)
            msg += f"; segment {new_sid} is the moved object ({share:.0%} moved)"
        bb.set(bbk.SPLIT, None, overwrite=True)
        bb.set(bbk.SHARED, {}, overwrite=True)
        return msg

    return Call(
        Node.PERCEPTION,
        "resegment",
        SegmentationMsg,
        request,
        on_reply,
        cfg.timeouts.segment_s,
        reads=(bbk.SPLIT, bbk.SHARED, bbk.PUSH_ANALYSIS, *SEG_READS),
        writes=(bbk.SPLIT, bbk.SHARED, bbk.VERIFIED, *SEG_WRITES),
    )
