"""The steps that decide, between the service calls: start the run, pick the target, whether
to ask or push."""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

from behaviours import blackboard as bbk
from behaviours.leaves import Board, StepFailed
from behaviours.steps.state import board_cfg, board_get, board_scene
from bus.acts import ActKind, DialogAct
from bus.wording import counted

if TYPE_CHECKING:
    from behaviours.config import BudgetConfig


def start_run(bb: Board) -> str:
    """Reset the counters and start the clock."""
    bb.set(bbk.STARTED_S, time.monotonic(), overwrite=True)
    for k, v in (
        (bbk.ROUND, 0),
        (bbk.QUESTIONS, 0),
        (bbk.PUSHES, 0),
        (bbk.MOST_SEGMENTS, 0),
        (bbk.RANKER_TRUSTED, False),
        (bbk.VERDICT, ""),
        (bbk.CONFIDENT, {}),
        (bbk.GIVEN_UP, []),
        (bbk.PUSH_ATTEMPTS, {}),
        (bbk.SHARED, {}),
        (bbk.JOINED, {}),
        (bbk.EXTENDED, {}),
        (bbk.PUSH_EVENTS, []),
        (bbk.TRANSCRIPT, []),
        (bbk.TARGET, None),
        (bbk.QUESTION, None),
        (bbk.STEP, 0),
    ):
        bb.set(k, v, overwrite=True)
    cfg = board_cfg(bb)
    who = "with a person" if cfg.person else "autonomously"
    return (
        f"exploring {who}: {push_budget_words(cfg.budget)}, "
        f"≤ {counted(cfg.budget.max_questions, 'question')}, ≤ {cfg.budget.max_seconds:.0f} s"
    )


def push_budget_words(b: BudgetConfig) -> str:
    """The push budget as the tree's feedback says it: "no pushes" for a run that may not
    push (a replay has no arm), else its bound."""
    if not b.may_push():
        return "no pushes"
    if b.max_pushes is not None:
        return f"≤ {counted(b.max_pushes, 'push')}"
    return f"≤ {counted(b.pushes_per_segment, 'push')} a segment (≤ {b.push_cap})"


#: Why a segment is confident, as the log says it (``/rank/confident``'s values).
CONFIDENT_WORDS = {
    "pushed": "verified by a push",
    "ranker": "trusted by the ranker",
    "person": "confirmed by the person",
}


def set_aside(
    sid: int,
    confident: Mapping[int, str],
    given_up: Iterable[int],
    attempts: Mapping[int, int],
    most: int,
) -> str:
    """Why segment ``sid`` is no longer in question ("" when it is): confident (and why),
    given up, or aimed at by ``most`` pushes already (``attempts``: {segment: pushes aimed at
    it}; ``most`` < 1: no such bound, as with a person in the loop)."""
    if sid in confident:
        why = confident[sid]
        return CONFIDENT_WORDS.get(why, f"confident ({why})")
    if sid in set(given_up):
        return "given up"
    n = int(attempts.get(sid, 0))
    if most >= 1 and n >= most:
        return f"aimed at by {counted(n, 'push')} already"
    return ""


def in_question(
    ranking: Sequence[tuple[int, float]],
    confident: Mapping[int, str],
    given_up: Iterable[int],
    attempts: Mapping[int, int],
    most: int,
) -> tuple[list[tuple[int, float]], list[tuple[int, float, str]]]:
    """The ranked segments still in question, most doubtful first, and those set aside
    (:func:`set_aside`) as ``(id, p_wrong, why)`` in the ranking's order: one rule for the
    ranking's line, the target picked and the stock taken."""
    given = list(given_up)
    left: list[tuple[int, float]] = []
    aside: list[tuple[int, float, str]] = []
    for i, p in ranking:
        why = set_aside(i, confident, given, attempts, most)
        if why:
            aside.append((i, p, why))
        else:
            left.append((i, p))
    return left, aside


def _question_board(
    bb: Board,
) -> tuple[list[tuple[int, float]], list[tuple[int, float, str]]]:
    cfg = board_cfg(bb)
    attempts = {} if cfg.person else dict(board_get(bb, bbk.PUSH_ATTEMPTS, {}) or {})
    return in_question(
        board_get(bb, bbk.RANKING, []) or [],
        board_get(bb, bbk.CONFIDENT, {}) or {},
        board_get(bb, bbk.GIVEN_UP, []) or [],
        attempts,
        0 if cfg.person else cfg.budget.pushes_per_segment,
    )


def uncertain(bb: Board) -> list[tuple[int, float]]:
    """Ranked segments that are neither confident nor given up, nor — with nobody to ask —
    pushed ``budget.pushes_per_segment`` times already (pushes aimed at a segment that moved
    something else, a neighbour, each count: an object too small or too boxed in to push is
    not pushed on and on)."""
    return _question_board(bb)[0]


