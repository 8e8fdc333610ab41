"""Typed concepts with inheritance, as in Jindigo's semantic model.

A concept has a type from a small ontology (``Red`` ⊂ ``Color`` ⊂ ``Concept``) and typed
arguments that point to other concepts (``Object(color: Yellow)``) or hold a value (a
``Number`` holds its integer). The interpreter builds them from phrases of the domain grammar,
the contextualizer turns them into dialog acts, the vocalizer builds them from acts.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from bus.errors import InputError

#: the ordinal places (concept type → name): the k-th segment from the left or the right,
#: k = 2…4 (the first is the leftmost / rightmost; a group of eight has a name for each)
ORDINAL_PLACES: Mapping[str, str] = MappingProxyType(
    {
        f"{o.title()}{side.title()}": f"{o} from the {side}"
        for side in ("left", "right")
        for o in ("second", "third", "fourth")
    }
)

# type -> parent type. The root is "Concept".
ONTOLOGY: Mapping[str, str | None] = MappingProxyType(
    {
        "Concept": None,
        # colours
        "Color": "Concept",
        **{
            c: "Color"
            for c in (
                "Red",
                "Orange",
                "Yellow",
                "Green",
                "Blue",
                "Purple",
                "Pink",
                "Brown",
                "White",
                "Black",
                "Gray",
            )
        },
        # places and sizes
        "Place": "Concept",
        **{p: "Place" for p in ("Leftmost", "Rightmost", "Front", "Back", "Middle", "OnTop")},
        # "the first one", "the last one": the order the robot named the candidates in
        **{p: "Place" for p in ("First", "Second", "Third", "Fourth", "Last")},
        # "the second blue one from the left": the place in the order of its colour's segments
        **{p: "Place" for p in ORDINAL_PLACES},
        "Size": "Concept",
        "Biggest": "Size",
        "Smallest": "Size",
        # referring
        "Object": "Concept",
        "Anaphora": "Object",
        # "the other one": the segment besides the one asked about
        "Other": "Object",
        "Objects": "Concept",
        # a segment told by where it is from another one ("the one next to the red")
        "Located": "Concept",
        # spatial relations
        "Relation": "Concept",
        "TopOf": "Relation",
        "NextTo": "Relation",
        "InFrontOf": "Relation",
        # numbers and counts
        "Number": "Concept",
        "Count": "Concept",
        # a count told from the robot's ("one more", "you missed one", "one too many")
        "More": "Concept",
        "Fewer": "Concept",
        # feedback
        "Feedback": "Concept",
        "Yes": "Feedback",
        "No": "Feedback",
        # actions the person asks for
        "Action": "Concept",
        "Split": "Action",
        "Merge": "Action",
        "Explore": "Action",
        "Separate": "Action",
        "Correct": "Action",
        # discourse
        "Editing": "Concept",
        "Not": "Concept",
        # robot acts (generation, also understood when the person echoes them)
        "RobotAct": "Concept",
        "CheckScene": "RobotAct",
        "CheckEmpty": "RobotAct",
        "AskSplit": "RobotAct",
        "AskRelation": "RobotAct",
        "AskWhich": "RobotAct",
        "AskMerge": "RobotAct",
        "Hold": "RobotAct",
        "Thanks": "RobotAct",
        "Describe": "RobotAct",
        "Acknowledge": "RobotAct",
        "NotUnderstood": "RobotAct",
        "NotSeen": "RobotAct",
        "AskMean": "RobotAct",
        "AskWhichOf": "RobotAct",
        "GiveUp": "RobotAct",
    }
)

# The colour names of acts: those of the scene analysis (perception says "grey").
COLOR_NAMES: Mapping[str, str] = MappingProxyType(
    {t: ("grey" if t == "Gray" else t.lower()) for t, p in ONTOLOGY.items() if p == "Color"}
)
PLACE_NAMES: Mapping[str, str] = MappingProxyType(
    {
        "Leftmost": "leftmost",
        "Rightmost": "rightmost",
        "Front": "front",
        "Back": "back",
        "Middle": "middle",
        "OnTop": "on top",
        "First": "first",
        "Second": "second",
        "Third": "third",
        "Fourth": "fourth",
        "Last": "last",
        **ORDINAL_PLACES,
    }
)
SIZE_NAMES: Mapping[str, str] = MappingProxyType({"Biggest": "biggest", "Smallest": "smallest"})


def isa(kind: str, ancestor: str) -> bool:
    """Whether concept type ``kind`` is ``ancestor`` or inherits from it."""
    cur: str | None = kind
    while cur is not None:
        if cur == ancestor:
            return True
        if cur not in ONTOLOGY:
            raise InputError(f"unknown concept type {cur!r}")
        cur = ONTOLOGY[cur]
    return False


def root_category(kind: str) -> str:
    """The child of ``Concept`` that ``kind`` descends from (``Red`` → ``Color``)."""
    cur = kind
    while ONTOLOGY.get(cur) not in (None, "Concept"):
        parent = ONTOLOGY[cur]
        assert parent is not None
        cur = parent
    return cur


ArgValue = "Concept | int"


@dataclass(frozen=True)
class Concept:
    """One typed concept.

    Attributes:
        kind: its type, a key of :data:`ONTOLOGY`.
        args: named arguments: other concepts, or an ``int`` for a ``Number``'s ``value``.
    """

    kind: str
    args: Mapping[str, Concept | int] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        if self.kind not in ONTOLOGY:
            raise InputError(f"unknown concept type {self.kind!r}")
        object.__setattr__(self, "args", MappingProxyType(dict(self.args)))

    def isa(self, ancestor: str) -> bool:
        """Whether this concept's type is ``ancestor`` or inherits from it."""
        return isa(self.kind, ancestor)

    def arg(self, name: str) -> Concept | None:
        """The concept argument ``name``, or None."""
        v = self.args.get(name)
        return v if isinstance(v, Concept) else None

    def value(self) -> int | None:
        """The integer a ``Number`` holds."""
        v = self.args.get("value")
        return v if isinstance(v, int) else None

    def __hash__(self) -> int:
        return hash((self.kind, tuple(sorted((k, v) for k, v in self.args.items()))))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Concept):
            return NotImplemented
        return self.kind == other.kind and dict(self.args) == dict(other.args)

    def __str__(self) -> str:
        if not self.args:
            return self.kind
        inner = " ".join(f"{k}:{v}" for k, v in self.args.items())
        return f"{self.kind}({inner})"


def number(n: int) -> Concept:
    """A ``Number`` concept holding ``n``."""
    return Concept("Number", {"value": int(n)})
