"""The parts :mod:`behaviours.trees` builds its tree from: py_trees' (to run it) or plain
nodes that only say what they are (to draw it without importing py_trees).

:mod:`behaviours.trees` names every part through :func:`parts`, so one ``create_root`` builds
both: the run's tree with :data:`RUN` (py_trees' composites and decorators, the leaves of
:mod:`behaviours.leaves`), and the same tree as :class:`Drawn` nodes with :data:`DRAW`
(``interseg tree``: py_trees imports pydot and multiprocessing, which drawing does not need).
"""

from __future__ import annotations

import contextvars
from collections.abc import Callable, Iterator
from collections.abc import Sequence as Seq
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any


@dataclass(eq=False)
class Drawn:
    """A node of the tree as drawn: its name, kind (one of :data:`KINDS`), whether its
    composite remembers the running child, and its children; never run."""

    name: str
    kind: str
    memory: bool = False
    children: list[Drawn] = field(default_factory=list)
    feedback_message: str = ""

    def iterate(self) -> Iterator[Drawn]:
        """This node and every node under it, depth first (as py_trees' ``iterate``)."""
        yield self
        for c in self.children:
            yield from c.iterate()


#: Node kinds, in the legends' order.
KINDS = ("sequence", "selector", "parallel", "decorator", "condition", "action")


def _leaf_kind(name: str, condition: bool) -> str:
    return "condition" if condition or name.strip().endswith("?") else "action"


class _DrawParts:
    """Plain :class:`Drawn` nodes, with the signatures of the parts of :class:`_RunParts`."""

    def Sequence(self, name: str, memory: bool, children: Seq[Any]) -> Drawn:
        return Drawn(name, "sequence", memory, list(children))

    def Selector(self, name: str, memory: bool, children: Seq[Any]) -> Drawn:
        return Drawn(name, "selector", memory, list(children))

    def decorator(self, kind: str, name: str, child: Any, **kwargs: Any) -> Drawn:
        return Drawn(name, "decorator", False, [child])

    def Check(self, name: str, *args: Any, **kwargs: Any) -> Drawn:
        return Drawn(name, _leaf_kind(name, True))

    def Compute(self, name: str, *args: Any, **kwargs: Any) -> Drawn:
        return Drawn(name, _leaf_kind(name, False))

    def ServiceCall(self, name: str, *args: Any, **kwargs: Any) -> Drawn:
        return Drawn(name, _leaf_kind(name, False))

    def SafetyGuard(self, name: str, child: Any, monitor: Any) -> Drawn:
        return Drawn(name, "decorator", False, [child])

    def WrenchMonitor(self, *args: Any) -> Any:
        return None

    def first_failure(self, root: Any) -> Callable[[], str]:
        return lambda: ""


class _RunParts:
    """py_trees' stock parts and :mod:`behaviours.leaves`' leaves (imported when first used)."""

    def Sequence(self, name: str, memory: bool, children: Seq[Any]) -> Any:
        import py_trees

        return py_trees.composites.Sequence(name=name, memory=memory, children=list(children))

    def Selector(self, name: str, memory: bool, children: Seq[Any]) -> Any:
        import py_trees

        return py_trees.composites.Selector(name=name, memory=memory, children=list(children))

    def decorator(self, kind: str, name: str, child: Any, **kwargs: Any) -> Any:
        """``py_trees.decorators.<kind>(name=, child=, **kwargs)``."""
        import py_trees

        return getattr(py_trees.decorators, kind)(name=name, child=child, **kwargs)

    def Check(self, *args: Any, **kwargs: Any) -> Any:
        from behaviours.leaves import Check

        return Check(*args, **kwargs)

    def Compute(self, *args: Any, **kwargs: Any) -> Any:
        from behaviours.leaves import Compute

        return Compute(*args, **kwargs)

    def ServiceCall(self, *args: Any, **kwargs: Any) -> Any:
        from behaviours.leaves import ServiceCall

        return ServiceCall(*args, **kwargs)

    def SafetyGuard(self, name: str, child: Any, monitor: Any) -> Any:
        from behaviours.leaves import SafetyGuard

        return SafetyGuard(name, child, monitor)

    def WrenchMonitor(self, *args: Any) -> Any:
        from behaviours.leaves import WrenchMonitor

        return WrenchMonitor(*args)

    def first_failure(self, root: Any) -> Callable[[], str]:
        """The first failed leaf under ``root`` and its message, when asked."""
        from py_trees.common import Status

        def why() -> str:
            for node in root.iterate():
                if node.status == Status.FAILURE and not node.children and node.feedback_message:
                    return f"{node.name}: {node.feedback_message}"
            return ""

        return why


RUN = _RunParts()
DRAW = _DrawParts()
_CURRENT: contextvars.ContextVar[_RunParts | _DrawParts] = contextvars.ContextVar(
    "tree_parts", default=RUN
)


def parts() -> Any:
    """The parts the tree being built is made of (:data:`RUN` unless :func:`drawing`)."""
    return _CURRENT.get()


@contextmanager
def drawing() -> Iterator[None]:
    """Build trees from :data:`DRAW`'s plain nodes while inside."""
    token = _CURRENT.set(DRAW)
    try:
        yield
    finally:
        _CURRENT.reset(token)
