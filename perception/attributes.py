"""Attributes of segments for the dialog: colour name, centroid, oriented box, place.

- Colour: every point is named from its HSV value (black when dark, white/grey when
  unsaturated, else by hue; dark orange/red is brown, light unsaturated red is pink). A
  segment whose clearly chromatic points (saturation at least ``CHROMATIC_MIN_SAT``) are at
  least ``CHROMATIC_SHARE`` of all is named by its most frequent chromatic name, so the white
  and grey parts of a label or a shadow do not wash a coloured box out to "grey"; otherwise
  by its most frequent achromatic name (white, grey, black).
- Box: oriented bounding box standing upright on the table — its third axis is the table
  normal and the two horizontal axes are the principal axes of the points' footprint.
- Place, seen from the camera in the table frame (x right, y away, z up): leftmost /
  rightmost for the extreme table-x centroids, front / back for the nearest / farthest
  (only when the extreme one stands at least ``PLACE_GAP_M`` beyond the next one),
  middle for the segment nearest the centre of the others (three or more segments), on top
  for a segment whose bottom is clearly above the table and whose footprint overlaps a
  segment lower than it.
- Names: how the robot refers to each segment (:func:`scene_refs`): its colour, and among
  segments of one colour the place or size word that tells it apart from the others.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import cv2
import numpy as np

from bus.acts import ObjectRef
from perception.rows import column_max, column_min
from perception.types import SceneCloud, Segmentation, SegmentAttributes

#: an extreme segment must stand this far beyond the next one to be "leftmost" etc., metres
PLACE_GAP_M = 0.03

#: least share of chromatic points for a segment to be named by a colour rather than white,
#: grey or black; under half because labels, highlights and shadows are achromatic
CHROMATIC_SHARE = 0.4
#: least HSV saturation (0…1) of a clearly chromatic point; above the grey bound because a
#: camera's colour cast makes white surfaces faintly blue or yellow
CHROMATIC_MIN_SAT = 0.25
#: the names that are no colour a person would pick an object out by when it has one
ACHROMATIC: frozenset[str] = frozenset({"white", "grey", "black"})

#: hue upper bounds (degrees, exclusive) of the saturated colour names
_HUES: tuple[tuple[float, str], ...] = (
    (15.0, "red"),
    (40.0, "orange"),
    (70.0, "yellow"),
    (165.0, "green"),
    (255.0, "blue"),
    (290.0, "purple"),
    (340.0, "pink"),
    (361.0, "red"),
)


def color_names(colors: np.ndarray) -> np.ndarray:
    """Name every colour.

    Args:
        colors: (N, 3) float RGB in 0…1.

    Returns:
        (N,) object array of names from :data:`perception.types.COLOR_NAMES`.
    """
    if len(colors) == 0:
        return np.zeros(0, dtype=object)
    c = np.clip(colors, 0, 1).astype(np.float32).reshape(-1, 1, 3)
    hsv = cv2.cvtColor(c, cv2.COLOR_RGB2HSV).reshape(-1, 3)
    h, s, v = hsv[:, 0], hsv[:, 1], hsv[:, 2]  # h in degrees, s and v in 0…1
    names = np.empty(len(c), dtype=object)
    bounds = np.array([b for b, _ in _HUES])
    hue_names = np.array([n for _, n in _HUES], dtype=object)
    names[:] = hue_names[np.searchsorted(bounds, h, side="right").clip(0, len(bounds) - 1)]
    brownish = ((names == "orange") | (names == "red") | (names == "yellow")) & (v < 0.55)
    brownish &= s > 0.25
    names[brownish & (names != "red")] = "brown"
    names[(names == "red") & brownish & (v < 0.35)] = "brown"
    names[(names == "red") & (s < 0.45) & (v > 0.6)] = "pink"
    grey = s < 0.18
    names[grey] = "grey"
    names[grey & (v > 0.72)] = "white"
    names[v < 0.18] = "black"
    return names


def dominant_color(colors: np.ndarray) -> str:
    """The colour name a person would give (N, 3) RGB 0…1 colours ("grey" when empty).

    The most frequent chromatic name when at least :data:`CHROMATIC_SHARE` of the points are
    chromatic with saturation at least :data:`CHROMATIC_MIN_SAT`, else the most frequent
    achromatic name (the most frequent chromatic one when no point is achromatic).
    """
    names = color_names(colors).astype(str)
    if len(names) == 0:
        return "grey"
    chromatic = ~np.isin(names, sorted(ACHROMATIC))
    clear = chromatic & (_saturation(colors) >= CHROMATIC_MIN_SAT)
    pool = names[chromatic] if clear.sum() >= CHROMATIC_SHARE * len(names) else names[~chromatic]
    if len(pool) == 0:  # every point chromatic, too few clearly so: still its hue's name
        pool = names
    vals, counts = np.unique(pool, return_counts=True)
    return str(vals[int(np.argmax(counts))])


def _saturation(colors: np.ndarray) -> np.ndarray:
    """(N,) HSV saturation 0…1 of (N, 3) RGB 0…1 colours."""
    c = np.clip(colors, 0, 1).astype(np.float32).reshape(-1, 1, 3)
    return np.asarray(cv2.cvtColor(c, cv2.COLOR_RGB2HSV).reshape(-1, 3)[:, 1])


def upright_box(
    points_world: np.ndarray, table_R: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Oriented bounding box standing on the table.

    Args:
        points_world: (M, 3) float64 positions, metres, world frame.
        table_R: (3, 3) rows = table axes in world (:meth:`SceneCloud.table_axes`).

    Returns:
        ``(center (3,), R (3, 3) columns = box axes in world with column 2 = up,
        extent (3,) full side lengths)``, metres.
    """
    up = table_R[2]
    if len(points_world) == 0:
        return np.zeros(3), table_R.T.copy(), np.zeros(3)
    p = points_world @ table_R.T  # table frame
    xy = p[:, :2] - p[:, :2].mean(axis=0)
    if len(p) >= 3:
        cov = np.cov(xy.T)
        w, v = np.linalg.eigh(cov)
        a = v[:, int(np.argmax(w))]
    else:
        a = np.array([1.0, 0.0])
    if a[0] < 0 or (a[0] == 0 and a[1] < 0):
        a = -a
    b = np.array([-a[1], a[0]])
    axes_t = np.array([[a[0], a[1], 0.0], [b[0], b[1], 0.0], [0.0, 0.0, 1.0]])  # rows
    q = p @ axes_t.T
    lo, hi = column_min(q), column_max(q)
    center_t = axes_t.T @ ((lo + hi) / 2)
    R = table_R.T @ axes_t.T  # columns: box axes in world
    R[:, 2] = up
    return table_R.T @ center_t, R, hi - lo


