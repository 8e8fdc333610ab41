"""A paraphrase set: user utterances in context, with the contextualized act expected.

Each context is the robot's last (surface) act. Each case is (context, utterance, act kind,
args as :meth:`bus.acts.DialogAct.args` gives them). The wordings vary: full sentences,
fragments, fillers, repetitions, self-corrections, typed shorthand.
"""

from __future__ import annotations

from typing import Any

from bus.acts import ActKind, DialogAct, ObjectRef, Relation

A = "anaphora"

CONTEXTS: dict[str, DialogAct] = {
    # "I think there are two objects."
    "count2": DialogAct(ActKind.CHECK_SCENE, nobjects=2),
    # "Is this correct?"
    "check": DialogAct(ActKind.CHECK_SCENE),
    # "So, should I split the green segment?"
    "split_green": DialogAct(
        ActKind.REQUEST_RESEGMENT, object=ObjectRef(id=32, color="green"), nobjects=2
    ),
    # "Are the objects on top of each other?"
    "rel_top": DialogAct(
        ActKind.REQUEST_RESEGMENT,
        object=ObjectRef(id=47, ref=A),
        nobjects=2,
        relation=Relation.TOP_OF,
    ),
    # "Are the red segment and the blue segment one object?"
    "merge": DialogAct(
        ActKind.REQUEST_MERGE,
        objects=[ObjectRef(id=1, color="red"), ObjectRef(id=2, color="blue")],
    ),
    # "Which one do you mean, the leftmost green segment or the rightmost green segment?"
    "which": DialogAct(
        ActKind.REQUEST_RESEGMENT,
        objects=[
            ObjectRef(id=2, color="green", place="leftmost"),
            ObjectRef(id=3, color="green", place="rightmost"),
        ],
        nobjects=2,
    ),
}

CONFIRM: tuple[str, dict[str, Any]] = ("ConfirmScene", {})
NEG: tuple[str, dict[str, Any]] = ("NegFeedback", {})
GREEN32 = {"id": 32, "color": "green"}
IT47 = {"id": 47, "ref": A}


def _scene(n: int) -> tuple[str, dict[str, Any]]:
    return ("AssertScene", {"nobjects": n})


def _reseg(
    obj: dict[str, Any] | None, n: int = 2, rel: str | None = None
) -> tuple[str, dict[str, Any]]:
    args: dict[str, Any] = {}
    if obj is not None:
        args["object"] = obj
    args["nobjects"] = n
    if rel is not None:
        args["relation"] = rel
    return ("AssertResegment", args)


MERGE12 = ("AssertMerge", {"objects": [{"id": 1, "color": "red"}, {"id": 2, "color": "blue"}]})