def _aside_words(bb: Board, aside: list[tuple[int, float, str]], sid: int | None) -> str:
    """`` (ranked above it but set aside: segment 4 (blue) (0.62) verified by a push)`` for the
    segments set aside that the ranking puts before segment ``sid`` (None: all; at most three
    named); "" when none is."""
    order = {i: k for k, (i, _) in enumerate(board_get(bb, bbk.RANKING, []) or [])}
    last = len(order) if sid is None else order.get(sid, len(order))
    above = [(i, p, why) for i, p, why in aside if order.get(i, last) < last]
    if not above:
        return ""
    st = board_scene(bb)
    named = "; ".join(f"{st.describe(i)} ({p:.2f}) {why}" for i, p, why in above[:3])
    if len(above) > 3:
        named += f"; {counted(len(above) - 3, 'more segment')}"
    return f" (ranked above it but set aside: {named})"


def doubt_words(bb: Board) -> str:
    """The ranking as the log says it: the most doubtful segment still in question (the one
    the next round picks, :func:`pick_target`) and those ranked above it but set aside, with
    why; ``nothing in question`` when none is left."""
    left, aside = _question_board(bb)
    if not left:
        return "nothing in question" + _aside_words(bb, aside, None)
    i, p = left[0]
    head = f"most doubtful in question: {board_scene(bb).describe(i)}, p(wrong) = {p:.2f}"
    return head + _aside_words(bb, aside, i)


def pick_target(bb: Board) -> str:
    """The most doubtful segment still in question (:func:`in_question`) → ``/rank/target``;
    says those ranked above it but set aside, and why."""
    bb.set(bbk.ROUND, int(board_get(bb, bbk.ROUND, 0) or 0) + 1, overwrite=True)
    left, aside = _question_board(bb)
    if not left:
        raise StepFailed("no uncertain segment left")
    sid, p = left[0]
    bb.set(bbk.TARGET, sid, overwrite=True)
    return f"{board_scene(bb).describe(sid)}, p(wrong) = {p:.2f}" + _aside_words(bb, aside, sid)


def _target_p(bb: Board) -> float:
    sid = board_get(bb, bbk.TARGET)
    for i, p in board_get(bb, bbk.RANKING, []) or []:
        if i == sid:
            return float(p)
    return 0.0


def can_ask(bb: Board) -> tuple[bool, str]:
    """A person is in the loop and the target is doubtful enough to ask about."""
    cfg = board_cfg(bb)
    if not cfg.person or not cfg.policy.ask_when_person:
        return False, "nobody to ask"
    p = _target_p(bb)
    if p < cfg.policy.ask_above:
        return False, f"p(wrong) {p:.2f} < {cfg.policy.ask_above:.2f}: not worth a question"
    return True, f"p(wrong) {p:.2f} ≥ {cfg.policy.ask_above:.2f}"


def questions_left(bb: Board) -> tuple[bool, str]:
    """The question budget is not spent."""
    cfg = board_cfg(bb)
    n = int(board_get(bb, bbk.QUESTIONS, 0) or 0)
    return (
        n < cfg.budget.max_questions,
        f"{n} of {counted(cfg.budget.max_questions, 'question')} asked",
    )


def has_question(bb: Board) -> tuple[bool, str]:
    """A question of the scene analysis is pending."""
    q = board_get(bb, bbk.QUESTION)
    return (q is not None, f"pending: {q.kind.value}" if q is not None else "no question pending")


def answered(bb: Board) -> tuple[bool, str]:
    """Whether to use the answer: not after silence (push instead); not after "find out
    yourself" while a push is possible (push instead) — without pushes left the scene
    analysis finds out itself (it splits the doubtful segment)."""
    a = board_get(bb, bbk.ANSWER)
    if not isinstance(a, DialogAct) or a.kind is ActKind.NO_ANSWER:
        return False, "nobody answered in time: push instead"
    if a.kind is ActKind.EXPLORE:
        if can_push(bb)[0]:
            return False, "the person said to find out by pushing"
        return True, "find out yourself, but no push is possible: the analysis splits it"
    return True, f"answer: {a.kind.value}"


def push_budget(bb: Board) -> int:
    """The run's push budget now (:meth:`BudgetConfig.pushes_allowed` of the most segments
    seen at once)."""
    return board_cfg(bb).budget.pushes_allowed(int(board_get(bb, bbk.MOST_SEGMENTS, 0) or 0))


def can_push(bb: Board) -> tuple[bool, str]:
    """Pushes are left and the target needs one: doubtful enough, or, when the ranker may not
    call a segment confident alone, any segment not yet confident."""
    cfg = board_cfg(bb)
    n = int(board_get(bb, bbk.PUSHES, 0) or 0)
    budget = push_budget(bb)
    if not cfg.budget.may_push():
        return False, "this run may not push"
    if n >= budget:
        return False, f"push budget spent ({n} of {budget})"
    p = _target_p(bb)
    if _ranker_trusted(bb) and p < cfg.policy.push_above:
        return False, f"p(wrong) {p:.2f} < {cfg.policy.push_above:.2f}: not worth a push"
    why = f"p(wrong) {p:.2f}" if _ranker_trusted(bb) else "not verified yet"
    return True, f"push {n + 1} of {budget} so far ({why})"


def _ranker_trusted(bb: Board) -> bool:
    """Whether the last ranking's word alone counts (see ``PolicyConfig.ranker_trusted``)."""
    return bool(board_get(bb, bbk.RANKER_TRUSTED, False))
