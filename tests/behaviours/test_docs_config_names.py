"""The config sections and fields the docs name are the ones the config loader accepts."""

from __future__ import annotations

import dataclasses
import enum
import importlib.util
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from behaviours.config import _MOVED, AppConfig, load_config

ROOT = Path(__file__).resolve().parents[2]
#: The docs a user reads for the config (docs/tuning.md is a log: it names the sections of
#: the day each entry was written, and is not rewritten).
DOCS = [
    ROOT / "README.md",
    ROOT / "behaviours" / "README.md",
    *sorted(p for p in (ROOT / "docs").glob("*.md") if p.name != "tuning.md"),
]
#: A dotted name in backticks, optionally after "AppConfig." or "--config" wording.
DOTTED = re.compile(r"`(?:AppConfig\.)?([a-z_]+(?:\.[A-Za-z_][A-Za-z0-9_]*)+)`")
SECTIONS = {f.name for f in dataclasses.fields(AppConfig)} | set(_MOVED)


def config_names(text: str) -> set[str]:
    """The dotted names in ``text`` whose first part is a config section (or a moved one)."""
    return {m for m in DOTTED.findall(text) if m.split(".")[0] in SECTIONS}


#: Where the docs' code names start: the top-level packages, and the tree's steps (the
#: architecture's table names a leaf as ``look.capture_call``, in ``behaviours/steps/``).
CODE_ROOTS = ("", "behaviours.steps.")


def _is_code(name: str) -> bool:
    """``name`` is a module, or an attribute of one (``perception.ranker.Ranker``), from one
    of :data:`CODE_ROOTS`."""
    return any(_resolves(root + name) for root in CODE_ROOTS)


def _resolves(name: str) -> bool:
    """``name`` is a module, or a top-level name of one, found without importing the module
    (a package's ``__init__`` is imported by the lookup)."""
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        try:
            spec = importlib.util.find_spec(".".join(parts[:n]))
        except (ImportError, ValueError):
            spec = None
        if spec is None or spec.origin is None:
            continue
        rest = parts[n:]
        if not rest:
            return True
        source = Path(spec.origin).read_text(encoding="utf-8")
        defined = rf"^(?:def|class) {rest[0]}\b|^{rest[0]}\s*[:=]|import .*\b{rest[0]}\b"
        return re.search(defined, source, re.MULTILINE) is not None
    return False


def _yaml_value(v: Any) -> Any:
    if isinstance(v, enum.Enum):
        return v.value
    if isinstance(v, tuple):
        return [_yaml_value(x) for x in v]
    return v


def _as_file(name: str) -> dict[str, Any] | None:
    """A config file that sets what ``name`` names (its default value, or an empty section);
    None: AppConfig has no such field."""
    obj: Any = AppConfig()
    for part in name.split("."):
        if not dataclasses.is_dataclass(obj) or part not in {
            f.name for f in dataclasses.fields(obj)
        }:
            return None
        obj = getattr(obj, part)
    leaf: Any = {} if dataclasses.is_dataclass(obj) else _yaml_value(obj)
    for part in reversed(name.split(".")):
        leaf = {part: leaf}
    return leaf  # type: ignore[no-any-return]


def test_the_extractor_finds_config_names_and_not_modules() -> None:
    text = "set `perception.tracking`, `AppConfig.safety.max_force_N`; see `behaviours.config`"
    assert config_names(text) == {"perception.tracking", "safety.max_force_N"}
    assert _as_file("push.tracking") is None and _is_code("perception.ranker")
    assert not _is_code("push.tracking")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_config_name_a_doc_gives_is_accepted(doc: Path, tmp_path: Path) -> None:
    wrong = []
    for name in sorted(config_names(doc.read_text(encoding="utf-8"))):
        data = _as_file(name)
        if data is None:
            if not _is_code(name):
                wrong.append(f"{name}: no such config field")
            continue
        path = tmp_path / "c.yaml"
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
        try:
            load_config(path)
        except Exception as exc:
            wrong.append(f"{name}: {exc}")
    assert not wrong, f"{doc.name} names config the loader refuses: {wrong}"
