"""Shared fixtures: loopback zenoh sessions, the data folder, a clean py_trees blackboard."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def data_dir() -> Path:
    """The shared development data folder (``INTERSEG_DATA`` or ``../shared/data``)."""
    return Path(os.environ.get("INTERSEG_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture
def data_root() -> Path:
    """The data folder; skips the test when it is absent."""
    root = data_dir()
    if not root.is_dir():
        pytest.skip(f"development data not found at {root} (set INTERSEG_DATA)")
    return root


@pytest.fixture
def sessions() -> Iterator[list]:  # type: ignore[type-arg]
    """Two zenoh sessions linked on a private loopback port."""
    from bus.session import open_loopback_group

    group = open_loopback_group(2)
    yield group
    for s in group:
        s.close()


@pytest.fixture
def clean_blackboard() -> Iterator[None]:
    """py_trees' blackboard emptied before and after the test (it is process-wide)."""
    import py_trees

    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()
