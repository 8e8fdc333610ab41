"""SIGTERM handled as Ctrl-C is: the command in the main thread is interrupted, so a run stops
the arm, writes its run file and report, and exits non-zero (``kill``, a service manager's
stop and a closed terminal end a run as cleanly as Ctrl-C)."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM (a :class:`KeyboardInterrupt`, so every path
    that handles Ctrl-C handles it)."""


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated(signal.Signals(signum).name)


@contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """While inside: SIGTERM raises :class:`Terminated` in the main thread."""
    try:
        old = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread: signals cannot be handled here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def what_interrupted(exc: BaseException) -> str:
    """How the person stopped the run, for the console: ``SIGTERM`` or ``Ctrl-C``."""
    return "SIGTERM" if isinstance(exc, Terminated) else "Ctrl-C"
