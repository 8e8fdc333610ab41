"""The leaves that look: capture a frame, segment it (or recognise objects verified before),
rank the segments."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
from behaviours.leaves import Board, Call, StepFailed
from behaviours.steps.decide import doubt_words
from behaviours.steps.state import (
    PUSHED,
    SEG_READS,
    SEG_WRITES,
    PushedObject,
    SceneState,
    adopt,
    board_frame,
    board_get,
    board_scene,
    holding_segment,
    points_of,
    shared_segments,
)
from bus.keys import Node
from bus.messages import CaptureRequest, RgbdFrame
from bus.perception_msgs import (
    RankReply,
    RankRequest,
    SegmentationMsg,
    SegmentRequest,
)
from bus.wording import counted


def capture_call(cfg: AppConfig) -> Call:
    """``head/capture`` → ``/look/frame``."""

    def on_reply(bb: Board, frame: RgbdFrame) -> str:
        bb.set(bbk.FRAME, frame, overwrite=True)
        h, w = frame.shape
        return f"frame {w}×{h} from {frame.frame_id or 'the head'}"

    return Call(
        Node.HEAD,
        "capture",
        RgbdFrame,
        lambda bb: CaptureRequest(True),
        on_reply,
        cfg.timeouts.capture_s,
        writes=(bbk.FRAME,),
    )


#: Depth change, metres, under which a pixel of a verified object still shows it.
STILL_THERE_M = 0.01
#: Share of a verified object's pixels that must still show it for it to be known in a frame.
STILL_THERE_SHARE = 0.6


def known_objects(
    frame: RgbdFrame, verified: dict[str, PushedObject], first: str | None = None
) -> list[tuple[str, np.ndarray]]:
    """The objects verified by pushing that ``frame`` shows where they were: ``(session id,
    (H, W) bool mask)``, ``first`` first, then the most verified points first; no pixel in two.

    An object whose mask is of ``frame`` itself is known there. One of an earlier frame, from
    the same camera pose, is known by the pixels whose depth changed less than
    :data:`STILL_THERE_M`, when they are at least :data:`STILL_THERE_SHARE` of it (otherwise
    it moved or is hidden, and the next segmentation finds it again).
    """
    order = sorted(verified.items(), key=lambda kv: (kv[0] != first, -kv[1].n_verified, kv[0]))
    taken = np.zeros(frame.shape, dtype=bool)
    out: list[tuple[str, np.ndarray]] = []
    for sid, obj in order:
        mask = still_there(frame, obj)
        if mask is None:
            continue
        mask = mask & ~taken
        if mask.any():
            taken |= mask
            out.append((sid, mask))
    return out


def still_there(frame: RgbdFrame, obj: PushedObject) -> np.ndarray | None:
    """(H, W) bool pixels of ``frame`` that still show the verified object ``obj`` (see
    :func:`known_objects`); None when it is not verified, of another view, or moved or hid."""
    if not obj.verified or obj.mask.shape != frame.shape:
        return None
    mask = np.asarray(obj.mask, dtype=bool)
    if obj.frame is frame:
        return mask
    if not np.allclose(obj.frame.T_world_cam, frame.T_world_cam, atol=1e-4):
        return None
    now, then = frame.depth, obj.frame.depth
    with np.errstate(invalid="ignore"):
        still = (now > 0) & (then > 0) & (np.abs(now - then) < STILL_THERE_M)
    kept: np.ndarray = mask & still
    if np.count_nonzero(kept) < STILL_THERE_SHARE * np.count_nonzero(mask):
        return None
    return kept


#: Intersection over union of two verified objects' masks (of one frame) over which they are
#: one object verified by two sessions.
SAME_OBJECT_IOU = 0.5


def distinct_objects(verified: dict[str, PushedObject]) -> dict[str, PushedObject]:
    """``verified`` with one session per object: of two verified objects whose masks are of the
    same frame and overlap with intersection over union ≥ :data:`SAME_OBJECT_IOU`, the one
    with fewer verified points is left out (two sessions that verified the same object; both
    would be followed, each with a tracker analysis, after every push that moved it)."""
    order = sorted(verified.items(), key=lambda kv: (-kv[1].n_verified, kv[0]))
    kept: dict[str, PushedObject] = {}
    for sid, obj in order:
        twin = any(
            other.frame is obj.frame
            and other.mask.shape == obj.mask.shape
            and _iou(other.mask, obj.mask) >= SAME_OBJECT_IOU
            for other in kept.values()
            if other.verified and obj.verified
        )
        if not twin:
            kept[sid] = obj
    return {sid: verified[sid] for sid in verified if sid in kept}


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = int(np.count_nonzero(a | b))
    return float(np.count_nonzero(a & b)) / float(max(union, 1))


def lost_objects(frame: RgbdFrame, verified: dict[str, PushedObject], known: set[str]) -> list[str]:
    """The sessions of the objects verified by pushing that ``frame`` no longer shows where
    they were (not in ``known`` nor still there, :func:`still_there`; seen from the same
    camera pose): a later push moved or hid them. Most verified points first."""
    out = [
        (sid, obj)
        for sid, obj in verified.items()
        if obj.verified
        and sid not in known
        and obj.mask.shape == frame.shape
        and np.allclose(obj.frame.T_world_cam, frame.T_world_cam, atol=1e-4)
        and still_there(frame, obj) is None
    ]
    return [sid for sid, _ in sorted(out, key=lambda kv: (-kv[1].n_verified, kv[0]))]


def segment_call(cfg: AppConfig, source: str = "segment") -> Call:
    """``perception/segment`` of ``/look/frame`` → ``/segment/segmentation``; the objects
    verified by pushing that the frame still shows (:func:`known_objects`) are segments of
    their own, and confident ("pushed"); those it no longer shows where they were
    (:func:`lost_objects`) are followed by their tracking sessions, and where found are
    segments of their own and confident too."""

    sent: list[tuple[str, np.ndarray]] = []  # the known objects of the request under way
    seen: dict[str, np.ndarray] = {}  # their whole masks in the frame (before "no pixel in two")

    def request(bb: Board) -> SegmentRequest:
        verified = distinct_objects(dict(board_get(bb, bbk.VERIFIED, {}) or {}))
        frame = board_frame(bb)
        sent[:] = known_objects(frame, verified, board_get(bb, bbk.PUSH_SESSION))
        whole = {sid: still_there(frame, verified[sid]) for sid, _ in sent}
        seen.clear()
        seen.update({sid: m for sid, m in whole.items() if m is not None})
        masks = [m for _, m in sent]
        stack = np.stack(masks).astype(np.uint8) if masks else None
        lost = lost_objects(frame, verified, {sid for sid, _ in sent})
        return SegmentRequest(
            frame,
            rank=False,
            known_masks=stack,
            follow_sessions=lost,
            known_sessions=[sid for sid, _ in sent],
        )

    def on_reply(bb: Board, reply: SegmentationMsg) -> str:
        msg = adopt(bb, SceneState.of(board_frame(bb), reply, source)) + f" ({reply.scene_id})"
        st = board_scene(bb)
        confident = dict(board_get(bb, bbk.CONFIDENT, {}) or {})
        verified = dict(board_get(bb, bbk.VERIFIED, {}) or {})
        n = 0
        for session, mask in sent:
            held = holding_segment(st.labels, mask)
            if held is None:
                continue
            confident[held[0]] = PUSHED
            obj = verified.get(session)
            if isinstance(obj, PushedObject):
                verified[session] = replace(obj, segment=held[0])
            n += 1
        followed = 0
        masks = list(reply.followed_masks) if reply.followed_masks is not None else []
        for session, m in zip(reply.followed_sessions, masks, strict=True):
            obj = verified.get(session)
            mask = np.asarray(m, dtype=bool)
            held = holding_segment(st.labels, mask)
            if not isinstance(obj, PushedObject) or held is None:
                continue
            seen[session] = mask
            confident[held[0]] = PUSHED
            verified[session] = replace(
                obj,
                mask=mask,
                frame=st.frame,
                points_world=points_of(st.frame, mask),
                segment=held[0],
            )
            followed += 1
        two = _untrust_shared(bb, st, seen, confident, reply.merged_sessions)
        two += _untrust_joined(bb, st, seen, reply.joined_sessions, confident)
        found = f"; {followed} followed to where a push moved them" if followed else ""
        bb.set(bbk.CONFIDENT, confident, overwrite=True)
        bb.set(bbk.VERIFIED, distinct_objects(verified), overwrite=True)
        kept = f"; {counted(n, 'verified object')} kept" if n else ""
        kept += _merged_note(st, seen, reply.merged_sessions) + _extended(bb, st, seen, reply)
        return msg + kept + found + two

    return Call(
        Node.PERCEPTION,
        "segment",
        SegmentationMsg,
        request,
        on_reply,
        cfg.timeouts.segment_s,
        reads=(bbk.FRAME, bbk.PUSH_SESSION, *SEG_READS),
        writes=(*SEG_WRITES, bbk.VERIFIED, bbk.SHARED, bbk.JOINED, bbk.EXTENDED),
    )


def _holder(st: SceneState, seen: dict[str, np.ndarray], sids: Sequence[str]) -> str:
    """The segment of ``st`` holding the first of the objects of ``sids`` that ``seen`` (their
    pixels in its frame) has, as the step image names it (``segment 3 (red)``); ``the
    object`` when none is held."""
    for sid in sids:
        mask = seen.get(sid)
        held = holding_segment(st.labels, mask) if mask is not None else None
        if held is not None:
            return st.describe(held[0])
    return "the object"


def _merged_note(st: SceneState, seen: dict[str, np.ndarray], merged: dict[str, str]) -> str:
    """``; segment 3 (red) is one object: push-3's and push-4's, which moved as one`` per
    object the perception service merged (the sessions' begin lines name the segments they
    were pushed as)."""
    groups: dict[str, list[str]] = {}
    for sid, head in merged.items():
        groups.setdefault(head, []).append(sid)
    notes = []
    for sids in groups.values():
        whose = " and ".join(sid + "'s" for sid in sorted(sids))
        notes.append(f"; {_holder(st, seen, sids)} is one object: {whose}, which moved as one")
    return "".join(notes)


def _extended(
    bb: Board, st: SceneState, seen: dict[str, np.ndarray], reply: SegmentationMsg
) -> str:
    """Write the segments of the sessions the reply extended (``extended_sessions``: what a
    push uncovered of the object, or what lies on it) to ``/segment/extended``, and say
    ``; segment 3 (red), push-3's object, took what a push uncovered of it`` per session."""
    bb.set(bbk.EXTENDED, _held_by(st, seen, reply.extended_sessions), overwrite=True)
    return "".join(
        f"; {_holder(st, seen, [sid])}, {sid}'s object, took what a push uncovered of it"
        for sid in reply.extended_sessions
    )


