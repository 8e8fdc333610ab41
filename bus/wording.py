"""Words every node's messages share: a count with its noun in the right number, and a reason
given a prefix once, however many layers pass it on."""

from __future__ import annotations

import re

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
