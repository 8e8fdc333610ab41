"""The built package holds every sub-package of the project (what a wheel installs)."""

from __future__ import annotations

from pathlib import Path

import pytest
import tomllib

find_packages = pytest.importorskip("setuptools").find_packages

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_directory_is_packaged() -> None:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    include = cfg["tool"]["setuptools"]["packages"]["find"]["include"]
    packaged = set(find_packages(str(ROOT), include=include))
    on_disk = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in ROOT.glob("*/**/__init__.py")
        if p.parent.relative_to(ROOT).parts[0]
        in {"bus", "hw", "sim", "perception", "manipulation", "dialog", "behaviours"}
    }
    assert on_disk <= packaged, sorted(on_disk - packaged)
    assert {
        "behaviours.steps",
        "perception.push.tracking",
        "perception.push.descriptor",
    } <= packaged
    assert not {p for p in packaged if p.split(".")[0] in {"tests", "bench"}}
