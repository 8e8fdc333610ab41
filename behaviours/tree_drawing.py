"""The behaviour tree drawn for people: text (ASCII or Unicode) and graphviz, with a legend.

py_trees' own drawings use the same symbols for ``ascii`` and ``unicode``, draw conditions
as actions, use a memory glyph (Ⓜ) that Debian's DejaVu fonts lack, and name the graph
"pastafarianism"; these give every node kind its own mark in characters every font has,
title the graph after the product, and can colour each node by its status (the report's
tree after the run).
"""

from __future__ import annotations

import html
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from behaviours.feedback_words import feedback_words
from behaviours.tree_parts import KINDS
from behaviours.tree_parts import Drawn as Plain

if TYPE_CHECKING:
    from py_trees.common import Status

#: A node as the drawings take it: a py_trees behaviour (the run's tree) or a plain
#: :class:`behaviours.tree_parts.Drawn` node (``interseg tree``: py_trees not imported).
Node = Any

#: What each kind does, for the legends.
MEANING = {
    "sequence": "sequence: its children in turn, until one does not succeed",
    "selector": "selector: its children in turn, until one does not fail",
    "parallel": "parallel: all its children at once",
    "decorator": "decorator: changes its one child's result (retry, guard, repeat)",
    "condition": "condition: a question; 'no' is an answer, not an error",
    "action": "action: does something (a service call, a computation)",
}

#: Text symbols of each kind in the ASCII drawing: py_trees' own, but a condition gets its own
#: mark (py_trees draws it as an action, ``-->``): a question, with a '?' like its name.
ASCII_SYMBOLS = {
    "sequence": "{-}",
    "selector": "{o}",
    "parallel": "/_/",
    "decorator": "-^-",
    "condition": "<?>",
    "action": "-->",
}
UNICODE_SYMBOLS = {
    "sequence": "→",
    "selector": "?",
    "parallel": "⇉",
    "decorator": "◇",
    "condition": "◆",
    "action": "▸",
}
#: Graphviz shape and fill of each kind.
DOT_STYLE = {
    "sequence": ("box", "#f5b041"),
    "selector": ("octagon", "#76d7c4"),
    "parallel": ("parallelogram", "#f7dc6f"),
    "decorator": ("ellipse", "#eaecee"),
    "condition": ("diamond", "#d6eaf8"),
    "action": ("box", "#d5d8dc"),
}
#: Fill of a node by its final status (the report; keyed by ``Status.value``), and what each
#: means.
STATUS_FILL = {
    "SUCCESS": ("#82e0aa", "succeeded"),
    "FAILURE": ("#f1948a", "failed"),
    "RUNNING": ("#85c1e9", "still running"),
    "INVALID": ("#ffffff", "not run (or reset)"),
}
#: A condition that answered "no".
CONDITION_NO_FILL = ("#f9e79f", "condition answered no")


@dataclass(frozen=True)
class Drawn:
    """One node as drawn: its depth, kind, name and whether its composite remembers."""

    node: Node
    depth: int
    kind: str
    memory: bool
    last: bool


def kind_of(node: Node) -> str:
    """The node's kind (one of :data:`KINDS`); a leaf whose name ends in '?' or whose class
    is a check is a condition."""
    if isinstance(node, Plain):
        return node.kind
    import py_trees

    if isinstance(node, py_trees.composites.Sequence):
        return "sequence"
    if isinstance(node, py_trees.composites.Selector):
        return "selector"
    if isinstance(node, py_trees.composites.Parallel):
        return "parallel"
    if isinstance(node, py_trees.decorators.Decorator):
        return "decorator"
    if type(node).__name__ == "Check" or node.name.strip().endswith("?"):
        return "condition"
    return "action"


