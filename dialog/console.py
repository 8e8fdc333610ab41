"""The person's terminal, written by several threads: the dialog's robot lines (streamed word
by word on a terminal) and the tree's progress lines. :data:`CONSOLE` keeps them apart: a
whole line written while a robot line is streaming waits and follows that line, so the
question a person must answer is never split by the log.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO


class Console:
    """One writer for the terminal (see the module docstring)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._streaming = False
        self._held: list[tuple[TextIO, str]] = []

    def line(self, out: TextIO, text: str) -> None:
        """Write ``text`` and a newline to ``out`` now, or after the line being streamed."""
        with self._lock:
            if self._streaming:
                self._held.append((out, text))
                return
            out.write(text + "\n")
            out.flush()

    @contextmanager
    def streaming(self) -> Iterator[None]:
        """While inside, the caller writes one line piece by piece; other lines wait."""
        with self._lock:
            self._streaming = True
        try:
            yield
        finally:
            with self._lock:
                self._streaming = False
                held, self._held = self._held, []
                for out, text in held:
                    out.write(text + "\n")
                    out.flush()


#: The one console of this process.
CONSOLE = Console()
