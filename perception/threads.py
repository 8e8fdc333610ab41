"""One BLAS/OpenMP thread inside a block, without rescanning the process's libraries each time.

``threadpoolctl.threadpool_limits`` finds the thread pools by walking every shared library
the process has loaded, on every call; the segmentation enters such a block a few times per
frame. :func:`one_thread` keeps one ``ThreadpoolController`` and rescans only when modules
were imported since (a new native library comes with an import).
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

from threadpoolctl import ThreadpoolController  # type: ignore[import-untyped]

_controller: ThreadpoolController | None = None
_modules_seen = -1


@contextmanager
def one_thread() -> Iterator[None]:
    """Every BLAS and OpenMP pool of the process limited to one thread inside the block, the
    previous limits restored after (on a shared 2-core machine the threads' spinning over
    small arrays costs more CPU than they save)."""
    global _controller, _modules_seen
    if _controller is None or len(sys.modules) != _modules_seen:
        _controller = ThreadpoolController()
        _modules_seen = len(sys.modules)
    with _controller.limit(limits=1):
        yield
