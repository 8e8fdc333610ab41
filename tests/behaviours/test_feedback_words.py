"""py_trees' stock decorators' feedback, as the viewer and the report show it."""

from __future__ import annotations

import py_trees
from py_trees.common import Status

from behaviours.feedback_words import feedback_words


def _ticked(root: py_trees.behaviour.Behaviour, times: int) -> str:
    for _ in range(times):
        root.tick_once()
    return str(root.feedback_message)


def test_the_stock_decorators_messages_read_as_words() -> None:
    ok = py_trees.behaviours.Success(name="ok")
    again = py_trees.decorators.SuccessIsRunning(name="Again", child=ok)
    flaky = py_trees.behaviours.StatusQueue(
        name="flaky", queue=[Status.FAILURE, Status.SUCCESS], eventually=Status.SUCCESS
    )
    retry = py_trees.decorators.Retry(name="retry", child=flaky, num_failures=3)
    first = py_trees.decorators.Retry(
        name="first", child=py_trees.behaviours.Success(name="s"), num_failures=3
    )
    never = py_trees.decorators.Retry(
        name="never", child=py_trees.behaviours.Failure(name="f"), num_failures=2
    )
    raw = {
        "again": _ticked(again, 1),
        "first": _ticked(first, 1),
        "attempt failed": _ticked(retry, 1),
        "after one failure": _ticked(retry, 1),
        "never": _ticked(never, 2),
    }
    said = {k: feedback_words(v) for k, v in raw.items()}
    for k, v in said.items():  # every one was py_trees' bracketed form, none is now
        assert "[" in raw[k] or " is " in raw[k], raw[k]
        assert "[" not in v and "status:" not in v, (k, v)
    assert said["again"] == "the child succeeded, passed on as running: success"
    assert said["first"] == "succeeded at the first attempt"
    assert said["attempt failed"] == "attempt failed (1 of 3 failures allowed); trying again"
    assert said["after one failure"] == "succeeded after 1 failed attempt (3 allowed)"
    assert said["never"] == "failed 2 times; gave up"


def test_a_wrapped_childs_message_is_kept_and_own_messages_pass() -> None:
    assert (
        feedback_words("success is running [succeeded [status: 0 failure from 3]]")
        == "the child succeeded, passed on as running: succeeded at the first attempt"
    )
    assert feedback_words("failure is success") == "the child failed, passed on as success"
    assert feedback_words("3 segments, 2 confident") == "3 segments, 2 confident"
    assert feedback_words("") == ""
