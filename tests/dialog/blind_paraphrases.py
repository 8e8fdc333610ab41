"""Answers written blind to the grammar, with the act the person meant.

The writer saw only the six question contexts of the dialog paper's Fig. 4 (below), a
description of the dialog acts in words and of the scene, never the grammar, the rules or the
interpreter's other test sets. The scene: the robot has two segments, a green one (id 32, on
the left) and a yellow one (id 47, on the right, two boxes stacked); in the merge context a red
segment (id 1, left) and a blue segment (id 2, right) touch; in the "which" context there are
two green segments, one left and one right.

Each case is (context, utterance, meant act). A meant act is the kind and its arguments by
meaning: the objects by colour and place (the object asked about is ``None``: "it", "the
segment"), the count and the relation. :func:`split` fixes the development and held-out halves
by a seeded shuffle, independently of any result.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

#: The robot's question in each context, as the person heard it.
QUESTIONS: dict[str, str] = {
    "count2": "I think there are two objects.",
    "check": "Is this correct?",
    "split_green": "So, should I split the green segment?",
    "rel_top": "Are the objects on top of each other?",
    "merge": "Are the red segment and the blue segment one object?",
    "which": "Which one do you mean, the leftmost green segment or the rightmost green segment?",
}


@dataclass(frozen=True)
class Meant:
    """The act a person meant, by meaning.

    Attributes:
        kind: the act kind's value ("AssertResegment", …).
        objects: each object named, as (colour, place); ``None`` for either part means the
            answer did not say it (the object asked about keeps its own).
        nobjects: the count, when the act carries one.
        relation: the relation's value ("TopOf", …), when the act carries one.
    """

    kind: str
    objects: tuple[tuple[str | None, str | None], ...] = field(default=())
    nobjects: int | None = None
    relation: str | None = None


CONFIRM = Meant("ConfirmScene")
NEG = Meant("NegFeedback")
EXPLORE = Meant("Explore")


def scene(n: int) -> Meant:
    """The person says there are ``n`` objects."""
    return Meant("AssertScene", nobjects=n)


def reseg(
    color: str | None = None, place: str | None = None, n: int = 2, rel: str | None = None
) -> Meant:
    """The person says a segment (by default the one asked about) holds ``n`` objects."""
    return Meant("AssertResegment", ((color, place),), n, rel)


def merge(a: str = "red", b: str = "blue") -> Meant:
    """The person says the ``a`` and the ``b`` segments are one object."""
    return Meant("AssertMerge", ((a, None), (b, None)))


GREEN = reseg("green")
YELLOW = reseg("yellow")
TOP = reseg(None, rel="TopOf")
NEXT = reseg(None, rel="NextTo")
FRONT = reseg(None, rel="InFrontOf")
LEFT = reseg("green", "leftmost")
RIGHT = reseg("green", "rightmost")

CASES: list[tuple[str, str, Meant]] = [
    # ------------------------------------------------ "I think there are two objects."
    ("count2", "yes that's right", CONFIRM),
    ("count2", "correct, two", CONFIRM),
    ("count2", "yep, two objects", CONFIRM),
    ("count2", "that's correct", CONFIRM),
    ("count2", "exactly two, yes", CONFIRM),
    ("count2", "yes, only two", CONFIRM),
    ("count2", "there are just two", CONFIRM),
    ("count2", "right, there are exactly two objects", CONFIRM),
    ("count2", "yeah, only two objects on the table", CONFIRM),
    ("count2", "sure, just the two", CONFIRM),
    ("count2", "you're right", CONFIRM),
    ("count2", "no, there are three", scene(3)),
    ("count2", "actually there are three objects", scene(3)),
    ("count2", "nope, three", scene(3)),
    ("count2", "I count three", scene(3)),
    ("count2", "no there are four objects", scene(4)),
    ("count2", "wrong, it's three", scene(3)),
    ("count2", "not two, three", scene(3)),
    ("count2", "there are three of them", scene(3)),
    ("count2", "no, I see three objects", scene(3)),
    ("count2", "no, there's only one", scene(1)),
    ("count2", "just one object actually", scene(1)),
    ("count2", "no, only one", scene(1)),
    ("count2", "there is exactly one object", scene(1)),
    ("count2", "no, there are exactly three", scene(3)),
    ("count2", "no, there are three, one is on top of another", scene(3)),
    ("count2", "no, three, one of them is stacked on another", scene(3)),
    ("count2", "there are three objects, not two", scene(3)),
    ("count2", "hmm no, five", scene(5)),
    ("count2", "three actually", scene(3)),
    ("count2", "no", NEG),
    ("count2", "that's wrong", NEG),
    ("count2", "no, that's not right", NEG),
    ("count2", "nope", NEG),
    ("count2", "I don't know, you tell me", EXPLORE),
    ("count2", "no idea, figure it out yourself", EXPLORE),
    ("count2", "not sure, have a look yourself", EXPLORE),
    ("count2", "there are two, yes", CONFIRM),
    ("count2", "yes there are two objects", CONFIRM),
    ("count2", "uh yes", CONFIRM),
    ("count2", "no, one more", scene(3)),
    ("count2", "there are 3", scene(3)),
    ("count2", "no, 3 objects", scene(3)),
    ("count2", "two is right", CONFIRM),
    ("count2", "that's it, two", CONFIRM),
    ("count2", "there are six objects", scene(6)),
    ("count2", "no, there are two objects stacked on the right, so three", scene(3)),
    ("count2", "no it's three, not two", scene(3)),
    ("count2", "okay yes", CONFIRM),
    ("count2", "there should be three", scene(3)),
    ("count2", "yes, exactly", CONFIRM),
    ("count2", "only two, correct", CONFIRM),
    ("count2", "there's only two", CONFIRM),
    ("count2", "you only see two but there are three", scene(3)),
    # ------------------------------------------------ "Is this correct?"
    ("check", "yes", CONFIRM),
    ("check", "yes, that's correct", CONFIRM),
    ("check", "looks right", CONFIRM),
    ("check", "yep, looks good", CONFIRM),
    ("check", "that's right", CONFIRM),
    ("check", "correct", CONFIRM),
    ("check", "perfect", CONFIRM),
    ("check", "yes it is", CONFIRM),
    ("check", "yes, that's exactly right", CONFIRM),
    ("check", "yes, just like that", CONFIRM),
    ("check", "that's correct now", CONFIRM),
    ("check", "yeah, good", CONFIRM),
    ("check", "all good", CONFIRM),
    ("check", "sure", CONFIRM),
    ("check", "yes, well done", CONFIRM),
    ("check", "yes, three objects", CONFIRM),
    ("check", "right", CONFIRM),
    ("check", "it is correct", CONFIRM),
    ("check", "no", NEG),
    ("check", "no, it isn't", NEG),
    ("check", "not quite", NEG),
    ("check", "that's not correct", NEG),
    ("check", "no, wrong", NEG),
    ("check", "nope, that's wrong", NEG),
    ("check", "no, it's not correct", NEG),
    ("check", "not really", NEG),
    ("check", "no, there are four objects", scene(4)),
    ("check", "no, there are three objects", scene(3)),
    ("check", "no, there are only two", scene(2)),
    ("check", "not right, there are four", scene(4)),
    ("check", "no, you should see five objects", scene(5)),
    ("check", "no, there's just one object", scene(1)),
    ("check", "I think there are four", scene(4)),
    ("check", "there are exactly four objects", scene(4)),
    ("check", "no, split the yellow segment", YELLOW),
    ("check", "no, the red segment is two objects", reseg("red")),
    ("check", "the green one is actually two objects", GREEN),
    ("check", "no, the red and the blue segments are the same object", merge()),
    ("check", "I'm not sure", EXPLORE),
    ("check", "I don't know, check yourself", EXPLORE),
    ("check", "yes that is right", CONFIRM),
    ("check", "absolutely", CONFIRM),
    ("check", "yes, exactly", CONFIRM),
    ("check", "no, that is not right", NEG),
    ("check", "no, there are 4", scene(4)),
    ("check", "nah", NEG),
    ("check", "yes, it's fine", CONFIRM),
    ("check", "I'd say yes", CONFIRM),
    ("check", "no, the yellow one should be split", YELLOW),
    ("check", "no, the red and the blue are one object", merge()),
    ("check", "okay, that's correct", CONFIRM),
    ("check", "yes, only three objects", CONFIRM),
    # ------------------------------------------------ "So, should I split the green segment?"
    ("split_green", "yes", GREEN),
    ("split_green", "yes please", GREEN),
    ("split_green", "yes, split it", GREEN),
    ("split_green", "yes, split the green one", GREEN),
    ("split_green", "go ahead", GREEN),
    ("split_green", "yes, it's two objects", GREEN),
    ("split_green", "yeah, split it in two", GREEN),
    ("split_green", "yes, into three", reseg("green", n=3)),
    ("split_green", "yes, it is three objects", reseg("green", n=3)),
    ("split_green", "yes, one is on the other", reseg("green", rel="TopOf")),
    ("split_green", "yes, they are next to each other", reseg("green", rel="NextTo")),
    ("split_green", "yes, there's one sitting on top of another", reseg("green", rel="TopOf")),
    ("split_green", "no, the yellow one", YELLOW),
    ("split_green", "no, split the yellow segment", YELLOW),
    ("split_green", "not the green, the yellow", YELLOW),
    ("split_green", "the yellow one", YELLOW),
    ("split_green", "yellow", YELLOW),
    ("split_green", "no, I meant the yellow one", YELLOW),
    ("split_green", "no, only the yellow one", YELLOW),
    ("split_green", "just the yellow one", YELLOW),
    ("split_green", "no, the yellow one is two objects", YELLOW),
    ("split_green", "the yellow segment, not the green one", YELLOW),
    ("split_green", "no, the one on the right", reseg(None, "rightmost")),
    ("split_green", "no, the right one", reseg(None, "rightmost")),
    ("split_green", "no, the other one", YELLOW),
    ("split_green", "wrong one, the yellow", YELLOW),
    ("split_green", "no, it's the yellow one that's two objects", YELLOW),
    ("split_green", "no", NEG),
    ("split_green", "no, don't split it", NEG),
    ("split_green", "no, the green one is one object", NEG),
    ("split_green", "no, it's just one object", NEG),
    ("split_green", "no, it's only one thing", NEG),
    ("split_green", "don't", NEG),
    ("split_green", "no, leave it", NEG),
    ("split_green", "no, the green one is fine", NEG),
    ("split_green", "nope, it's a single object", NEG),
    ("split_green", "no, that one is correct", NEG),
    ("split_green", "I'm not sure, you decide", EXPLORE),
    ("split_green", "no idea, find out yourself", EXPLORE),
    ("split_green", "sure, split it", GREEN),
    ("split_green", "yes, it's two things", GREEN),
    ("split_green", "yes, the green segment is two objects", GREEN),
    ("split_green", "right, split it", GREEN),
    ("split_green", "no, the yellow", YELLOW),
    ("split_green", "not that one, the yellow one", YELLOW),
    ("split_green", "the yellow one, please", YELLOW),
    ("split_green", "no, you should split the yellow one", YELLOW),
    ("split_green", "no, the yellow one has two objects stacked", reseg("yellow", rel="TopOf")),
    ("split_green", "no, the yellow one, one box is on the other", reseg("yellow", rel="TopOf")),
    (
        "split_green",
        "the yellow one, it's two boxes stacked on each other",
        reseg("yellow", rel="TopOf"),
    ),
    ("split_green", "yes, into exactly two", GREEN),
    ("split_green", "yes, just in two", GREEN),
    ("split_green", "yes, there are 2 objects in it", GREEN),
    ("split_green", "no, it is one", NEG),
    # ------------------------------------------------ "Are the objects on top of each other?"
    ("rel_top", "yes", TOP),
    ("rel_top", "yes they are", TOP),
    ("rel_top", "yep, one is on the other", TOP),
    ("rel_top", "yes, one is on top of the other", TOP),
    ("rel_top", "yes, stacked", TOP),
    ("rel_top", "they're stacked", TOP),
    ("rel_top", "yes, one is sitting on the other", TOP),
    ("rel_top", "one is resting on the other", TOP),
    ("rel_top", "yes, one box is placed on top of the other", TOP),
    ("rel_top", "yes, one is stacked on the other", TOP),
    ("rel_top", "yeah, one sits on top of the other", TOP),
    ("rel_top", "correct, they are stacked on each other", TOP),
    ("rel_top", "yes, the smaller one is on top", TOP),
    ("rel_top", "one is on the other one", TOP),
    ("rel_top", "that's right, on top of each other", TOP),
    ("rel_top", "yes, one is lying on the other", TOP),
    ("rel_top", "no, next to each other", NEXT),
    ("rel_top", "no, they are side by side", NEXT),
    ("rel_top", "no, they're beside each other", NEXT),
    ("rel_top", "they are next to each other", NEXT),
    ("rel_top", "no, one is next to the other", NEXT),
    ("rel_top", "no, one is beside the other", NEXT),
    ("rel_top", "no, they're not stacked, they're side by side", NEXT),
    ("rel_top", "not on top, next to each other", NEXT),
    ("rel_top", "no, they are standing next to each other", NEXT),
    ("rel_top", "no, one is to the left of the other", NEXT),
    ("rel_top", "side by side", NEXT),
    ("rel_top", "no, they're only next to each other", NEXT),
    ("rel_top", "no, just next to each other", NEXT),
    ("rel_top", "no, one is in front of the other", FRONT),
    ("rel_top", "no, one is behind the other", FRONT),
    ("rel_top", "one is in front of the other", FRONT),
    ("rel_top", "no, they are one in front of the other", FRONT),
    ("rel_top", "in front of each other", FRONT),
    ("rel_top", "no, one stands behind the other one", FRONT),
    ("rel_top", "no, not on top, one is in front", FRONT),
    ("rel_top", "no", NEG),
    ("rel_top", "no they aren't", NEG),
    ("rel_top", "not on top of each other", NEG),
    ("rel_top", "nope", NEG),
    ("rel_top", "I don't know", EXPLORE),
    ("rel_top", "can't tell, find out yourself", EXPLORE),
    ("rel_top", "yes, one is on top", TOP),
    ("rel_top", "yes, stacked on top of each other", TOP),
    ("rel_top", "yes, one of them is on the other", TOP),
    ("rel_top", "the one on the left is on top of the other", TOP),
    ("rel_top", "they are piled on each other", TOP),
    ("rel_top", "no, they're next to one another", NEXT),
    ("rel_top", "no, beside one another", NEXT),
    ("rel_top", "no, one in front of the other", FRONT),
    ("rel_top", "yes, exactly, one on top of the other", TOP),
    ("rel_top", "yes, they are sitting on each other", TOP),
    ("rel_top", "no, they're just side by side", NEXT),
    ("rel_top", "no, one is right next to the other", NEXT),
    # ---------------------------------------- "Are the red and the blue segment one object?"
    ("merge", "yes", merge()),
    ("merge", "yes, they're one object", merge()),
    ("merge", "yes, it's the same object", merge()),
    ("merge", "yes, they belong together", merge()),
    ("merge", "yes, merge them", merge()),
    ("merge", "they are the same thing", merge()),
    ("merge", "yes, that's a single object", merge()),
    ("merge", "yes, just one object", merge()),
    ("merge", "only one object, yes", merge()),
    ("merge", "yes, exactly one object", merge()),
    ("merge", "yes, the red and the blue are the same object", merge()),
    ("merge", "the red and the blue segments are one object", merge()),
    ("merge", "yes, the red one and the blue one are one thing", merge()),
    ("merge", "yes, they are both part of one object", merge()),
    ("merge", "correct, one object", merge()),
    ("merge", "yep, same object", merge()),
    ("merge", "it is one object", merge()),
    ("merge", "yes, put them together", merge()),
    ("merge", "no", NEG),
    ("merge", "no, they are two different objects", NEG),
    ("merge", "no, they're separate", NEG),
    ("merge", "no, two objects", NEG),
    ("merge", "no, they're two separate things", NEG),
    ("merge", "no, those are different objects", NEG),
    ("merge", "no, the red and the blue are different objects", NEG),
    ("merge", "no, the red one and the blue one are separate objects", NEG),
    ("merge", "nope, they are not the same object", NEG),
    ("merge", "they are not one object", NEG),
    ("merge", "no, don't merge them", NEG),
    ("merge", "no, they're two objects", NEG),
    ("merge", "no, each is its own object", NEG),
    ("merge", "no, they are distinct objects", NEG),
    ("merge", "no, they're different things", NEG),
    ("merge", "no, keep them apart", NEG),
    ("merge", "no, the red and the blue are two objects", NEG),
    ("merge", "no, they are separate objects", NEG),
    ("merge", "no, not the same", NEG),
    ("merge", "no, two separate objects", NEG),
    ("merge", "no, the red and the green are", merge("red", "green")),
    ("merge", "no, the blue and the green are the same object", merge("blue", "green")),
    ("merge", "no, but the red and the yellow are", merge("red", "yellow")),
    ("merge", "not those, the green and the yellow are one object", merge("green", "yellow")),
    ("merge", "no, the red one and the green one are one object", merge("red", "green")),
    ("merge", "I'm not sure", EXPLORE),
    ("merge", "I don't know, try pushing them", EXPLORE),
    ("merge", "yes they are", merge()),
    ("merge", "yes, they are one object", merge()),
    ("merge", "yes, it's one thing", merge()),
    ("merge", "yeah, a single object", merge()),
    ("merge", "yes, both are the same object", merge()),
    ("merge", "no they are not", NEG),
    ("merge", "no, two different things", NEG),
    ("merge", "no, it's two objects", NEG),
    ("merge", "no, they're separate things, not one", NEG),
    ("merge", "no, the blue and the yellow are", merge("blue", "yellow")),
    # ------------------------------------------------ "Which one do you mean, the leftmost …"
    ("which", "the left one", LEFT),
    ("which", "the leftmost", LEFT),
    ("which", "the one on the left", LEFT),
    ("which", "left", LEFT),
    ("which", "the leftmost green segment", LEFT),
    ("which", "the one on the left side", LEFT),
    ("which", "the left green one", LEFT),
    ("which", "I mean the left one", LEFT),
    ("which", "the first one, on the left", LEFT),
    ("which", "only the left one", LEFT),
    ("which", "just the left one", LEFT),
    ("which", "the leftmost one", LEFT),
    ("which", "the one at the left", LEFT),
    ("which", "the green one on the left", LEFT),
    ("which", "left one please", LEFT),
    ("which", "the left segment", LEFT),
    ("which", "the right one", RIGHT),
    ("which", "the rightmost", RIGHT),
    ("which", "the one on the right", RIGHT),
    ("which", "right", RIGHT),
    ("which", "the rightmost green segment", RIGHT),
    ("which", "the one on the right side", RIGHT),
    ("which", "the right green one", RIGHT),
    ("which", "I mean the right one", RIGHT),
    ("which", "the rightmost one", RIGHT),
    ("which", "only the right one", RIGHT),
    ("which", "just the one on the right", RIGHT),
    ("which", "the green one on the right", RIGHT),
    ("which", "the right segment", RIGHT),
    ("which", "the one at the right", RIGHT),
    ("which", "the right one, please", RIGHT),
    ("which", "right one", RIGHT),
    ("which", "the left, no, the right one", RIGHT),
    ("which", "the right, sorry, the left one", LEFT),
    ("which", "not the left one, the right one", RIGHT),
    ("which", "not the right one, the left one", LEFT),
    ("which", "I don't know", EXPLORE),
    ("which", "either, you choose", EXPLORE),
    ("which", "the one on the left, please", LEFT),
    ("which", "the one to the right", RIGHT),
    ("which", "the one to the left", LEFT),
    ("which", "the left one, it is two objects", LEFT),
    ("which", "the right one, one is on the other", reseg("green", "rightmost", rel="TopOf")),
    ("which", "the left one, they're next to each other", reseg("green", "leftmost", rel="NextTo")),
    ("which", "the rightmost one please", RIGHT),
    ("which", "on the left", LEFT),
    ("which", "on the right", RIGHT),
    ("which", "the left one, exactly", LEFT),
    ("which", "the leftmost segment", LEFT),
    ("which", "the rightmost segment", RIGHT),
]


def split(seed: int = 33) -> tuple[list[tuple[str, str, Meant]], list[tuple[str, str, Meant]]]:
    """The development half and the held-out half, by a seeded shuffle of the cases.

    Each context is shuffled and halved on its own, so both halves hold every context.
    """
    rng = random.Random(seed)
    dev: list[tuple[str, str, Meant]] = []
    held: list[tuple[str, str, Meant]] = []
    for ctx in QUESTIONS:
        cases = [c for c in CASES if c[0] == ctx]
        rng.shuffle(cases)
        half = len(cases) // 2
        dev += cases[:half]
        held += cases[half:]
    return dev, held