def walk(root: Node) -> Iterator[Drawn]:
    """Every node depth first, as the drawings list them."""

    def go(n: Node, depth: int, last: bool) -> Iterator[Drawn]:
        yield Drawn(n, depth, kind_of(n), bool(getattr(n, "memory", False)), last)
        for i, c in enumerate(n.children):
            yield from go(c, depth + 1, i == len(n.children) - 1)

    yield from go(root, 0, True)


#: py_trees' ASCII symbols of a composite without memory (it restarts every tick).
_NO_MEMORY = {"sequence": "[-]", "selector": "[o]"}


def symbol(kind: str, memory: bool, unicode: bool = False) -> str:
    """The text symbol drawn for a node of ``kind`` (with ``memory`` for a composite)."""
    if unicode:
        if kind in _NO_MEMORY:
            return UNICODE_SYMBOLS[kind] + ("ᵐ" if memory else "")
        return UNICODE_SYMBOLS[kind]
    if kind in _NO_MEMORY and not memory:
        return _NO_MEMORY[kind]
    return ASCII_SYMBOLS[kind]


def _ascii_tree(root: Node) -> str:
    """The ASCII drawing: py_trees' :func:`~py_trees.display.ascii_tree` line for line, from
    any node, with :data:`ASCII_SYMBOLS` (a condition's own mark)."""
    return "".join(
        f"{'    ' * d.depth}{symbol(d.kind, d.memory)} {d.node.name}\n" for d in walk(root)
    )


def text_tree(root: Node, unicode: bool = False) -> str:
    """The tree as indented text, each node's kind as a symbol (:func:`text_legend`).

    ASCII is laid out as py_trees' :func:`~py_trees.display.ascii_tree` (indented by four
    spaces a level), each kind with its own mark; Unicode draws the branches with box-drawing
    lines.
    """
    if not unicode:
        return _ascii_tree(root)
    lines = []
    open_levels: list[bool] = []  # per depth: whether more siblings follow below
    for d in walk(root):
        del open_levels[d.depth :]
        prefix = "".join("│   " if more else "    " for more in open_levels[1:])
        branch = "" if d.depth == 0 else ("└── " if d.last else "├── ")
        lines.append(f"{prefix}{branch}{symbol(d.kind, d.memory, True)} {d.node.name}")
        open_levels.append(not d.last)
    return "\n".join(lines)


_WITH_MEMORY = "with memory (goes on from the running child)"
_WITHOUT_MEMORY = "without memory (starts again from the first child every tick)"


def text_legend(unicode: bool = False) -> str:
    """What the text symbols mean: one row per symbol :func:`text_tree` can draw."""
    rows = []
    for k in KINDS:
        if k in _NO_MEMORY:
            rows.append(f"  {symbol(k, True, unicode):4s} {MEANING[k]}")
            rows.append(f"  {'':4s}   {_WITH_MEMORY}")
            rows.append(f"  {symbol(k, False, unicode):4s} {k} {_WITHOUT_MEMORY}")
        else:
            rows.append(f"  {symbol(k, False, unicode):4s} {MEANING[k]}")
    return "legend:\n" + "\n".join(rows)


