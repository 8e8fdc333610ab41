"""Words every node's messages share: a count with its noun in the right number, a reason
given a prefix once, however many layers pass it on, and a list of reasons each said once."""

from __future__ import annotations

import re
from collections.abc import Sequence

_PLURAL_ES = ("s", "sh", "ch", "x", "z")


def counted(n: int, noun: str, plural: str = "") -> str:
    """``n`` and the noun, singular for one: "1 push", "3 pushes", "0 questions".

    Args:
        n: the count.
        noun: the singular noun.
        plural: the plural when it is not the noun + "s"/"es" ("pieces" is regular;
            "directions" too; give it for "ply" → "plies" and the like).
    """
    if n == 1:
        return f"1 {noun}"
    if not plural:
        plural = f"{noun}es" if noun.endswith(_PLURAL_ES) else f"{noun}s"
    return f"{n} {plural}"


def prefixed(prefix: str, reason: str) -> str:
    """``"prefix: reason"``, with the prefix said once: a reason that already begins with the
    prefix's word (``"stopped"``, ``"stopped: …"``, ``"stopped during push"``) is kept as it is,
    and prefixes a lower layer stacked (``"stopped: stopped: …"``) are said once.

    Args:
        prefix: the word or words that say what kind of outcome it is ("stopped", "failed").
        reason: what happened; empty gives the prefix alone.
    """
    prefix = prefix.strip().rstrip(":").strip()
    reason = collapse(reason.strip())
    if not reason:
        return prefix
    if not prefix or re.match(rf"{re.escape(prefix)}\b", reason, re.IGNORECASE):
        return reason
    return f"{prefix}: {reason}"


_STACKED = re.compile(r"\b([\w/ ()-]{1,60}?): (?:\1: )+", re.IGNORECASE)
_SAID_AGAIN = re.compile(r"(?<![\w-])([\w-]+): (?=\1\b)", re.IGNORECASE)


def collapse(text: str) -> str:
    """``text`` with each prefix repeated back to back said once: ``"stopped: stopped: arm"``
    → ``"stopped: arm"``; a prefix word the text after it begins with again is dropped:
    ``"stopped: stopped during push"`` → ``"stopped during push"``."""
    while True:
        out = _SAID_AGAIN.sub("", _STACKED.sub(r"\1: ", text))
        if out == text:
            return out
        text = out


#: A number, or a parenthesised tuple of numbers (a point, a force), not part of a name
#: (``arm0``): what tells apart reasons that otherwise say the same thing.
_NUMBERS = re.compile(r"\(\s*[-+]?\d[\d.,\s+-]*\)|(?<![\w.])[-+]?\d+(?:\.\d+)?(?![\w])")


def said_once(items: Sequence[str], shown: int = 3, like: str = "more like it") -> list[str]:
    """``items`` with each kind said once and counted: items that differ only in their
    numbers (points, forces) are one kind, said as its first with how many more there were
    (``arm0: (0.86, 0.28, 0.79) beyond the arm's reach (and 51 more like it)``); at most
    ``shown`` kinds (0: every kind), then ``… 7 more`` for the items of the others.

    Args:
        items: the reasons, in the order they came.
        shown: kinds said at most.
        like: the words after the count of a kind's others.
    """
    kinds: dict[str, list[object]] = {}
    for item in items:
        kind = kinds.setdefault(_NUMBERS.sub("#", collapse(item.strip())), [item, 0])
        kind[1] = int(str(kind[1])) + 1
    groups = [(str(first), int(str(n))) for first, n in kinds.values()]
    keep = groups if shown < 1 else groups[:shown]
    out = [first + (f" (and {n - 1} {like})" if n > 1 else "") for first, n in keep]
    rest = sum(n for _, n in groups[len(keep) :])
    return out + ([f"… {rest} more"] if rest else [])
