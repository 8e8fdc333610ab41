"""py_trees' stock decorators' feedback messages in words.

The stock parts (``Retry``, ``Repeat``, ``SuccessIsRunning``, ``FailureIsSuccess``, ``Timeout``,
``Inverter``…) report their state as "succeeded [status: 0 failure from 3]" or "success is
running []"; the viewer, the report and the status text show :func:`feedback_words` of them.
A message of the project's own leaves is already worded and passes unchanged.
"""

from __future__ import annotations

import re

_OUTCOME = {"success": "succeeded", "failure": "failed", "running": "is running"}

#: "success is running [inner]", "failure is success", …
_MAPPED = re.compile(
    r"^(success|failure|running) is (success|failure|running)(?: \[(.*)\])?$", re.S
)
#: "success -> failure" (Inverter)
_INVERTED = re.compile(r"^(success|failure) -> (success|failure)$")
#: Retry: "attempt failed [status: 1 failure from 3]"
_RETRY = re.compile(
    r"^(attempt failed|final failure|running|succeeded) \[status: (\d+) failure from (\d+)\]$"
)
#: Repeat: "success [status: 2 success from 5]"
_REPEAT = re.compile(r"^(failed, aborting|success|running) \[status: (\d+) success from (\d+)\]$")
#: Timeout: "time still ticking ... [remaining: 3.2s]"
_TICKING = re.compile(r"^time still ticking \.\.\. \[remaining: ([-+0-9.e]+)s\]$")


def _times(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def feedback_words(message: str) -> str:
    """``message`` in words when it is one of py_trees' stock decorators' messages, else as
    it is (a wrapped child's message is kept, worded the same way)."""
    m = _MAPPED.match(message)
    if m:
        said = f"the child {_OUTCOME[m.group(1)]}, passed on as {m.group(2)}"
        inner = feedback_words(m.group(3) or "")
        return f"{said}: {inner}" if inner else said
    m = _INVERTED.match(message)
    if m:
        return f"the child {_OUTCOME[m.group(1)]}, passed on as {m.group(2)}"
    m = _RETRY.match(message)
    if m:
        what, n, of = m.group(1), int(m.group(2)), int(m.group(3))
        if what == "succeeded":
            if n == 0:
                return "succeeded at the first attempt"
            return f"succeeded after {_times(n, 'failed attempt')} ({of} allowed)"
        if what == "attempt failed":
            return f"attempt failed ({n} of {of} failures allowed); trying again"
        if what == "final failure":
            return f"failed {_times(n, 'time')}; gave up"
        return f"running ({_times(n, 'failed attempt')} so far, {of} allowed)"
    m = _REPEAT.match(message)
    if m:
        what, n, of = m.group(1), int(m.group(2)), int(m.group(3))
        if what == "failed, aborting":
            return f"failed after {_times(n, 'success')} of {of}; stopped"
        return f"{n} of {of} repetitions done" + ("" if what == "success" else ", running")
    m = _TICKING.match(message)
    if m:
        return f"{float(m.group(1)):.1f} s left"
    if message == "child finished before timeout triggered":
        return "finished in time"
    return message
