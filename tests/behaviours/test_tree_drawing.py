"""The tree drawings: ASCII, Unicode and graphviz, with legends, titles and status colours."""

from __future__ import annotations

import dataclasses
import re

import py_trees
import pytest
from py_trees.common import Status

from behaviours.commands.tree import render
from behaviours.config import AppConfig
from behaviours.tree_drawing import (
    CONDITION_NO_FILL,
    STATUS_FILL,
    dot_tree,
    kind_of,
    text_legend,
    text_tree,
    walk,
)
from behaviours.trees import create_root


def _dejavu_sans() -> set[int]:
    """The code points DejaVu Sans (Debian's default font, which matplotlib ships) covers."""
    from matplotlib import font_manager, ft2font

    path = font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans"))
    return set(ft2font.FT2Font(path).get_charmap())


def _small() -> py_trees.behaviour.Behaviour:
    ok = py_trees.behaviours.Success(name="Do it")
    ask = py_trees.behaviours.Failure(name="Ready?")
    sel = py_trees.composites.Selector("Either", memory=False, children=[ask, ok])
    return py_trees.composites.Sequence(
        "Root",
        memory=True,
        children=[
            sel,
            py_trees.decorators.Inverter("Not", child=py_trees.behaviours.Failure(name="Other")),
        ],
    )


def test_unicode_differs_from_ascii_and_each_has_a_legend() -> None:
    a, u = render("ascii").decode(), render("unicode").decode()
    assert a != u
    assert a.startswith(py_trees.display.ascii_tree(create_root()).rstrip("\n"))
    assert "legend:" in a and "legend:" in u
    assert "├── " in u and "→ᵐ interseg" in u
    a.encode("ascii")  # the ASCII drawing is ASCII


def test_unicode_tree_draws_each_nodes_kind_and_branches() -> None:
    lines = text_tree(_small(), unicode=True).splitlines()
    assert lines == [
        "→ᵐ Root",
        "├── ? Either",
        "│   ├── ◆ Ready?",
        "│   └── ▸ Do it",
        "└── ◇ Not",
        "    └── ▸ Other",
    ]


def test_drawings_use_only_characters_debians_fonts_have() -> None:
    have = _dejavu_sans()
    for fmt in ("unicode", "dot"):
        text = render(fmt).decode()
        missing = {c for c in text if ord(c) > 127 and ord(c) not in have}
        assert not missing, (fmt, missing)
    assert "Ⓜ" not in render("dot").decode()  # py_trees' memory glyph, missing in DejaVu


def test_the_graph_is_titled_after_the_product_with_a_legend() -> None:
    dot = render("dot").decode()
    assert dot.startswith("digraph interseg {") and "pastafarianism" not in dot
    assert 'label="interseg: the behaviour tree of interseg explore' in dot
    assert "cluster_legend" in dot and "selector: its children in turn" in dot
    assert "interseg session (with a person)" in render("dot", person=True).decode()


def test_status_colours_and_a_condition_answering_no() -> None:
    root = _small()
    nodes = list(walk(root))
    assert [kind_of(d.node) for d in nodes] == [
        "sequence",
        "selector",
        "condition",
        "action",
        "decorator",
        "action",
    ]
    status = {0: Status.SUCCESS, 1: Status.SUCCESS, 2: Status.FAILURE, 3: Status.SUCCESS}
    dot = dot_tree(root, "t", status)
    fill = dict(re.findall(r'(n\d+) \[label=.*?fillcolor="(#[0-9a-f]+)"', dot))
    assert fill["n0"] == STATUS_FILL["SUCCESS"][0]
    assert fill["n2"] == CONDITION_NO_FILL[0]  # a "no", not drawn as an error
    assert fill["n5"] == STATUS_FILL["INVALID"][0]  # never ran
    assert "fill: condition answered no" in dot


def test_person_changes_the_tree() -> None:
    explore = text_tree(create_root(AppConfig()))
    session = text_tree(create_root(dataclasses.replace(AppConfig(), person=True)))
    assert explore != session
    assert render("ascii") != render("ascii", person=True)