def _held_by(
    st: SceneState, seen: dict[str, np.ndarray], sids: Sequence[str]
) -> dict[int, list[str]]:
    """``{segment of st: the sessions of sids}`` for each session whose object's pixels
    (``seen``, in the frame of ``st``) a segment holds."""
    held: dict[int, list[str]] = {}
    for sid in sids:
        mask = seen.get(sid)
        found = holding_segment(st.labels, mask) if mask is not None else None
        if found is not None:
            held.setdefault(found[0], []).append(sid)
    return held


def _untrust_shared(
    bb: Board,
    st: SceneState,
    seen: dict[str, np.ndarray],
    confident: dict[int, str],
    merged: dict[str, str],
) -> str:
    """Withdraw the push's trust (in ``confident``) from every segment holding two distinct
    verified objects (:func:`~behaviours.steps.state.shared_segments` of ``seen``, their
    pixels in the frame of ``st``; ``merged``: the sessions the perception service made
    one object), write them to ``/segment/shared``, and say so."""
    shared = shared_segments(st.labels, seen, merged)
    for seg in shared:
        if confident.get(seg) == PUSHED:
            del confident[seg]
    bb.set(bbk.SHARED, shared, overwrite=True)
    return "".join(
        f"; {st.describe(seg)} holds {len(sids)} verified objects ({', '.join(sids)}): not trusted"
        for seg, sids in shared.items()
    )