_RAW: list[tuple[str, str, tuple[str, dict[str, Any]]]] = [
    # ---------------------------------------------------------------- "I think there are two"
    ("count2", "yes", CONFIRM),
    ("count2", "Yes.", CONFIRM),
    ("count2", "yeah", CONFIRM),
    ("count2", "yep, that's right", CONFIRM),
    ("count2", "correct", CONFIRM),
    ("count2", "that is correct", CONFIRM),
    ("count2", "right", CONFIRM),
    ("count2", "uh, yes", CONFIRM),
    ("count2", "well, yes", CONFIRM),
    ("count2", "yes, exactly", CONFIRM),
    ("count2", "sure", CONFIRM),
    ("count2", "looks good", CONFIRM),
    ("count2", "yes it is", CONFIRM),
    ("count2", "ok", CONFIRM),
    ("count2", "no", NEG),
    ("count2", "No!", NEG),
    ("count2", "nope", NEG),
    ("count2", "no, that's wrong", NEG),
    ("count2", "not really", NEG),
    ("count2", "um, no", NEG),
    ("count2", "wrong", NEG),
    ("count2", "No there are three objects", _scene(3)),
    ("count2", "no, there are three objects", _scene(3)),
    ("count2", "there are three objects", _scene(3)),
    ("count2", "three", _scene(3)),
    ("count2", "no, three", _scene(3)),
    ("count2", "3", _scene(3)),
    ("count2", "no 3 objects", _scene(3)),
    ("count2", "three objects", _scene(3)),
    ("count2", "I see three objects", _scene(3)),
    ("count2", "actually there are four", _scene(4)),
    ("count2", "no, there are four of them", _scene(4)),
    ("count2", "there should be five", _scene(5)),
    ("count2", "uh no, there are, uh, three objects", _scene(3)),
    ("count2", "no there are two, I mean three objects", _scene(3)),
    ("count2", "there are four, no, three objects", _scene(3)),
    ("count2", "two, uh, three objects", _scene(3)),
    ("count2", "no, no, there are three things", _scene(3)),
    ("count2", "well there are three boxes", _scene(3)),
    ("count2", "there is one object", _scene(1)),
    ("count2", "no, there's only one object", _scene(1)),
    ("count2", "no there is just one", _scene(1)),
    ("count2", "there are three objects, I mean four", _scene(4)),
    ("count2", "find out yourself", ("Explore", {})),
    ("count2", "I don't know", ("Explore", {})),
    ("count2", "no idea, you figure it out", ("Explore", {})),
    ("count2", "the yellow one should be split", _reseg({"color": "yellow"})),
    ("count2", "split the green one", _reseg({"color": "green"})),
    ("count2", "no, split the red segment into three", _reseg({"color": "red"}, 3)),
    ("count2", "no, the blue one is two objects", _reseg({"color": "blue"})),
    # ---------------------------------------------------------------- "Is this correct?"
    ("check", "yes", CONFIRM),
    ("check", "yes, that is right", CONFIRM),
    ("check", "yeah, perfect", CONFIRM),
    ("check", "correct", CONFIRM),
    ("check", "that's correct", CONFIRM),
    ("check", "uh huh", CONFIRM),
    ("check", "yes, all good", CONFIRM),
    ("check", "absolutely", CONFIRM),
    ("check", "hmm, yes", CONFIRM),
    ("check", "yes yes", CONFIRM),
    ("check", "everything is correct", CONFIRM),
    ("check", "no", NEG),
    ("check", "no, it is not", NEG),
    ("check", "not quite", NEG),
    ("check", "no, that is not right", NEG),
    ("check", "nah", NEG),
    ("check", "incorrect", NEG),
    ("check", "no, there are four objects", _scene(4)),
    ("check", "no there should be two", _scene(2)),
    ("check", "four", _scene(4)),
    ("check", "no, the red one needs to be split", _reseg({"color": "red"})),
    ("check", "no, split the leftmost one", _reseg({"place": "leftmost"})),
    # ---------------------------------------------------------------- "should I split the green?"
    ("split_green", "yes", _reseg(GREEN32)),
    ("split_green", "yeah", _reseg(GREEN32)),
    ("split_green", "yes please", _reseg(GREEN32)),
    ("split_green", "sure, go ahead", _reseg(GREEN32)),
    ("split_green", "yes, split it", _reseg(GREEN32)),
    ("split_green", "correct", _reseg(GREEN32)),
    ("split_green", "uh, yes", _reseg(GREEN32)),
    ("split_green", "yes, the green one", _reseg(GREEN32)),
    ("split_green", "yes, that one", _reseg(GREEN32)),
    ("split_green", "No, the yellow one!", _reseg({"color": "yellow"})),
    ("split_green", "no, the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "yellow", _reseg({"color": "yellow"})),
    ("split_green", "no, yellow", _reseg({"color": "yellow"})),
    ("split_green", "no, the yellow segment", _reseg({"color": "yellow"})),
    ("split_green", "not that one, the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "no, split the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "no, the yellow one should be split", _reseg({"color": "yellow"})),
    ("split_green", "uh, no, the, uh, yellow one", _reseg({"color": "yellow"})),
    ("split_green", "no the the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "the red, I mean the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "the red no the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "no, the yel- yellow one", _reseg({"color": "yellow"})),
    ("split_green", "the blue, sorry, the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "well, the yellow box", _reseg({"color": "yellow"})),
    ("split_green", "that yellow one", _reseg({"color": "yellow"})),
    ("split_green", "no, the orange object", _reseg({"color": "orange"})),
    ("split_green", "no, the grey one", _reseg({"color": "grey"})),
    ("split_green", "no, the gray box", _reseg({"color": "grey"})),
    ("split_green", "the left one", _reseg({"place": "leftmost"})),
    ("split_green", "no, the leftmost one", _reseg({"place": "leftmost"})),
    ("split_green", "no, the one on the right", _reseg({"place": "rightmost"})),
    ("split_green", "the rightmost segment", _reseg({"place": "rightmost"})),
    ("split_green", "no, the one in the middle", _reseg({"place": "middle"})),
    ("split_green", "the front one", _reseg({"place": "front"})),
    ("split_green", "no, the back one", _reseg({"place": "back"})),
    ("split_green", "the biggest one", _reseg({"size": "biggest"})),
    ("split_green", "no, the small one", _reseg({"size": "smallest"})),
    ("split_green", "the leftmost red one", _reseg({"color": "red", "place": "leftmost"})),
    ("split_green", "no, the red one on the left", _reseg({"color": "red", "place": "leftmost"})),
    ("split_green", "the big yellow one", _reseg({"color": "yellow", "size": "biggest"})),
    ("split_green", "no", NEG),
    ("split_green", "nope", NEG),
    ("split_green", "no, don't", NEG),
    ("split_green", "no, that one is fine", NEG),
    ("split_green", "no, wrong", NEG),
    ("split_green", "yes, into three", _reseg(GREEN32, 3)),
    ("split_green", "yes, three objects", _reseg(GREEN32, 3)),
    ("split_green", "three", _reseg(GREEN32, 3)),
    ("split_green", "split it into three", _reseg({**GREEN32, "ref": A}, 3)),
    ("split_green", "it is three objects", _reseg({**GREEN32, "ref": A}, 3)),
    ("split_green", "it contains three objects", _reseg({**GREEN32, "ref": A}, 3)),
    ("split_green", "no, split the yellow one into three", _reseg({"color": "yellow"}, 3)),
    ("split_green", "the yellow one, into three pieces", _reseg({"color": "yellow"}, 3)),
    ("split_green", "yes, they are next to each other", _reseg(GREEN32, 2, "NextTo")),
    ("split_green", "yes, they are side by side", _reseg(GREEN32, 2, "NextTo")),
    ("split_green", "yes, on top of each other", _reseg(GREEN32, 2, "TopOf")),
    ("split_green", "yes, one behind the other", _reseg(GREEN32, 2, "InFrontOf")),
    ("split_green", "they are stacked", _reseg(GREEN32, 2, "TopOf")),
    (
        "split_green",
        "no, the yellow one, they are next to each other",
        _reseg({"color": "yellow"}, 2, "NextTo"),
    ),
    ("split_green", "I don't know", ("Explore", {})),
    ("split_green", "find out by yourself", ("Explore", {})),
    ("split_green", "there are three objects", _scene(3)),
    # ---------------------------------------------------------------- "on top of each other?"
    ("rel_top", "yes", _reseg(IT47, 2, "TopOf")),
    ("rel_top", "yeah", _reseg(IT47, 2, "TopOf")),
    ("rel_top", "yes, they are", _reseg(IT47, 2, "TopOf")),
    ("rel_top", "correct", _reseg(IT47, 2, "TopOf")),
    ("rel_top", "yes, stacked", _reseg(IT47, 2, "TopOf")),
    ("rel_top", "yes on top of each other", _reseg(IT47, 2, "TopOf")),
    ("rel_top", "uh, yes", _reseg(IT47, 2, "TopOf")),
    ("rel_top", "No, next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "no next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "no, they are next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "no, side by side", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "side by side", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "nope, beside each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "no, they're next to one another", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "um, no, next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "not really, next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "no no, side by side", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "on top, no, next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "no, one next to the other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "no, one behind the other", _reseg(IT47, 2, "InFrontOf")),
    ("rel_top", "in front of each other", _reseg(IT47, 2, "InFrontOf")),
    ("rel_top", "no, they are in front of each other", _reseg(IT47, 2, "InFrontOf")),
    ("rel_top", "no, one in front of the other", _reseg(IT47, 2, "InFrontOf")),
    ("rel_top", "behind each other", _reseg(IT47, 2, "InFrontOf")),
    ("rel_top", "no, next to, I mean behind each other", _reseg(IT47, 2, "InFrontOf")),
    ("rel_top", "well, next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "no", NEG),
    ("rel_top", "nope", NEG),
    ("rel_top", "no, they are not", NEG),
    ("rel_top", "no, it is three objects", _reseg({**IT47}, 3)),
    ("rel_top", "three objects, side by side", _reseg(IT47, 3, "NextTo")),
    ("rel_top", "there are three of them", _scene(3)),
    ("rel_top", "I'm not sure", ("Explore", {})),
    # ---------------------------------------------------------------- "one object?"
    ("merge", "yes", MERGE12),
    ("merge", "yeah", MERGE12),
    ("merge", "yes, they are one object", MERGE12),
    ("merge", "they are one object", MERGE12),
    ("merge", "yes, merge them", MERGE12),
    ("merge", "they are the same object", MERGE12),
    ("merge", "it's a single object", MERGE12),
    ("merge", "they belong together", MERGE12),
    ("merge", "uh, yes, combine them", MERGE12),
    ("merge", "correct", MERGE12),
    ("merge", "no", NEG),
    ("merge", "no, they are not", NEG),
    ("merge", "nope", NEG),
    # the "no" denies the merge and "two objects" says the pair are two things (#33 negation scope)
    ("merge", "no, there are two objects", NEG),
    (
        "merge",
        "merge the red one and the green one",
        ("AssertMerge", {"objects": [{"color": "red"}, {"color": "green"}]}),
    ),
    (
        "merge",
        "no, merge the blue one and the yellow one",
        ("AssertMerge", {"objects": [{"color": "blue"}, {"color": "yellow"}]}),
    ),
    # ---------------------------------------------------------------- "which one do you mean?"
    ("which", "the left one", _reseg({"color": "green", "place": "leftmost"})),
    ("which", "left", _reseg({"color": "green", "place": "leftmost"})),
    ("which", "the leftmost one", _reseg({"color": "green", "place": "leftmost"})),
    ("which", "the one on the left", _reseg({"color": "green", "place": "leftmost"})),
    ("which", "the leftmost green segment", _reseg({"color": "green", "place": "leftmost"})),
    ("which", "uh, the left one", _reseg({"color": "green", "place": "leftmost"})),
    ("which", "the right one", _reseg({"color": "green", "place": "rightmost"})),
    ("which", "the rightmost", _reseg({"color": "green", "place": "rightmost"})),
    ("which", "the one on the right", _reseg({"color": "green", "place": "rightmost"})),
    ("which", "the green one on the right", _reseg({"color": "green", "place": "rightmost"})),
    ("which", "well, the right one", _reseg({"color": "green", "place": "rightmost"})),
    ("which", "the left, I mean the right one", _reseg({"color": "green", "place": "rightmost"})),
]

# Disfluent variants: the same answers with a filler in front or a stutter.
_FILLED = [
    ("count2", "uh, there are three objects", _scene(3)),
    ("count2", "um no, three", _scene(3)),
    ("count2", "hmm, yeah", CONFIRM),
    ("count2", "well, no", NEG),
    ("check", "uhm, yes", CONFIRM),
    ("check", "er, no", NEG),
    ("split_green", "um, the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "uh, uh, yellow", _reseg({"color": "yellow"})),
    ("split_green", "well, no, the yellow one", _reseg({"color": "yellow"})),
    ("split_green", "so, the yellow one please", _reseg({"color": "yellow"})),
    ("split_green", "hmm, yes please", _reseg(GREEN32)),
    ("split_green", "er, no no, the yellow one", _reseg({"color": "yellow"})),
    ("rel_top", "uh, next to each other", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "well, no, side by side", _reseg(IT47, 2, "NextTo")),
    ("rel_top", "um, yes", _reseg(IT47, 2, "TopOf")),
    ("merge", "uh, yes", MERGE12),
    ("merge", "well, they are one object", MERGE12),
    ("which", "um, the right one", _reseg({"color": "green", "place": "rightmost"})),
    ("which", "uh, left", _reseg({"color": "green", "place": "leftmost"})),
]

CASES: list[tuple[str, str, tuple[str, dict[str, Any]]]] = _RAW + _FILLED