@pytest.mark.slow
def test_drawing_the_tree_imports_no_heavy_library() -> None:
    """`interseg tree` builds the tree and its configuration without numpy, zenoh, YAML or
    anything heavier (the steps and the bus are imported when the tree runs; what made it
    take seconds; bench_startup.py times it)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from behaviours.cli import main\n"
        "assert main(['tree']) == 0 and main(['tree', '--person', '--format', 'dot']) == 0\n"
        "heavy = ('numpy', 'zenoh', 'yaml', 'scipy', 'sklearn', 'cv2', 'open3d', 'pybullet',\n"
        "         'matplotlib', 'behaviours.steps', 'bus.messages', 'bus.session')\n"
        "print('HEAVY', sorted(m for m in heavy if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    assert "HEAVY []" in out, out.splitlines()[-1]


def test_the_drawn_tree_is_the_tree_the_run_sets_up() -> None:
    """The tree `interseg tree` draws, its leaves' work made only when set up, is the run's:
    every leaf's service call and step resolves to the one in behaviours.steps, and making
    them changes no node."""
    from behaviours import steps
    from behaviours.leaves import Check, Compute, ServiceCall
    from behaviours.trees import StepRef

    for person in (False, True):
        cfg = dataclasses.replace(AppConfig(), person=person)
        root = create_root(cfg)
        drawn = text_tree(root)
        services = set()
        for node in root.iterate():
            if isinstance(node, ServiceCall):
                services.add(node.call.service)  # made now, as setup() makes it
            fn = getattr(node, "predicate", None) if isinstance(node, Check) else None
            fn = node.fn if isinstance(node, Compute) else fn
            if isinstance(fn, StepRef):
                assert fn.target is getattr(steps, fn.name)
        assert text_tree(root) == drawn
        assert {"head/capture", "perception/segment", "manipulation/push"} <= services
        assert ("dialog/ask" in services) == person


@pytest.mark.parametrize("retries", [0, 2])
@pytest.mark.parametrize("person", [False, True])
def test_interseg_tree_draws_the_run_tree_without_py_trees(person: bool, retries: int) -> None:
    """`interseg tree` builds the tree from plain nodes (tree_parts.DRAW): every drawing of
    it is the drawing of the tree the run builds from py_trees' parts."""
    from behaviours.trees import draw_root

    cfg = dataclasses.replace(AppConfig(), person=person)
    cfg = dataclasses.replace(cfg, timeouts=dataclasses.replace(cfg.timeouts, retries=retries))
    plain, run = draw_root(cfg), create_root(cfg)
    assert text_tree(plain) == text_tree(run) == str(py_trees.display.ascii_tree(run))
    assert text_tree(plain, unicode=True) == text_tree(run, unicode=True)
    assert dot_tree(plain, "t") == dot_tree(run, "t")
    statuses = {i: Status.SUCCESS for i in range(0, 60, 3)}
    assert dot_tree(plain, "t", statuses) == dot_tree(run, "t", statuses)


@pytest.mark.slow
def test_the_tree_command_imports_no_py_trees() -> None:
    import subprocess
    import sys

    code = (
        "import sys; from behaviours.commands.tree import render; render('ascii'); "
        "render('dot', person=True); print(sorted(m for m in sys.modules if m.startswith("
        "('py_trees', 'pydot', 'multiprocessing'))))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]", done.stdout


def _every_kind() -> py_trees.behaviour.Behaviour:
    """A tree with each node kind, composites with and without memory."""
    B = py_trees.behaviours

    def leaves(tag: str) -> list[py_trees.behaviour.Behaviour]:
        return [B.Success(name=f"Act {tag}"), B.Failure(name=f"Ready {tag}?")]

    comps: list[py_trees.behaviour.Behaviour] = []
    for memory in (True, False):
        comps.append(py_trees.composites.Sequence(f"Seq {memory}", memory, leaves(f"s{memory}")))
        comps.append(py_trees.composites.Selector(f"Sel {memory}", memory, leaves(f"o{memory}")))
    comps.append(
        py_trees.composites.Parallel(
            "Par", py_trees.common.ParallelPolicy.SuccessOnAll(), children=leaves("p")
        )
    )
    comps.append(py_trees.decorators.Inverter("Not", child=B.Success(name="Inner")))
    return py_trees.composites.Sequence("Root", memory=True, children=comps)


@pytest.mark.parametrize("unicode", [False, True])
def test_the_legend_names_every_symbol_drawn(unicode: bool) -> None:
    drawn = text_tree(_every_kind(), unicode)
    symbols = {re.sub(r"^[\s│├└─]*", "", line).split(" ")[0] for line in drawn.splitlines()}
    legend = {row.split()[0] for row in text_legend(unicode).splitlines()[1:] if row[2] != " "}
    assert len(symbols) == (8 if unicode else 7)  # memory told apart for both composites
    assert symbols <= legend, f"not in the legend: {symbols - legend}"
