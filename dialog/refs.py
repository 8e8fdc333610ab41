"""Conversions between object concepts and the :class:`bus.acts.ObjectRef` of dialog acts."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from bus.acts import ObjectRef, Relation
from dialog.concepts import COLOR_NAMES, PLACE_NAMES, SIZE_NAMES, Concept

ANAPHORA = "anaphora"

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
    """Whether every attribute ``ref`` names matches the segment's."""
    for mine, theirs, norm in (
        (ref.color, segment.color, norm_color),
        (ref.place, segment.place, norm_place),
        (ref.size, segment.size, norm_size),
    ):
        if mine is not None and norm(mine) != norm(theirs):
            return False
    return not (ref.id is not None and segment.id is not None and ref.id != segment.id)


def same_description(a: ObjectRef | None, b: ObjectRef | None) -> bool:
    """Whether two refs say the same (ids ignored)."""
    if a is None or b is None:
        return a is b
    return (a.color, a.place, a.size, a.ref) == (b.color, b.place, b.size, b.ref)


#: Least distance (metres) between two segments of one colour for a place word to tell them
#: apart; the scene's own place words use the same gap.
GROUP_PLACE_GAP_M = 0.03
#: Least volume ratio for "the biggest" / "the smallest" to tell segments of one colour apart.
GROUP_SIZE_RATIO = 1.5


def distinguishing_refs(
    segments: list[tuple[int, str | None, list[str], tuple[float, float], float]],
) -> list[ObjectRef]:
    """How to name each segment so that segments that share a colour are told apart.

    Args:
        segments: per segment (id, colour, place words in the scene, (x, y) position on the
            table in metres — x to the right, y away from the camera — and volume in m³).

    Returns:
        One reference per segment, in order: id, colour and a place word. A colour no other
        segment has keeps its first scene place word. Among segments of one colour, a scene
        place word only one of them has tells it; else the place within the group (leftmost /
        rightmost, then front / back, then the middle one of three) when the gap is at least
        :data:`GROUP_PLACE_GAP_M`; else the size, when the volumes differ by
        :data:`GROUP_SIZE_RATIO`. A segment nothing tells apart keeps its first place word.
    """
    refs = [
        ObjectRef(id=sid, color=color, place=places[0] if places else None)
        for sid, color, places, _, _ in segments
    ]
    groups: dict[str | None, list[int]] = {}
    for k, (_, color, _, _, _) in enumerate(segments):
        groups.setdefault(norm_color(color), []).append(k)
    for color, ks in groups.items():
        if color is None or len(ks) < 2:
            continue
        words: dict[int, str] = {}
        for k in ks:  # a scene place word only this one of its colour has
            others = {w for j in ks if j != k for w in segments[j][2]}
            own = [w for w in segments[k][2] if w not in others]
            if own:
                words[k] = own[0]
        for axis, low, high in ((0, "leftmost", "rightmost"), (1, "front", "back")):
            order = sorted(ks, key=lambda j: segments[j][3][axis])
            v = [segments[j][3][axis] for j in order]
            used = set(words.values())
            if v[1] - v[0] >= GROUP_PLACE_GAP_M and order[0] not in words and low not in used:
                words[order[0]] = low
            used = set(words.values())
            if v[-1] - v[-2] >= GROUP_PLACE_GAP_M and order[-1] not in words and high not in used:
                words[order[-1]] = high
        left = [k for k in ks if k not in words]
        if len(ks) == 3 and len(left) == 1 and "middle" not in words.values():
            words[left[0]] = "middle"
        for k, w in words.items():
            refs[k].place = w
        left = [k for k in ks if k not in words]
        if len(left) >= 2:
            vols = sorted(left, key=lambda j: segments[j][4])
            small, big = vols[0], vols[-1]
            if segments[vols[1]][4] >= GROUP_SIZE_RATIO * segments[small][4]:
                refs[small].size = "smallest"
            if segments[big][4] >= GROUP_SIZE_RATIO * segments[vols[-2]][4]:
                refs[big].size = "biggest"
    return refs


class PlacedSegment(Protocol):
    """What :func:`refs_on_table` reads of a segment (perception's and the bus's both have it)."""

    @property
    def id(self) -> int: ...
    @property
    def color(self) -> str: ...
    @property
    def place(self) -> Sequence[str]: ...
    @property
    def centroid_world(self) -> np.ndarray: ...
    @property
    def volume_m3(self) -> float: ...


def refs_on_table(
    segments: Sequence[PlacedSegment], right: np.ndarray, away: np.ndarray
) -> list[ObjectRef]:
    """:func:`distinguishing_refs` of ``segments``, placed on the table by their centroids
    along ``right`` and ``away`` ((3,) world unit vectors: to the right, away from the
    camera)."""
    return distinguishing_refs(
        [
            (
                s.id,
                s.color,
                list(s.place),
                (float(s.centroid_world @ right), float(s.centroid_world @ away)),
                float(s.volume_m3),
            )
            for s in segments
        ]
    )
