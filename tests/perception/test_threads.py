"""The cached one-thread block limits every pool and restores the limits after."""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_info  # type: ignore[import-untyped]

from perception.threads import one_thread


def _threads() -> list[int]:
    return [int(p["num_threads"]) for p in threadpool_info()]


def test_one_thread_limits_every_pool_and_restores_them() -> None:
    np.ones((4, 4)) @ np.ones((4, 4))  # BLAS loaded
    before = _threads()
    for _ in range(2):  # the second use goes through the cached controller
        with one_thread():
            assert set(_threads()) == {1}
            with one_thread():
                assert set(_threads()) == {1}
            assert set(_threads()) == {1}
        assert _threads() == before
