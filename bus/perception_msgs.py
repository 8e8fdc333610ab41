"""Messages of the perception service: ``perception/segment``, ``rank``, ``resegment``,
``analyse`` and ``push_track``.

The service keeps the clouds it segmented (a segmentation can only be re-segmented where its
points are); requests name the scene by the ``scene_id`` the segment reply gave (empty = the
latest scene). Label images are on the input frame's grid, ``uint16``: 0 = not an object,
1…n = segments.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from bus.acts import DialogAct, Relation
from bus.codec import message
from bus.messages import RgbdFrame, check_array


@message(version=1)
@dataclass
class SegmentInfo:
    """What is known about one segment.

    Attributes:
        id: label in the label image (1…n).
        color: dominant colour name (red, orange, yellow, green, blue, purple, pink, brown,
            white, grey, black).
        centroid_world: (3,) float64 mean position, metres, world frame.
        box_center: (3,) float64 centre of the upright oriented box, world frame.
        box_R: (3, 3) float64 box axes as columns (column 2 = table normal).
        box_extent: (3,) float64 side lengths along those axes, metres.
        volume_m3: box volume, cubic metres.
        place: place words (leftmost, rightmost, front, back, middle, on top).
        n_points: cloud points in the segment.
        uncertainty: probability that the segment is wrong (ranker), −1 when not ranked.
    """

    id: int
    color: str
    centroid_world: np.ndarray
    box_center: np.ndarray
    box_R: np.ndarray
    box_extent: np.ndarray
    volume_m3: float
    place: list[str] = field(default_factory=list)
    n_points: int = 0
    uncertainty: float = -1.0

    def __post_init__(self) -> None:
        check_array("centroid_world", self.centroid_world, (3,), np.float64)
        check_array("box_center", self.box_center, (3,), np.float64)
        check_array("box_R", self.box_R, (3, 3), np.float64)
        check_array("box_extent", self.box_extent, (3,), np.float64)
        if self.id < 1:
            raise ValueError(f"segment id must be ≥ 1, got {self.id}")


@message(version=4)
@dataclass
class SegmentationMsg:
    """A segmentation of one frame.

    Attributes:
        scene_id: the service's name for this scene (use it in later requests).
        labels: (H, W) uint16 label image on the input grid, 0 = not an object.
        segments: one entry per segment, in id order.
        view_dir_world: (3,) float64 unit viewing direction, world frame.
        plane: (4,) float64 table plane ``a x + b y + c z + d = 0`` (unit normal up).
        frame_id: the frame it came from.
        followed_sessions: the push tracking sessions of the request's ``follow_sessions``
            whose objects were found in the frame (each is a segment of its own).
        followed_masks: (K, H, W) uint8 their pixels in the frame, same order (None: none).
        joined_sessions: the known or followed objects' sessions whose segment took another
            segment by what moved with the object under one push direction only (a
            hypothesis: a neighbour pushed along moves so too; not to be trusted yet), and
            those of known objects merged as one under one push direction only.
        merged_sessions: the known or followed objects' sessions merged into one object
            (two verified objects that moved as one), each to the first session of its
            object; their segment is one segment.
        extended_sessions: the known objects' sessions whose segment took a segment newly
            seen of the object (what a push uncovered of it).
    """

    scene_id: str
    labels: np.ndarray
    segments: list[SegmentInfo] = field(default_factory=list)
    view_dir_world: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    plane: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0, 0.0]))
    frame_id: str = ""
    followed_sessions: list[str] = field(default_factory=list)
    followed_masks: np.ndarray | None = None
    joined_sessions: list[str] = field(default_factory=list)
    merged_sessions: dict[str, str] = field(default_factory=dict)
    extended_sessions: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        check_array("labels", self.labels, (None, None), np.uint16)
        n = len(self.followed_sessions)
        if self.followed_masks is not None or n:
            h, w = self.labels.shape
            if self.followed_masks is None:
                raise ValueError(f"{n} followed sessions without their masks")
            check_array("followed_masks", self.followed_masks, (n, h, w), np.uint8)
        check_array("view_dir_world", self.view_dir_world, (3,), np.float64)
        check_array("plane", self.plane, (4,), np.float64)
        ids = [s.id for s in self.segments]
        if ids != list(range(1, len(ids) + 1)):
            raise ValueError(f"segment ids must be 1…n in order, got {ids}")

    @property
    def n_segments(self) -> int:
        """Number of segments."""
        return len(self.segments)


#: The most push tracking sessions one segmentation request may ask to follow.
MAX_FOLLOW = 64


@message(version=3)
@dataclass
class SegmentRequest:
    """Segment a frame (``perception/segment`` → :class:`SegmentationMsg`).

    Attributes:
        frame: the frame.
        rank: rank the segments in the reply.
        known_masks: optional (K, H, W) uint8 masks (nonzero = the object) of objects already
            verified in this frame (by pushing): each becomes a segment of its own, in order.
        follow_sessions: push tracking sessions (``perception/push_track``) whose verified
            objects are no longer where they were (a later push moved or hid them): each is
            looked for in the frame as its session would after a push, and where found it is
            a segment of its own too (after the known masks).
        known_sessions: the push tracking session of each known mask, in order (empty: not
            given); what moved with a session's object under its last push joins it.
    """

    frame: RgbdFrame
    rank: bool = True
    known_masks: np.ndarray | None = None
    follow_sessions: list[str] = field(default_factory=list)
    known_sessions: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if len(self.follow_sessions) > MAX_FOLLOW:
            raise ValueError(
                f"follow_sessions: at most {MAX_FOLLOW} sessions, got {len(self.follow_sessions)}"
            )
        if self.known_masks is not None:
            h, w = self.frame.shape
            check_array("known_masks", self.known_masks, (None, h, w), np.uint8)
        n_known = 0 if self.known_masks is None else len(self.known_masks)
        if self.known_sessions and len(self.known_sessions) != n_known:
            raise ValueError(
                f"known_sessions: one per known mask ({n_known}), got {len(self.known_sessions)}"
            )


@message(version=1)
@dataclass
class RankRequest:
    """Rank the segments of a scene (``perception/rank`` → :class:`RankReply`)."""

    scene_id: str = ""


@message(version=2)
@dataclass
class RankReply:
    """Segments, the most doubtful first.

    Attributes:
        scene_id: the scene ranked.
        segment_ids: segment ids, most likely wrong first.
        p_wrong: probability each is wrong, same order.
        calibration_shown: the ranker's probabilities were shown calibrated: its model
            records an expected calibration error ≤ 0.05 on held-out real and on held-out
            twin scenes (``perception.ranker.Ranker.calibration_shown``). Only then may a
            low ``p_wrong`` alone make a segment confident; False for a model without such
            figures and for a ranking function that is not a model's.
    """

    scene_id: str
    segment_ids: list[int] = field(default_factory=list)
    p_wrong: list[float] = field(default_factory=list)
    calibration_shown: bool = False

    def __post_init__(self) -> None:
        if len(self.segment_ids) != len(self.p_wrong):
            raise ValueError(
                f"{len(self.segment_ids)} segment ids but {len(self.p_wrong)} probabilities"
            )


class ResegmentKind(str, Enum):
    """What a re-segmentation command does."""

    SPLIT = "split"
    MERGE = "merge"
    ADD = "add"


@message(version=1)
@dataclass
class ResegmentCommand:
    """Change a scene's segmentation (``perception/resegment`` → :class:`SegmentationMsg`).

    Attributes:
        kind: split ``segment_id`` into ``nobjects`` along ``relation``; merge ``segment_id``
            and ``other_id``; or add missed objects until there are ``nobjects``.
        scene_id: the scene (empty = latest).
        segment_id: the segment to split / the first to merge.
        other_id: the second segment to merge.
        nobjects: parts of the split, or the new total for ``add``.
        relation: how the parts stand (split), or None to let the service choose.
    """

    kind: ResegmentKind
    scene_id: str = ""
    segment_id: int = 0
    other_id: int = 0
    nobjects: int = 2
    relation: Relation | None = None


@message(version=1)
@dataclass
class AnalyseRequest:
    """One turn of the scene analysis (``perception/analyse`` → :class:`AnalyseReply`).

    Attributes:
        scene_id: the scene talked about (empty = latest).
        act: the user's act, or None to start the dialog about the scene.
    """

    scene_id: str = ""
    act: DialogAct | None = None


@message(version=1)
@dataclass
class AnalyseReply:
    """The robot's acts and the scene model after them.

    Attributes:
        acts: robot acts to say, in order (Scene, CheckScene, RequestResegment, …).
        segmentation: the current segmentation (with uncertainties).
        done: the person confirmed the scene.
    """

    acts: list[DialogAct]
    segmentation: SegmentationMsg
    done: bool = False


# ------------------------------------------------------------------- push tracking


class PushTrackPhase(str, Enum):
    """What a ``perception/push_track`` request does to a tracking session."""

    BEGIN = "begin"
    AFTER = "after"
    END = "end"


@message(version=3)
@dataclass
class PushTrackRequest:
    """One step of a push tracking session (``perception/push_track`` → :class:`PushTrackReply`).

    A session follows one pushed object across its pushes: ``begin`` takes the frame before
    the first push and the mask of the segment to push (a new session; its id comes back),
    ``after`` the frame after each push, ``end`` closes it and keeps its learned descriptor
    for recognition.

    Attributes:
        phase: begin, after or end.
        session_id: the session (``after``, ``end``; empty for ``begin``).
        frame: ``begin``: the frame before the first push; ``after``: the frame after the push.
        target_mask: ``begin``: optional (H, W) uint8 of ``frame``, 1 = the segment to push:
            the hypothesis standing for it is the object (otherwise the one the first push
            verifies with most points).
        push_vector_world: ``after``: optional (3,) float64 the push's intended displacement
            of the object, metres, world frame (``PushOutcome.push_vector_world``): where the
            object is also looked for.
        pushed: ``after``: the hand made the push (refused or stopped on its way: False; such
            a push teaches the descriptor nothing).
        end: ``after``: end the session after this push (as an ``end`` request would).
    """

    phase: PushTrackPhase
    session_id: str = ""
    frame: RgbdFrame | None = None
    target_mask: np.ndarray | None = None
    push_vector_world: np.ndarray | None = None
    pushed: bool = True
    end: bool = False

    def __post_init__(self) -> None:
        if self.target_mask is not None:
            check_array("target_mask", self.target_mask, (None, None), np.uint8)
        if self.push_vector_world is not None:
            check_array("push_vector_world", self.push_vector_world, (3,), np.float64)


@message(version=1)
@dataclass
class LearnedObjectInfo:
    """A descriptor the perception service learned of a pushed object and keeps.

    Attributes:
        object_id: its name in the service (the session's id).
        n_points: learned RGB-D points.
        window_px: (height, width) of its image region when learned, pixels.
        pushes: pushes the session analysed before it ended.
    """

    object_id: str
    n_points: int
    window_px: tuple[int, int]
    pushes: int = 0


@message(version=2)
@dataclass
class PushTrackReply:
    """Where a push tracking session stands after a request.

    Attributes:
        session_id: the session.
        phase: the request's phase.
        message: a readable summary.
        mask: (H, W) uint8 on the grid of the session's frames, 1 = the object's pixels in
            the latest one: ``begin``: the hypothesis standing for the target; ``after`` and
            ``end``: the followed object in the frame after the last push (all 0: lost, or
            no hypothesis stood for the target).
        points_world: (N, 3) float64 the object's points, world frame: what to push next.
        changed: ``after``: whether anything changed at all.
        moved: ``after``: the push moved the object and its motion was accepted.
        verified: a push of the session accepted the object's motion and it is followed.
        motion_m: ``after``: mean displacement of the object under that motion, metres.
        n_verified: the object's points verified by at least one push.
        pushes: pushes analysed in the session.
        n_hypotheses: ``begin``: hypotheses found; ``after``: hypotheses analysed.
        n_objects: ``after``: distinct moving objects found.
        accepted: ``after``: hypotheses whose motion was accepted.
        learned: the session holds a learned descriptor.
        ended: the session ended (``end``, or ``after`` with ``end``).
        descriptor: when it ended with a learned descriptor: the descriptor the service keeps.
        seconds: time the request took.
    """

    session_id: str
    phase: PushTrackPhase
    message: str
    mask: np.ndarray
    points_world: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    changed: bool = False
    moved: bool = False
    verified: bool = False
    motion_m: float = 0.0
    n_verified: int = 0
    pushes: int = 0
    n_hypotheses: int = 0
    n_objects: int = 0
    accepted: int = 0
    learned: bool = False
    ended: bool = False
    descriptor: LearnedObjectInfo | None = None
    seconds: float = 0.0

    def __post_init__(self) -> None:
        check_array("mask", self.mask, (None, None), np.uint8)
        check_array("points_world", self.points_world, (None, 3), np.float64)
