"""Dialog acts: what the scene analysis and the dialog system say to each other.

These are the acts of Fig. 4 of the dialog paper (Scene, CheckScene, AssertScene,
RequestResegment, AssertResegment, RequestHold, ConfirmScene, Pos/NegFeedback) plus merging
(RequestMerge / AssertMerge), adding a missed object, and the person handing the question back
to the robot (Explore: "find out yourself"). They are plain dataclasses so the pure scene
analysis and the dialog modules can use them without touching zenoh.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from bus.codec import message


class ActKind(str, Enum):
    """The kinds of dialog act."""

    SCENE = "Scene"
    CHECK_SCENE = "CheckScene"
    ASSERT_SCENE = "AssertScene"
    REQUEST_RESEGMENT = "RequestResegment"
    ASSERT_RESEGMENT = "AssertResegment"
    REQUEST_MERGE = "RequestMerge"
    ASSERT_MERGE = "AssertMerge"
    REQUEST_HOLD = "RequestHold"
    CONFIRM_SCENE = "ConfirmScene"
    POS_FEEDBACK = "PosFeedback"
    NEG_FEEDBACK = "NegFeedback"
    EXPLORE = "Explore"
    NO_ANSWER = "NoAnswer"


class Relation(str, Enum):
    """Spatial relation between the two objects in one segment."""

    TOP_OF = "TopOf"
    NEXT_TO = "NextTo"
    IN_FRONT_OF = "InFrontOf"


@message(version=1)
@dataclass
class ObjectRef:
    """A reference to a segment, by id or by description.

    Attributes:
        id: the segment id when known (scene analysis side).
        color: a colour name of the vocabulary (red, orange, …).
        place: leftmost, rightmost, front, back, middle, on top.
        size: biggest, smallest.
        ref: "anaphora" when the object is referred to as "it" / "the segment".
        among: the place and size words (leftmost / rightmost, front / back, biggest /
            smallest) the segment has among the segments of its own colour, None when its
            colour is its own: "the white one
            on the left" is the left one of the white ones, not the leftmost of all. Not
            part of the name (equality ignores it).
    """

    id: int | None = None
    color: str | None = None
    place: str | None = None
    size: str | None = None
    ref: str | None = None
    among: list[str] | None = field(default=None, compare=False)

    def is_empty(self) -> bool:
        """Whether the reference says nothing."""
        return all(v is None for v in (self.id, self.color, self.place, self.size, self.ref))


@message(version=1)
@dataclass
class DialogAct:
    """One dialog act.

    Attributes:
        kind: what the act is.
        object: the segment it is about (resegment, feedback).
        objects: several segments (Scene, merge).
        nobjects: a count (Scene, CheckScene, AssertScene, resegment into n).
        relation: spatial relation (resegment).
        speaker: "robot" or "user".
        text: the words, when the act was spoken or typed.
    """

    kind: ActKind
    object: ObjectRef | None = None
    objects: list[ObjectRef] = field(default_factory=list)
    nobjects: int | None = None
    relation: Relation | None = None
    speaker: str = "robot"
    text: str = ""

    def args(self) -> dict[str, Any]:
        """The act's arguments as a JSON-friendly dict (for logs)."""
        out: dict[str, Any] = {}
        if self.object is not None:
            out["object"] = {k: v for k, v in vars(self.object).items() if v is not None}
        if self.objects:
            out["objects"] = [
                {k: v for k, v in vars(o).items() if v is not None} for o in self.objects
            ]
        if self.nobjects is not None:
            out["nobjects"] = self.nobjects
        if self.relation is not None:
            out["relation"] = self.relation.value
        return out
