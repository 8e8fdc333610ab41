"""The leaves that talk: start the dialog, ask the person, take the answer."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from behaviours import blackboard as bbk
from behaviours.config import AppConfig
from behaviours.leaves import Board, Call, StepFailed
from behaviours.services import question_of
from behaviours.steps.state import (
    SEG_READS,
    SEG_WRITES,
    SceneState,
    adopt,
    board_get,
    board_scene,
)
from bus.acts import ActKind, DialogAct, ObjectRef
from bus.dialog_msgs import AskReply, AskRequest
from bus.keys import Node
from bus.perception_msgs import (
    AnalyseReply,
    AnalyseRequest,
)
from perception.attributes import refs_on_table


def scene_refs_of(st: SceneState) -> list[ObjectRef]:
    """The segments as the dialog names them: segments that share a colour told apart by
    their place among them or their size (:func:`perception.attributes.distinguishing_refs`),
    on the table plane as the camera sees it (world z up)."""
    T = np.asarray(st.frame.T_world_cam, dtype=np.float64)
    up = np.array([0.0, 0.0, 1.0])
    axes = []
    for v in (T[:3, 0], T[:3, 2]):  # the camera's right, and its view direction
        h = v - (v @ up) * up
        n = float(np.linalg.norm(h))
        axes.append(h / n if n > 1e-6 else h)
    return refs_on_table(st.segments, axes[0], axes[1])


def _transcript(bb: Board, acts: list[DialogAct]) -> None:
    lines = list(board_get(bb, bbk.TRANSCRIPT, []) or [])
    for a in acts:
        lines.append(
            {
                "t": time.time(),
                "speaker": a.speaker,
                "text": a.text,
                "act": a.kind.value,
                "args": a.args(),
            }
        )
    bb.set(bbk.TRANSCRIPT, lines, overwrite=True)


def _said(bb: Board, reply: AskReply) -> None:
    """The lines of one ``dialog/ask`` exchange into the transcript, as they were said."""
    lines = list(board_get(bb, bbk.TRANSCRIPT, []) or [])
    for s in reply.said:
        lines.append(
            {
                "t": s.t_unix,
                "speaker": s.speaker,
                "text": s.text,
                "act": s.act.kind.value if s.act is not None else "NotUnderstood",
                "args": s.act.args() if s.act is not None else {},
            }
        )
    bb.set(bbk.TRANSCRIPT, lines, overwrite=True)


def _analysis_reply(bb: Board, reply: AnalyseReply) -> str:
    st = board_scene(bb)
    msg = ""
    seg = reply.segmentation
    changed = seg.labels.shape != st.labels.shape or not np.array_equal(
        seg.labels.astype(np.int32), st.labels
    )
    if changed:
        msg = adopt(bb, SceneState.of(st.frame, seg, "answer")) + "; "
    q = question_of(list(reply.acts))
    bb.set(bbk.QUESTION, q, overwrite=True)
    if reply.done:
        cur = board_scene(bb)
        bb.set(bbk.CONFIDENT, {i: "person" for i in cur.ids}, overwrite=True)
        return msg + "the person confirmed the scene"
    return msg + (f"next question: {q.kind.value}" if q is not None else "nothing to ask")


def start_dialog_call(cfg: AppConfig) -> Call:
    """``perception/analyse`` opening on the current scene → ``/ask/question``."""

    def request(bb: Board) -> AnalyseRequest:
        return AnalyseRequest(board_scene(bb).scene_id, None)

    def on_reply(bb: Board, reply: AnalyseReply) -> str:
        out = _analysis_reply(bb, reply)
        if board_get(bb, bbk.QUESTION) is None:
            raise StepFailed("the scene analysis has nothing to ask")
        return out

    return Call(
        Node.PERCEPTION,
        "analyse",
        AnalyseReply,
        request,
        on_reply,
        cfg.timeouts.analyse_s,
        reads=(bbk.TRANSCRIPT, *SEG_READS),
        writes=(bbk.QUESTION, bbk.TRANSCRIPT, *SEG_WRITES),
    )


def answer_call(cfg: AppConfig) -> Call:
    """``perception/analyse`` with the person's answer: re-segments, asks the next question."""

    def request(bb: Board) -> AnalyseRequest:
        ans = board_get(bb, bbk.ANSWER)
        if not isinstance(ans, DialogAct):
            raise StepFailed("no answer to use")
        return AnalyseRequest(board_scene(bb).scene_id, ans)

    return Call(
        Node.PERCEPTION,
        "analyse",
        AnalyseReply,
        request,
        _analysis_reply,
        cfg.timeouts.analyse_s,
        reads=(bbk.ANSWER, bbk.TRANSCRIPT, *SEG_READS),
        writes=(bbk.QUESTION, bbk.TRANSCRIPT, *SEG_WRITES),
    )


def ask_call(cfg: AppConfig) -> Call:
    """``dialog/ask`` the pending question → ``/ask/answer``; counts the question."""

    def request(bb: Board) -> AskRequest:
        q = board_get(bb, bbk.QUESTION)
        if not isinstance(q, DialogAct):
            raise StepFailed("no question to ask")
        st = board_scene(bb)
        return AskRequest(q, scene_refs_of(st), cfg.timeouts.answer_s)

    def on_reply(bb: Board, reply: AskReply) -> str:
        act = reply.answer
        bb.set(bbk.ANSWER, act, overwrite=True)
        bb.set(bbk.QUESTIONS, int(board_get(bb, bbk.QUESTIONS, 0) or 0) + 1, overwrite=True)
        if reply.said:
            _said(bb, reply)  # the robot's words and every turn, understood or not
        elif act.kind is not ActKind.NO_ANSWER:
            _transcript(bb, [replace(act, speaker="user")])
        if reply.gave_up:
            return "the dialog gave up on the question"
        text = f" “{act.text}”" if act.text else ""
        return f"the person answered {act.kind.value}{text}"

    return Call(
        Node.DIALOG,
        "ask",
        AskReply,
        request,
        on_reply,
        cfg.timeouts.ask_s,
        reads=(bbk.QUESTION, bbk.QUESTIONS, bbk.TRANSCRIPT, bbk.SEGMENTATION),
        writes=(bbk.ANSWER, bbk.QUESTIONS, bbk.TRANSCRIPT),
    )


# ------------------------------------------------------------------------------ pure steps