def dot_tree(
    root: Node,
    title: str,
    status: Mapping[int, Status] | None = None,
    left_to_right: bool = False,
) -> str:
    """The tree as graphviz source, titled ``title``, with a legend of the node kinds (and of
    the status colours when ``status`` is given: node index in :func:`walk` order → its
    status, each node then filled by it). ``left_to_right`` lays the root out on the left,
    as the text drawings do (a page scrolls down the tree rather than across it).

    Labels use only characters DejaVu Sans has; the font is asked for by name.
    """
    font = 'fontname="DejaVu Sans"'
    out = [
        "digraph interseg {",
        f'graph [{font}, label="{_esc(title)}", labelloc=t, labeljust=l, fontsize=14, ordering=out'
        + (", rankdir=LR, nodesep=0.12, ranksep=0.3" if left_to_right else "")
        + "];",
        f"node [{font}, fontsize=10, style=filled];",
        f"edge [{font}];",
    ]
    parents: list[int] = []
    for i, d in enumerate(walk(root)):
        del parents[d.depth :]
        shape, fill = DOT_STYLE[d.kind]
        pen = "black"
        if status is not None:
            st = _value(status.get(i))
            fill = STATUS_FILL[st][0]
            if d.kind == "condition" and st == "FAILURE":
                fill = CONDITION_NO_FILL[0]
            pen = DOT_STYLE[d.kind][1] if st != "INVALID" else "#aab7b8"
        label = d.node.name + (
            "\\n" + d.kind + (", with memory" if d.memory else "")
            if d.kind in ("sequence", "selector", "parallel")
            else ""
        )
        style = "filled,rounded" if d.kind == "action" else "filled"
        out.append(
            f'n{i} [label="{_esc(label, keep_newlines=True)}", shape={shape}, style="{style}", '
            f'fillcolor="{fill}", color="{pen}", penwidth={2 if status is not None else 1}];'
        )
        if parents:
            out.append(f"n{parents[-1]} -> n{i};")
        parents.append(i)
    out.append(_dot_legend(status is not None))
    out.append("}")
    return "\n".join(out) + "\n"


def _dot_legend(with_status: bool) -> str:
    rows = []
    for k in KINDS:
        shape, colour = DOT_STYLE[k]
        # with status, fill means status and the kind is the shape and its outline colour
        cell = f'color="{colour}" border="3"' if with_status else f'bgcolor="{colour}"'
        rows.append(
            f"<tr><td {cell}>{'rounded box' if k == 'action' else shape}</td>"
            f'<td align="left">{html.escape(MEANING[k])}</td></tr>'
        )
    if with_status:
        fills = [*STATUS_FILL.values(), CONDITION_NO_FILL]
        rows += [
            f'<tr><td bgcolor="{fill}"> </td><td align="left">fill: {html.escape(what)}</td></tr>'
            for fill, what in fills
        ]
        rows.append(
            '<tr><td> </td><td align="left">shape and outline colour: the node\'s kind</td></tr>'
        )
    table = (
        '<table border="0" cellborder="1" cellspacing="0" cellpadding="3">'
        '<tr><td colspan="2"><b>legend</b></td></tr>' + "".join(rows) + "</table>"
    )
    return (
        'subgraph cluster_legend { label=""; color="#aab7b8"; '
        f"legend [shape=plain, style=solid, label=<{table}>]; }}"
    )


def _esc(text: str, keep_newlines: bool = False) -> str:
    s = text.replace("\\", "\\\\").replace('"', '\\"')
    return s.replace("\\\\n", "\\n") if keep_newlines else s


#: How each status reads in the text drawing of a run's tree (keyed by ``Status.value``).
STATUS_WORD = {
    "SUCCESS": "succeeded",
    "FAILURE": "failed",
    "RUNNING": "running",
    "INVALID": "not run",
}


def _value(status: Status | None) -> str:
    """A status' name ("SUCCESS"…); none is "INVALID" (not run)."""
    return "INVALID" if status is None else str(status.value)


def status_text(root: Node, status: Mapping[int, Status]) -> str:
    """The tree as indented ASCII text with each node's status (``status``: by position in
    :func:`walk`; a missing one is "not run") and its last feedback message; a condition
    that failed reads "answered no"."""
    lines = []
    for i, d in enumerate(walk(root)):
        st = _value(status.get(i))
        word = "answered no" if d.kind == "condition" and st == "FAILURE" else STATUS_WORD[st]
        feedback = feedback_words(str(d.node.feedback_message or ""))
        lines.append(
            f"{'    ' * d.depth}{ASCII_SYMBOLS[d.kind]} {d.node.name} [{word}]"
            + (f" -- {feedback}" if feedback and st != "INVALID" else "")
        )
    return "\n".join(lines)