def _untrust_joined(
    bb: Board,
    st: SceneState,
    seen: dict[str, np.ndarray],
    joined: list[str],
    confident: dict[int, str],
) -> str:
    """Withdraw the push's trust (in ``confident``) from the segment of every verified object
    that took another segment by its motion under one push direction only (``joined``, the
    reply's ``joined_sessions``; ``seen``: their pixels in the frame of ``st``): a
    neighbour pushed along moves so too, so the segment waits for a push in another
    direction. Writes them to ``/segment/joined`` and says so."""
    held = _held_by(st, seen, joined)
    for seg in held:
        if confident.get(seg) == PUSHED:
            del confident[seg]
    bb.set(bbk.JOINED, held, overwrite=True)
    return "".join(
        f"; {st.describe(seg)} took another segment moving with {', '.join(sids)} under one push "
        "direction: not trusted until a push in another direction"
        for seg, sids in held.items()
    )


def rank_call(cfg: AppConfig) -> Call:
    """``perception/rank`` of the segmentation → ``/rank/ranking`` and ``/rank/confident``."""

    def request(bb: Board) -> RankRequest:
        return RankRequest(board_scene(bb).scene_id)

    def on_reply(bb: Board, reply: RankReply) -> str:
        st = board_scene(bb)
        if reply.scene_id != st.scene_id:
            raise StepFailed(f"perception/rank ranked {reply.scene_id}, not {st.scene_id}")
        ranking = [
            (int(i), float(p)) for i, p in zip(reply.segment_ids, reply.p_wrong, strict=True)
        ]
        unknown = {i for i, _ in ranking} - set(st.ids)
        if unknown:
            raise StepFailed(
                f"perception/rank: ranked segments {sorted(unknown)} that do not exist"
            )
        confident = {
            i: why
            for i, why in (board_get(bb, bbk.CONFIDENT, {}) or {}).items()
            if why != "ranker" and i in st.ids
        }
        trust = cfg.policy.trust_below(cfg.person)
        trusted = cfg.policy.ranker_trusted(cfg.person, reply.calibration_shown)
        bb.set(bbk.RANKER_TRUSTED, trusted, overwrite=True)
        if trusted:
            for i, p in ranking:
                if p < trust and i not in confident:
                    confident[i] = "ranker"
        bb.set(bbk.RANKING, ranking, overwrite=True)
        bb.set(bbk.CONFIDENT, confident, overwrite=True)
        if not ranking:
            return "no segment to rank"
        return f"{doubt_words(bb)}; {len(confident)} confident"

    return Call(
        Node.PERCEPTION,
        "rank",
        RankReply,
        request,
        on_reply,
        cfg.timeouts.rank_s,
        # (what is still in question: the round's pick, said in the same words)
        reads=(bbk.SEGMENTATION, bbk.CONFIDENT, bbk.GIVEN_UP, bbk.PUSH_ATTEMPTS, bbk.CONFIG),
        writes=(bbk.RANKING, bbk.CONFIDENT, bbk.RANKER_TRUSTED),
    )
