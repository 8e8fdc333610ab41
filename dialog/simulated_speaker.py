"""A simulated person who speaks: intended acts → varied sentences, fragments and fillers.

The ground-truth oracle of the evaluation decides *what* the person means (an act naming
segments by id); :class:`SimulatedSpeaker` decides *how* it is said — full sentences or
fragments, colour or place or "it", with fillers ("uh", "well"), repetitions and
self-corrections ("the red, I mean the yellow one") — so the evaluation runs the whole chain
through the interpreter and contextualizer.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from bus.acts import ActKind, DialogAct, ObjectRef, Relation
from dialog.concepts import COLOR_NAMES
from dialog.refs import norm_color, norm_place, norm_size

_NUM = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")
_REL = {
    Relation.TOP_OF: (
        "on top of each other",
        "stacked",
        "one on top of the other",
        "on top of one another",
    ),
    Relation.NEXT_TO: (
        "next to each other",
        "side by side",
        "beside each other",
        "next to one another",
    ),
    Relation.IN_FRONT_OF: (
        "in front of each other",
        "one behind the other",
        "one in front of the other",
        "behind each other",
    ),
}
# how the person says a size the robot's reference gives ("the big blue one")
_SIZE_WORDS = {
    "biggest": ("big", "biggest", "large", "bigger"),
    "smallest": ("small", "smallest", "little", "smaller"),
}
_PLACE_WORDS = {
    "leftmost": ("leftmost", "left"),
    "rightmost": ("rightmost", "right"),
    "front": ("front", "nearest"),
    "back": ("back", "farthest"),
    "middle": ("middle",),
    "on top": ("top",),
}
_FILLERS = ("uh", "um", "well", "so", "hmm", "uhm")


@dataclass(frozen=True)
class SpeakerConfig:
    """How disfluent the simulated person is.

    Attributes:
        p_filler: chance of a filler at the start.
        p_correction: chance of a self-correction when naming an object by colour.
        p_repeat: chance of repeating the first word.
        p_fragment: chance of a fragment instead of a full sentence (when one fits).
        seed: random seed.
    """

    p_filler: float = 0.3
    p_correction: float = 0.12
    p_repeat: float = 0.08
    p_fragment: float = 0.5
    seed: int = 0


class SimulatedSpeaker:
    """Turns intended acts into utterances.

    Args:
        config: disfluency settings.
    """

    def __init__(self, config: SpeakerConfig | None = None) -> None:
        self.config = config if config is not None else SpeakerConfig()
        self.rng = random.Random(self.config.seed)

    def _pick(self, options: tuple[str, ...] | list[str]) -> str:
        return options[self.rng.randrange(len(options))]

    def describe(
        self,
        sid: int | None,
        segments: list[ObjectRef],
        robot_act: DialogAct | None,
        correction: bool = True,
    ) -> str:
        """How the person names segment ``sid``: anaphora, colour, colour + place, place, or
        colour + size when no place tells it from the others of its colour."""
        if sid is None:
            return self._pick(("it", "that one", "the segment"))
        robot_obj = robot_act.object if robot_act is not None else None
        if robot_obj is not None and robot_obj.id == sid and self.rng.random() < 0.5:
            return self._pick(("it", "that one", "this one", "the segment"))
        seg = next((s for s in segments if s.id == sid), None)
        if seg is None:
            return "it"
        color = norm_color(seg.color)
        place = norm_place(seg.place)
        shared = color is None or any(norm_color(o.color) == color for o in segments if o.id != sid)
        head = self._pick(("one", "segment", "object", "one", "box"))
        if shared and place is not None and " from the " in place:
            ordinal, _, side = place.partition(" from the ")  # "second from the left"
            return self._pick(
                (
                    f"the {ordinal} {color or ''} {head} from the {side}".replace("  ", " "),
                    f"the {ordinal} {head} from the {side}"
                    if color is None
                    else f"the {color} {head} {ordinal} from the {side}",
                )
            )
        if shared and place is not None:
            pw = self._pick(_PLACE_WORDS[place])
            if color is None:
                return f"the {pw} {head}"
            return self._pick(
                (
                    f"the {pw} {color} {head}",
                    f"the {color} {head} on the {pw}"
                    if pw in ("left", "right")
                    else f"the {pw} {color} {head}",
                )
            )
        size = norm_size(seg.size)
        if shared and size is not None:
            # no place word tells it from the others of its colour: its size does
            sw = self._pick(_SIZE_WORDS[size])
            return f"the {sw} {color} {head}" if color is not None else f"the {sw} {head}"
        if color is None:
            return "that one"
        form = self.rng.random()
        phrase = (
            f"the {color} {head}" if form < 0.6 else (color if form < 0.8 else f"that {color} one")
        )
        if correction and self.rng.random() < self.config.p_correction:
            wrong = self._pick([c for c in COLOR_NAMES.values() if c != color])
            edit = self._pick(("I mean", "no", "sorry", "uh, I mean"))
            phrase = f"the {wrong}, {edit} {phrase}"
        return phrase

    def _relation(self, rel: Relation) -> str:
        return self._pick(_REL[rel])

    def _number(self, n: int) -> str:
        return _NUM[n] if 0 <= n < len(_NUM) else str(n)

    def _disfluent(self, text: str) -> str:
        if self.rng.random() < self.config.p_repeat:
            first, _, rest = text.partition(" ")
            if rest:
                text = f"{first} {first} {rest}"
        if self.rng.random() < self.config.p_filler:
            text = f"{self._pick(_FILLERS)}, {text}"
        return text

    def say(
        self,
        intended: DialogAct,
        robot_act: DialogAct | None,
        segments: list[ObjectRef],
        plain: bool = False,
    ) -> str:
        """The sentence for the intended act.

        Args:
            intended: what the person means (segments by id).
            robot_act: the robot's surface act being answered (its refs carry ids).
            segments: the current segments with their colour and place.
            plain: the simplest wording, no disfluency (after "sorry, I did not understand").
        """
        if (
            robot_act is not None
            and len(robot_act.objects) >= 2
            and robot_act.kind == ActKind.REQUEST_RESEGMENT
        ):
            return self._which(intended, robot_act)
        text = self._content(intended, robot_act, segments, plain)
        return text if plain else self._disfluent(text)

    def _which(self, intended: DialogAct, robot_act: DialogAct) -> str:
        want = intended.object.id if intended.object is not None else None
        for cand in robot_act.objects:
            if cand.id == want:
                place = norm_place(cand.place)
                if place is not None and " from the " in place:
                    ordinal, _, side = place.partition(" from the ")
                    return f"the {ordinal} {cand.color or ''} one from the {side}".replace(
                        "  ", " "
                    )
                if place is not None:
                    pw = self._pick(_PLACE_WORDS[place])
                    return self._pick((f"the {pw} one", f"the {pw} {cand.color} one", pw))
                if cand.size is not None:
                    return f"the {cand.size} one"
        return "the first one"

    def _content(
        self, intended: DialogAct, robot_act: DialogAct | None, segs: list[ObjectRef], plain: bool
    ) -> str:
        """The words for the intended act by its kind, before disfluencies (``frag``: a
        fragment where one fits, drawn for every act so the random stream stays the same)."""
        frag = not plain and self.rng.random() < self.config.p_fragment
        say = {
            ActKind.POS_FEEDBACK: self._say_yes,
            ActKind.CONFIRM_SCENE: self._say_confirm,
            ActKind.EXPLORE: self._say_explore,
            ActKind.NEG_FEEDBACK: self._say_no,
            ActKind.ASSERT_SCENE: self._say_count,
            ActKind.ASSERT_RESEGMENT: self._say_split,
            ActKind.ASSERT_MERGE: self._say_merge,
        }.get(intended.kind)
        return say(intended, robot_act, segs, plain, frag) if say is not None else "yes"

    def _say_yes(
        self,
        intended: DialogAct,
        robot_act: DialogAct | None,
        segs: list[ObjectRef],
        plain: bool,
        frag: bool,
    ) -> str:
        """A yes."""
        return (
            "yes"
            if plain
            else self._pick(
                (
                    "yes",
                    "yeah",
                    "yes, that is right",
                    "correct",
                    "yep",
                    "that's right",
                    "right",
                    "sure",
                    "yes, exactly",
                    "yes it is",
                )
            )
        )

    def _say_confirm(
        self,
        intended: DialogAct,
        robot_act: DialogAct | None,
        segs: list[ObjectRef],
        plain: bool,
        frag: bool,
    ) -> str:
        """The scene confirmed."""
        return "yes" if plain else self._pick(("yes", "that is correct", "looks good"))

    def _say_explore(
        self,
        intended: DialogAct,
        robot_act: DialogAct | None,
        segs: list[ObjectRef],
        plain: bool,
        frag: bool,
    ) -> str:
        """Handing the question back."""
        return (
            "find out yourself"
            if plain
            else self._pick(("I don't know", "find out yourself", "no idea", "you figure it out"))
        )

    def _say_no(
        self,
        intended: DialogAct,
        robot_act: DialogAct | None,
        segs: list[ObjectRef],
        plain: bool,
        frag: bool,
    ) -> str:
        """A no, with the relation or the segment meant when the act carries one."""
        if intended.relation is not None:
            rel = self._relation(intended.relation)
            if plain:
                return f"no, {rel}"
            return self._pick(
                (
                    f"no, {rel}",
                    f"no, they are {rel}",
                    f"nope, {rel}",
                    rel,
                    f"no no, {rel}",
                    f"not really, {rel}",
                )
            )
        if intended.object is not None and intended.object.id is not None:
            obj = self.describe(intended.object.id, segs, robot_act, correction=not plain)
            n = intended.nobjects
            asked_n = robot_act.nobjects if robot_act is not None else None
            if n is not None and asked_n is not None and n != asked_n:
                return f"no, split {obj} into {self._number(n)}"
            if plain:
                return f"no, {obj}"
            return self._pick(
                (
                    f"no, {obj}",
                    f"no, {obj}!",
                    f"not that one, {obj}",
                    f"no, split {obj}",
                    obj,
                    f"no, {obj} should be split",
                )
            )
        return (
            "no"
            if plain
            else self._pick(
                ("no", "nope", "no, that's wrong", "not really", "no, wrong", "no, it is not")
            )
        )

    def _say_count(
        self,
        intended: DialogAct,
        robot_act: DialogAct | None,
        segs: list[ObjectRef],
        plain: bool,
        frag: bool,
    ) -> str:
        """The number of objects on the table."""
        ns = self._number(intended.nobjects or 0)
        if plain:
            return f"there are {ns} objects"
        if frag:
            return self._pick((ns, f"no, {ns}", f"{ns} objects"))
        return self._pick(
            (
                f"no, there are {ns} objects",
                f"there are {ns} objects",
                f"I see {ns} objects",
                f"actually there are {ns}",
                f"no, there are {ns} of them",
                f"well there should be {ns}",
            )
        )

    def _say_split(
        self,
        intended: DialogAct,
        robot_act: DialogAct | None,
        segs: list[ObjectRef],
        plain: bool,
        frag: bool,
    ) -> str:
        """A segment to split, and into how many."""
        ns = self._number(intended.nobjects or 2)
        obj_id = intended.object.id if intended.object is not None else None
        robot_obj = robot_act.object if robot_act is not None else None
        if robot_obj is not None and robot_obj.id == obj_id:
            if plain:
                return f"split it into {ns}"
            return self._pick(
                (
                    f"yes, into {ns}",
                    f"it is {ns} objects",
                    f"split it into {ns}",
                    f"yes, {ns} objects",
                    f"{ns}",
                )
            )
        obj = self.describe(obj_id, segs, robot_act, correction=not plain)
        return f"split {obj} into {ns}"

    def _say_merge(
        self,
        intended: DialogAct,
        robot_act: DialogAct | None,
        segs: list[ObjectRef],
        plain: bool,
        frag: bool,
    ) -> str:
        """Two (or more) segments that are one object."""
        ids = [o.id for o in intended.objects]
        asked = [o.id for o in robot_act.objects] if robot_act is not None else []
        if set(ids) == set(asked) and ids:
            return (
                "yes"
                if plain
                else self._pick(
                    (
                        "yes, they are one object",
                        "yes",
                        "they are the same object",
                        "yes, merge them",
                        "they belong together",
                    )
                )
            )
        if len(ids) >= 2:
            sa = next((o for o in segs if o.id == ids[0]), None)
            sb = next((o for o in segs if o.id == ids[1]), None)
            if (
                sa is not None
                and sb is not None
                and sa.color is not None
                and norm_color(sa.color) == norm_color(sb.color)
                and len([o for o in segs if norm_color(o.color) == norm_color(sa.color)]) == 2
            ):
                c = norm_color(sa.color)
                return self._pick(
                    (
                        f"merge the two {c} ones",
                        f"the two {c} segments are one object",
                        f"combine both {c} ones",
                    )
                )
            said = [self.describe(i, segs, None, correction=False) for i in ids]
            return f"merge {' and '.join(said)}"
        return "they are one object"
