"""Tokenizing typed or recognised text into the grammar's words."""

from __future__ import annotations

import re
from collections.abc import Mapping
from types import MappingProxyType

_CONTRACTIONS: Mapping[str, str] = MappingProxyType(
    {
        "that's": "that is",
        "it's": "it is",
        "they're": "they are",
        "one's": "one is",
        "there's": "there is",
        "what's": "what is",
        "i'm": "i am",
        "you're": "you are",
        "let's": "let us",
        "isn't": "is not",
        "aren't": "are not",
        "doesn't": "does not",
        "shouldn't": "should not",
        "wouldn't": "would not",
        "won't": "will not",
        "couldn't": "could not",
        "mustn't": "must not",
        "there're": "there are",
        "those're": "those are",
        "thats": "that is",
        "its": "it is",
        "theyre": "they are",
        "dont": "don't",
        "i'd": "i would",
        "you'd": "you would",
        "you'll": "you will",
        "i'll": "i will",
        "we'd": "we would",
    }
)

# Informal and chat spellings of grammar words, one word each ("eachother", "pls", "ya"):
# read as the word they spell, so the grammar needs no variant of its own.
_INFORMAL: Mapping[str, str] = MappingProxyType(
    {
        "eachother": "each other",
        "eachothers": "each other",
        "oneanother": "one another",
        "ontop": "on top",
        "sidebyside": "side by side",
        "nextto": "next to",
        "ya": "yeah",
        "yah": "yeah",
        "yea": "yeah",
        "yeh": "yeah",
        "yass": "yes",
        "yess": "yes",
        "yesss": "yes",
        "noo": "no",
        "nooo": "no",
        "pls": "please",
        "plz": "please",
        "plis": "please",
        "thx": "thanks",
        "ty": "thanks",
        "u": "you",
        "cuz": "because",
        "cos": "because",
        "coz": "because",
        "cause": "because",
        "bc": "because",
        "obj": "object",
        "objs": "objects",
        "colors": "colours",
        "color": "colour",
    }
)
# Verbs of appearance with "like" / "to be" say no more than the copula ("seems like two
# objects", "appears to be stacked"; a bare "looks" is the grammar's own: "looks good"), and
# verbs of composition no more than "contains" ("consists of three objects", "is made up of
# two boxes"): each sequence is read as the word it means. Longest first; whole words.
_SAME_AS: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...] = (
    (("looks", "like"), ("is",)),
    (("seems", "to", "be"), ("is",)),
    (("seems", "like"), ("is",)),
    (("appears", "to", "be"), ("is",)),
    (("look", "to", "be"), ("are",)),
    (("seem", "to", "be"), ("are",)),
    (("appear", "to", "be"), ("are",)),
    (("seem", "like"), ("are",)),
    (("consists", "of"), ("contains",)),
    (("consist", "of"), ("contain",)),
    (("is", "made", "up", "of"), ("contains",)),
    (("is", "made", "of"), ("contains",)),
    (("is", "composed", "of"), ("contains",)),
    (("comprises",), ("contains",)),
    (("includes",), ("contains",)),
)


def _same_as(words: list[str]) -> list[str]:
    out: list[str] = []
    k = 0
    while k < len(words):
        for seq, means in _SAME_AS:
            if tuple(words[k : k + len(seq)]) == seq:
                out.extend(means)
                k += len(seq)
                break
        else:
            out.append(words[k])
            k += 1
    return out


FILLERS = frozenset(
    {
        "uh",
        "um",
        "uhm",
        "umm",
        "er",
        "erm",
        "hmm",
        "hm",
        "ah",
        "eh",
        "mm",
        "oh",
        "uhh",
        "ehm",
        "mmm",
        "ahh",
    }
)


def tokenize(text: str) -> list[str]:
    """Split typed or recognised text into words.

    Lower case, punctuation dropped, contractions expanded ("that's" → "that is"), informal
    spellings read as the word they spell ("eachother", "pls"), verbs of appearance and
    composition read as the copula and "contains", cut-off words ("gr-") dropped.

    >>> tokenize("No, the yel- yellow one!")
    ['no', 'the', 'yellow', 'one']
    """
    # a hyphen inside a word joins a compound ("right-hand", "side-by-side"): its parts
    # are words; a hyphen before a space or the end cuts a word off ("yel- yellow")
    lowered = text.lower().replace("’", "'")
    # "mm-hmm", "mmhmm", "m-hm": the murmured yes (a bare "hmm" is a hesitation)
    lowered = re.sub(r"\bm+-?h+m+\b", "mhm", lowered)
    joined = re.sub(r"(?<=[a-z0-9])-(?=[a-z0-9])", " ", lowered)
    raw = re.findall(r"[a-z0-9']+-?", joined)
    out: list[str] = []
    for w in raw:
        if w.endswith("-"):
            continue
        if w == "hand" and out and out[-1] in ("left", "right"):
            continue  # "the right-hand one", "on the left hand side"
        w = w.strip("'")
        if not w:
            continue
        if w == "huh" and out and out[-1] == "uh":
            out[-1] = "uhhuh"
            continue
        if w not in _CONTRACTIONS and w.endswith("'s") and len(w) > 2:
            out.extend([w[:-2], "is"])  # "the green's fine", "the left one's wrong"
            continue
        w = _INFORMAL.get(w, w)
        out.extend(_CONTRACTIONS.get(w, w).split())
    return _same_as(out)