def compute_attributes(cloud: SceneCloud, labels: np.ndarray) -> list[SegmentAttributes]:
    """Attributes of segments 1…max(labels).

    Args:
        cloud: the segmented cloud.
        labels: (N,) int labels, 0 = background, 1…n contiguous.

    Returns:
        One :class:`SegmentAttributes` per segment, in id order.
    """
    n = int(labels.max()) if len(labels) else 0
    R = cloud.table_axes()
    out: list[SegmentAttributes] = []
    for sid in range(1, n + 1):
        sel = labels == sid
        pts = cloud.points_world[sel]
        center, box_R, extent = upright_box(pts, R)
        out.append(
            SegmentAttributes(
                id=sid,
                color=dominant_color(cloud.colors[sel]),
                centroid_world=pts.mean(axis=0) if len(pts) else np.zeros(3),
                box_center=center,
                box_R=box_R,
                box_extent=extent,
                volume_m3=float(np.prod(extent)),
                place=[],
                n_points=int(np.count_nonzero(sel)),
            )
        )
    assign_places(cloud, labels, out)
    return out


def assign_places(cloud: SceneCloud, labels: np.ndarray, segments: list[SegmentAttributes]) -> None:
    """Fill ``place`` of every segment in place (see the module docstring)."""
    if not segments:
        return
    R = cloud.table_axes()
    height = cloud.height_above_plane()
    c = np.array([s.centroid_world @ R.T for s in segments])  # table frame
    for s in segments:
        s.place = []
    if len(segments) >= 2:
        for axis, low, high in ((0, "leftmost", "rightmost"), (1, "front", "back")):
            order = np.argsort(c[:, axis], kind="stable")
            v = c[order, axis]
            if v[1] - v[0] >= PLACE_GAP_M:
                segments[int(order[0])].place.append(low)
            if v[-1] - v[-2] >= PLACE_GAP_M:
                segments[int(order[-1])].place.append(high)
    if len(segments) >= 3:
        mid = c[:, :2].mean(axis=0)
        order = np.argsort(np.linalg.norm(c[:, :2] - mid, axis=1))
        for k in order:
            if not {"leftmost", "rightmost"} & set(segments[int(k)].place):
                segments[int(k)].place.append("middle")
                break
    # on top: bottom clearly above the table and footprint over a lower segment; each
    # segment's heights and footprint box computed once (the pairs only compare them)
    uv = cloud.points_world @ R[:2].T
    stats: dict[int, tuple[float, float, np.ndarray, np.ndarray]] = {}
    for s in segments:
        sel = labels == s.id
        if np.any(sel):
            h = height[sel]
            stats[s.id] = (
                float(np.percentile(h, 5)),
                float(np.percentile(h, 95)),
                column_min(uv[sel]),
                column_max(uv[sel]),
            )
    for s in segments:
        if s.id not in stats:
            continue
        bottom, _, lo, hi = stats[s.id]
        if bottom < 0.03:
            continue
        for t in segments:
            if t.id == s.id or t.id not in stats:
                continue
            _, t_top, tlo, thi = stats[t.id]
            overlap = np.all(np.minimum(hi, thi) - np.maximum(lo, tlo) > 0.01)
            if overlap and t_top <= bottom + 0.02:
                s.place.append("on top")
                break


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
        :data:`GROUP_SIZE_RATIO`; else its order from the nearer end of the group
        (:func:`_ordinal_places`, "second from the left"). A segment nothing tells apart keeps
        its first place word.
        Each segment of a shared colour also carries its place words within the group
        (``among``), so a person's "the white one on the left" is understood.
    """
    refs = [
        ObjectRef(id=sid, color=color, place=places[0] if places else None)
        for sid, color, places, _, _ in segments
    ]
    groups: dict[str | None, list[int]] = {}
    for k, (_, color, _, _, _) in enumerate(segments):
        groups.setdefault(color.lower() if color else None, []).append(k)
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
            if v[1] - v[0] >= GROUP_PLACE_GAP_M:
                refs[order[0]].among = [*(refs[order[0]].among or []), low]
            if v[-1] - v[-2] >= GROUP_PLACE_GAP_M:
                refs[order[-1]].among = [*(refs[order[-1]].among or []), high]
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
        _group_sizes(segments, ks, refs)
        _ordinal_places(segments, ks, refs, set(words))
    return refs


def _group_sizes(
    segments: list[tuple[int, str | None, list[str], tuple[float, float], float]],
    ks: list[int],
    refs: list[ObjectRef],
) -> None:
    """Add "biggest" / "smallest" to the ``among`` words of a colour group's segment whose
    volume is :data:`GROUP_SIZE_RATIO` × the next one's, even when a place word names it: a
    person's "the biggest blue one" is understood whatever the robot calls it — unless the
    robot names another of the group so (the biggest of those no place word tells apart)."""
    vols = sorted(ks, key=lambda j: segments[j][4])
    said = {refs[k].size for k in ks}
    if "smallest" not in said and segments[vols[1]][4] >= GROUP_SIZE_RATIO * segments[vols[0]][4]:
        refs[vols[0]].among = [*(refs[vols[0]].among or []), "smallest"]
    if "biggest" not in said and segments[vols[-1]][4] >= GROUP_SIZE_RATIO * segments[vols[-2]][4]:
        refs[vols[-1]].among = [*(refs[vols[-1]].among or []), "biggest"]


#: the ordinal words of :func:`_ordinal_places` (the first is the leftmost / rightmost)
ORDINALS = ("second", "third", "fourth")


def _ordinal_places(
    segments: list[tuple[int, str | None, list[str], tuple[float, float], float]],
    ks: list[int],
    refs: list[ObjectRef],
    named: set[int],
) -> None:
    """Name by its order from the left or the right ("second from the left", the nearer
    end) each segment of one colour group whose rank along table x is clear — at least
    :data:`GROUP_PLACE_GAP_M` from its neighbours in the group on both sides. The place of a
    segment no place or size word tells apart; every clear one's ``among`` words."""
    order = sorted(ks, key=lambda j: segments[j][3][0])
    v = [segments[j][3][0] for j in order]
    n = len(order)
    for i in range(1, n - 1):
        if v[i] - v[i - 1] < GROUP_PLACE_GAP_M or v[i + 1] - v[i] < GROUP_PLACE_GAP_M:
            continue
        rank, side = (i, "left") if i <= n - 1 - i else (n - 1 - i, "right")
        if rank > len(ORDINALS):
            continue
        word = f"{ORDINALS[rank - 1]} from the {side}"
        k = order[i]
        refs[k].among = [*(refs[k].among or []), word]
        if k not in named and refs[k].size is None:
            refs[k].place = word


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


def short_names(refs: Sequence[ObjectRef]) -> dict[int, str]:
    """Segment id → the words of its name for a picture's label, as the robot says it: the
    colour alone when no other segment has it ("red"), else with the place or size that tells
    it apart ("front yellow")."""
    colours = [r.color for r in refs]
    return {
        int(r.id): " ".join(
            w for w in ((r.size, r.place) if colours.count(r.color) > 1 else ()) + (r.color,) if w
        )
        for r in refs
        if r.id is not None
    }


def scene_refs(seg: Segmentation) -> list[ObjectRef]:
    """How the robot names each segment of ``seg`` (:func:`refs_on_table` on the table frame
    of its cloud): no two segments of one colour share a name when their place or size tells
    them apart."""
    R = seg.cloud.table_axes()
    return refs_on_table(seg.segments, R[0], R[1])
