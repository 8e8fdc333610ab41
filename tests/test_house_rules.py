"""The house rules of docs/architecture.md, checked: module and function sizes."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("bus", "hw", "sim", "perception", "manipulation", "dialog", "behaviours")
REASON = re.compile(r"500 lines|this size", re.IGNORECASE)


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def test_no_module_over_800_lines_and_a_reason_at_the_top_of_those_over_500() -> None:
    over, unexplained = [], []
    for p in _modules():
        src = p.read_text()
        n = len(src.splitlines())
        name = str(p.relative_to(ROOT))
        if n > 800:
            over.append(f"{name} ({n})")
        elif n > 500 and not REASON.search(ast.get_docstring(ast.parse(src)) or ""):
            unexplained.append(f"{name} ({n})")
    assert not over, f"modules over 800 lines: {over}"
    assert not unexplained, f"over 500 lines without the reason in the docstring: {unexplained}"


def test_no_function_over_80_lines() -> None:
    long = [
        f"{p.relative_to(ROOT)}:{f.lineno} {f.name} ({f.end_lineno - f.lineno + 1})"
        for p in _modules()
        for f in ast.walk(ast.parse(p.read_text()))
        if isinstance(f, ast.FunctionDef | ast.AsyncFunctionDef)
        and f.end_lineno is not None
        and f.end_lineno - f.lineno + 1 > 80
    ]
    assert not long, long
