"""Conversions between object concepts and the :class:`bus.acts.ObjectRef` of dialog acts."""

from __future__ import annotations

from collections.abc import Sequence

from bus.acts import ObjectRef, Relation
from dialog.concepts import COLOR_NAMES, PLACE_NAMES, SIZE_NAMES, Concept
from dialog.tokens import FILLERS

ANAPHORA = "anaphora"
#: "the other one": the segment besides the one asked about (resolved by the action manager)
OTHER = "other"

_COLOR_BY_NAME = {v: k for k, v in COLOR_NAMES.items()}
_PLACE_BY_NAME = {v: k for k, v in PLACE_NAMES.items()}
_PLACE_ALIASES = {
    "left": "leftmost",
    "right": "rightmost",
    "top": "on top",
    "ontop": "on top",
    "center": "middle",
    "centre": "middle",
    "front": "front",
    "back": "back",
    "behind": "back",
    "rear": "back",
}
_SIZE_BY_NAME = {v: k for k, v in SIZE_NAMES.items()}
_SIZE_ALIASES = {"big": "biggest", "large": "biggest", "largest": "biggest", "small": "smallest"}
_COLOR_ALIASES = {"gray": "grey", "violet": "purple"}

RELATION_CONCEPT = {
    Relation.TOP_OF: "TopOf",
    Relation.NEXT_TO: "NextTo",
    Relation.IN_FRONT_OF: "InFrontOf",
}
CONCEPT_RELATION = {v: k for k, v in RELATION_CONCEPT.items()}


def norm_color(name: str | None) -> str | None:
    """A colour name of the vocabulary, or None when unknown."""
    if name is None:
        return None
    n = _COLOR_ALIASES.get(name.strip().lower(), name.strip().lower())
    return n if n in _COLOR_BY_NAME else None


def norm_place(name: str | None) -> str | None:
    """A place name of the vocabulary (leftmost, rightmost, front, back, middle, on top)."""
    if name is None:
        return None
    n = name.strip().lower()
    n = _PLACE_ALIASES.get(n, n)
    return n if n in _PLACE_BY_NAME else None


def norm_size(name: str | None) -> str | None:
    """A size name of the vocabulary (biggest, smallest)."""
    if name is None:
        return None
    n = name.strip().lower()
    n = _SIZE_ALIASES.get(n, n)
    return n if n in _SIZE_BY_NAME else None


def concept_to_ref(c: Concept) -> ObjectRef:
    """An Object (or a bare Color / Place / Size / Anaphora) concept as an ObjectRef."""
    if c.kind == "Anaphora":
        return ObjectRef(ref=ANAPHORA)
    if c.kind == "Other":
        return ObjectRef(ref=OTHER)
    if c.isa("Color"):
        return ObjectRef(color=COLOR_NAMES[c.kind])
    if c.isa("Place"):
        return ObjectRef(place=PLACE_NAMES[c.kind])
    if c.isa("Size"):
        return ObjectRef(size=SIZE_NAMES[c.kind])
    col, pl, sz = c.arg("color"), c.arg("place"), c.arg("size")
    return ObjectRef(
        color=COLOR_NAMES[col.kind] if col is not None else None,
        place=PLACE_NAMES[pl.kind] if pl is not None else None,
        size=SIZE_NAMES[sz.kind] if sz is not None else None,
    )


def ref_to_concept(ref: ObjectRef) -> Concept:
    """How the vocalizer says an ObjectRef: anaphora → ``Anaphora``, else an ``Object``."""
    if ref.ref == ANAPHORA:
        return Concept("Anaphora")
    args: dict[str, Concept | int] = {}
    color = norm_color(ref.color)
    if color is not None:
        args["color"] = Concept(_COLOR_BY_NAME[color])
    place = norm_place(ref.place)
    if place is not None:
        args["place"] = Concept(_PLACE_BY_NAME[place])
    size = norm_size(ref.size)
    if size is not None and "place" not in args:
        args["size"] = Concept(_SIZE_BY_NAME[size])
    if not args:
        return Concept("Anaphora")
    return Concept("Object", args)


def describes(ref: ObjectRef, segment: ObjectRef) -> bool:
    """Whether every attribute ``ref`` names matches the segment's. A place said with a
    colour also matches the segment's place or size among the segments of that colour
    (``segment.among``): "the white one on the left" is the left one of the white ones, "the
    biggest blue one" the biggest of the blue ones."""
    for mine, theirs, norm in (
        (ref.color, segment.color, norm_color),
        (ref.place, segment.place, norm_place),
        (ref.size, segment.size, norm_size),
    ):
        if mine is None or norm(mine) == norm(theirs):
            continue
        group = {norm(w) for w in segment.among or ()} - {None}
        if not (norm is not norm_color and ref.color is not None and norm(mine) in group):
            return False
    return not (ref.id is not None and segment.id is not None and ref.id != segment.id)


def same_description(a: ObjectRef | None, b: ObjectRef | None) -> bool:
    """Whether two refs say the same (ids ignored)."""
    if a is None or b is None:
        return a is b
    return (a.color, a.place, a.size, a.ref) == (b.color, b.place, b.size, b.ref)


def members(c: Concept | None) -> list[Concept]:
    """The references of a group of them (``Objects``, or a merge of one), in the order said."""
    group = c.arg("objects") if c is not None and c.isa("Action") else c
    if group is None or group.kind != "Objects":
        return []
    return [x for _, x in sorted(group.args.items()) if isinstance(x, Concept)]


def coordinate(
    seq: Sequence[tuple[Concept, tuple[int, int]]], words: Sequence[str]
) -> list[tuple[Concept, tuple[int, int]]]:
    """Three or more references said together are one group: "A and B and C" (a group, then
    "and" and a reference; also the objects of a merge) and "A, B and C" (a reference right
    before a group: the comma is lost in tokenizing). Spans index ``words``."""
    out: list[tuple[Concept, tuple[int, int]]] = []
    for c, span in seq:
        if out:
            prev, pspan = out[-1]
            gap = [w for w in words[pspan[1] : span[0]] if w not in FILLERS]
            group = _joined(prev, c, gap)
            if group is not None:
                out[-1] = (group, (pspan[0], span[1]))
                continue
        out.append((c, span))
    return out


def _joined(prev: Concept, c: Concept, gap: list[str]) -> Concept | None:
    """``prev`` and ``c`` as one group of references, or None when they are not one."""
    before, after = members(prev), members(c)
    if c.kind == "Objects" and prev.kind == "Object" and gap in ([], ["and"]):
        refs = [prev, *after]
    elif before and gap == ["and"] and (c.kind == "Object" or c.kind == "Objects"):
        refs = [*before, *(after or [c])]
    else:
        return None
    group = Concept("Objects", {chr(ord("a") + k): r for k, r in enumerate(refs)})
    return Concept(prev.kind, {**prev.args, "objects": group}) if prev.isa("Action") else group
