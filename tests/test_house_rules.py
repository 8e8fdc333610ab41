"""The house rules of docs/architecture.md, checked: module and function sizes, and which
modules may import the bus's transport."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("bus", "hw", "sim", "perception", "manipulation", "dialog", "behaviours")
REASON = re.compile(r"500 lines|this size", re.IGNORECASE)


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


@pytest.mark.slow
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


@pytest.mark.slow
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


#: The bus's transport and the frameworks the algorithm modules may not import: only each
#: service package's ``service`` module talks to the bus (docs/architecture.md).
TRANSPORT = ("zenoh", "py_trees", "pybullet", "bus.session", "bus.rpc", "bus.node")
SERVICE_PACKAGES = ("perception", "manipulation", "dialog")


def _imported(tree: ast.AST) -> set[str]:
    """Every module an ``import`` or ``from … import`` names, at any depth (lazy ones too)."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def _is_in(name: str, modules: tuple[str, ...]) -> bool:
    return any(name == m or name.startswith(f"{m}.") for m in modules)


@pytest.mark.slow
def test_only_the_service_modules_import_the_bus_transport() -> None:
    """Algorithm modules use the bus's message and error types only (``bus.messages``,
    ``bus.errors``, …); the transport is the service modules'."""
    offenders, services_on_the_bus = [], set()
    for pkg in SERVICE_PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            module = ".".join(p.relative_to(ROOT).with_suffix("").parts)
            found = sorted(n for n in _imported(ast.parse(p.read_text())) if _is_in(n, TRANSPORT))
            if module == f"{pkg}.service":
                if found:
                    services_on_the_bus.add(module)
            elif found:
                offenders.append(f"{module}: {', '.join(found)}")
    assert not offenders, offenders
    assert services_on_the_bus == {f"{pkg}.service" for pkg in SERVICE_PACKAGES}


def test_the_import_linter_contract_says_the_same() -> None:
    """pyproject.toml's "algorithm modules are pure" contract forbids :data:`TRANSPORT` to
    the three service packages and lets only their ``service`` modules through."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11 on

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (pure,) = [c for c in config["contracts"] if c["name"].startswith("algorithm modules")]
    assert sorted(pure["source_modules"]) == sorted(SERVICE_PACKAGES)
    assert sorted(pure["forbidden_modules"]) == sorted(TRANSPORT)
    rules = pure.get("ignored_imports", pure.get("ignore_imports", []))
    let_through = {rule.split(" -> ")[0] for rule in rules}
    assert let_through == {f"{pkg}.service" for pkg in SERVICE_PACKAGES}


def _package_modules(pkg: Path) -> set[str]:
    """The public modules and sub-packages of the package ``pkg``."""
    files = {p.stem for p in pkg.glob("*.py") if not p.stem.startswith("_")}
    return files | {d.name for d in pkg.iterdir() if (d / "__init__.py").is_file()}


def _all_of(tree: ast.Module) -> list[str]:
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            return list(ast.literal_eval(node.value))
    return []


def test_every_package_init_says_what_it_holds_and_exports_it() -> None:
    """Each package's ``__init__`` names every module of it in its docstring and has an
    ``__all__``; a top-level package exports its modules, each of them (docs/architecture.md:
    "Each package's ``__init__.py`` lists its modules")."""
    unnamed, wrong_all = [], []
    for pkg in PACKAGES:
        for init in sorted((ROOT / pkg).rglob("__init__.py")):
            tree = ast.parse(init.read_text())
            doc = ast.get_docstring(tree) or ""
            modules = _package_modules(init.parent)
            where = str(init.relative_to(ROOT))
            unnamed += [f"{where}: {m}" for m in sorted(modules) if not re.search(rf"\b{m}\b", doc)]
            exported = _all_of(tree)
            if not exported or (init.parent == ROOT / pkg and sorted(exported) != sorted(modules)):
                wrong_all.append(f"{where}: __all__ {sorted(exported)} vs {sorted(modules)}")
    assert not unnamed, f"modules the package docstring does not name: {unnamed}"
    assert not wrong_all, wrong_all


def test_the_architecture_names_every_module() -> None:
    """docs/architecture.md's layout block names each module and sub-package of the packages,
    so a newcomer finds from it where each is (a new module goes into the layout too)."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    start = text.index("```\nbus/")  # the layout: one block, a package a paragraph
    doc = text[start : text.index("```", start + 3)]
    missing = [
        str(p.relative_to(ROOT))
        for p in _modules()
        if not (name := p.parent.name if p.stem == "__init__" else p.stem).startswith("_")
        and not re.search(rf"\b{name}\b", doc)
    ]
    assert not missing, f"modules docs/architecture.md does not name: {missing}"
