"""The domain grammar: phrases that both the interpreter and the vocalizer use.

A phrase maps a word pattern to a typed concept (:mod:`dialog.concepts`). Pattern syntax::

    word            a word (lower case; "," "." "?" "!" are punctuation: said, never parsed)
    (a b | c)       alternatives; the first one is the one the vocalizer says
    [a b]           optional; skipped by the vocalizer
    [+a b | c]      optional; said by the vocalizer (its first alternative)
    {name:Type}     a slot: any phrase whose concept type is ``Type`` or inherits from it;
                    inside [...] the slot is optional, and the vocalizer says the bracket
                    exactly when the concept has that argument

Parsing a slot of type ``Color`` accepts every phrase of ``Red``, ``Green``… — the concept
inheritance does the work. :meth:`Grammar.to_jsgf` writes the same phrases as a JSGF grammar
for pocketsphinx, so speech recognition and typed input share one vocabulary.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType

from bus.errors import ConfigError
from dialog.concepts import ONTOLOGY, Concept, isa, number

PUNCTUATION = frozenset({",", ".", "?", "!", "—"})


@dataclass(frozen=True)
class Tok:
    """One word."""

    word: str


@dataclass(frozen=True)
class Slot:
    """A typed argument slot."""

    name: str
    type: str


@dataclass(frozen=True)
class Alt:
    """Alternatives, each a sequence of elements."""

    options: tuple[tuple[Elem, ...], ...]


@dataclass(frozen=True)
class Opt:
    """An optional part; ``say`` makes the vocalizer include it."""

    body: Alt
    say: bool = False


Elem = Tok | Slot | Alt | Opt


def _tokenize_pattern(text: str) -> list[str]:
    return re.findall(r"\{[^}]*\}|\[\+|[()\[\]|]|[^\s()\[\]|{}]+", text)


def parse_pattern(text: str) -> tuple[Elem, ...]:
    """Parse a pattern string (see the module docstring) into elements.

    Raises:
        ConfigError: the pattern is malformed.
    """
    toks = _tokenize_pattern(text)
    pos = 0

    def seq(stop: set[str]) -> tuple[Elem, ...]:
        nonlocal pos
        out: list[Elem] = []
        while pos < len(toks) and toks[pos] not in stop:
            t = toks[pos]
            pos += 1
            if t == "(":
                out.append(alts(")"))
            elif t in ("[", "[+"):
                out.append(Opt(alts("]"), say=(t == "[+")))
            elif t.startswith("{"):
                name, _, typ = t[1:-1].partition(":")
                if typ not in ONTOLOGY:
                    raise ConfigError(f"pattern {text!r}: unknown slot type {typ!r}")
                out.append(Slot(name.strip(), typ.strip()))
            elif t in (")", "]", "|"):
                raise ConfigError(f"pattern {text!r}: unexpected {t!r}")
            else:
                out.append(Tok(t.lower()))
        return tuple(out)

    def alts(close: str) -> Alt:
        nonlocal pos
        options = [seq({"|", close})]
        while pos < len(toks) and toks[pos] == "|":
            pos += 1
            options.append(seq({"|", close}))
        if pos >= len(toks) or toks[pos] != close:
            raise ConfigError(f"pattern {text!r}: missing {close!r}")
        pos += 1
        return Alt(tuple(options))

    first = seq({"|"})
    if pos < len(toks) and toks[pos] == "|":
        options = [first]
        while pos < len(toks) and toks[pos] == "|":
            pos += 1
            options.append(seq({"|"}))
        result: tuple[Elem, ...] = (Alt(tuple(options)),)
    else:
        result = first
    if pos != len(toks):
        raise ConfigError(f"pattern {text!r}: unexpected {toks[pos]!r}")
    return result


def _slots(elems: Iterable[Elem], optional: bool = False) -> list[tuple[Slot, bool]]:
    out: list[tuple[Slot, bool]] = []
    for e in elems:
        if isinstance(e, Slot):
            out.append((e, optional))
        elif isinstance(e, Alt):
            for o in e.options:
                out.extend(_slots(o, optional or len(e.options) > 1))
        elif isinstance(e, Opt):
            for o in e.body.options:
                out.extend(_slots(o, True))
    return out


@dataclass(frozen=True)
class Phrase:
    """A pattern of words that means one concept.

    Attributes:
        kind: the concept type it produces.
        pattern: the pattern string.
        fixed: constant arguments the phrase sets (``"there is one object"`` → nobjects 1).
        weight: added to the phrase's score (ties between phrases covering the same words).
        generate: whether the vocalizer may say it.
        user: whether the person may say it (top-level phrase of the interpreter, JSGF).
        speech: whether the speech grammar (JSGF) includes it; rare variants are left out
            to keep the recogniser's search graph small.
    """

    kind: str
    pattern: str
    fixed: Mapping[str, Concept | int] = field(default_factory=lambda: MappingProxyType({}))
    weight: float = 0.0
    generate: bool = True
    user: bool = True
    speech: bool = True

    @cached_property
    def elems(self) -> tuple[Elem, ...]:
        """The parsed pattern."""
        return parse_pattern(self.pattern)

    @cached_property
    def required_slots(self) -> frozenset[str]:
        """Slots that every match fills."""
        return frozenset(s.name for s, opt in _slots(self.elems) if not opt)

    @cached_property
    def all_slots(self) -> frozenset[str]:
        """Every slot name of the pattern."""
        return frozenset(s.name for s, _ in _slots(self.elems))


def _p(kind: str, pattern: str, **kw: object) -> Phrase:
    return Phrase(kind, pattern, **kw)  # type: ignore[arg-type]


_NUMBER_WORDS = ("one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")

_OBJ_HEAD = "segment | one | object | thing | box | part | item | piece | objects | ones"

# Relation phrases: the part that is the subject ("one", "one of them", "the smaller one"),
# how it is placed ("is", "sits", "is resting", "stacked") and the other part.
# The parts of a segment as the person tells them apart ("the small one", "the left box").
_PART_WORD = (
    "smaller | bigger | little | big | upper | top | lower | small | large | larger | bottom"
    " | left | right | leftmost | rightmost | first | second | front | back | higher | taller"
    " | shorter"
)
_PART_HEAD = "one | box | object | thing | part | piece | block"
_PART_SUBJECT = (
    f"one [of them | box | object | thing | part | piece] | the ({_PART_WORD}) ({_PART_HEAD})"
)
_POSTURE = "is | are | sits | rests | lies | stands | was | leans | leaning | touches"
_PLACED = "sitting | resting | lying | standing | placed | stacked | piled | put | set | located"
_OTHER = (
    "(each other | one another | the other [one | box | object | thing | part | piece]"
    f" | the ({_PART_WORD}) ({_PART_HEAD}) | another [one | box | object] | it | them)"
)

DOMAIN_PHRASES: tuple[Phrase, ...] = (
    # ---- colours
    _p("Red", "red"),
    _p("Orange", "orange"),
    _p("Yellow", "yellow"),
    _p("Green", "green"),
    _p("Blue", "blue"),
    _p("Purple", "purple | violet"),
    _p("Pink", "pink"),
    _p("Brown", "brown"),
    _p("White", "white"),
    _p("Black", "black"),
    _p("Gray", "grey | gray"),
    # ---- places and sizes
    _p("Leftmost", "(leftmost | left most | left)", weight=-0.1),
    _p("Rightmost", "(rightmost | right most | right)", weight=-0.2),
    # "right side", "the left-hand side": a place, not a yes
    _p("Leftmost", "(left | leftmost) side", generate=False, speech=False),
    _p("Rightmost", "(right | rightmost) side", generate=False, speech=False),
    _p("Front", "(front | nearest | closest | front most)", weight=-0.1),
    _p("Back", "(back | rear | farthest | furthest | back most)", weight=-0.1),
    _p("Middle", "(middle | center | centre)", weight=-0.1),
    _p("OnTop", "(upper | top)", weight=-0.1, speech=False),
    _p("Biggest", "(biggest | largest | big | large | bigger | larger)", weight=-0.1),
    _p("Smallest", "(smallest | small | little | smaller | tiny)", weight=-0.1),
    # ---- numbers
    *(
        _p("Number", f"({w} | {i + 1})", fixed={"value": i + 1})
        for i, w in enumerate(_NUMBER_WORDS)
    ),
    # ---- objects
    _p(
        "Object", f"[+the | this | that] {{size:Size}} {{color:Color}} [+{_OBJ_HEAD}]", speech=False
    ),
    _p("Object", f"[+the | this | that] {{place:Place}} {{color:Color}} [+{_OBJ_HEAD}]"),
    _p(
        "Object",
        f"[+the | this | that] {{color:Color}} ({_OBJ_HEAD}) (on | to | at | in) the "
        "{place:Place} [side]",
        generate=False,
        speech=False,
    ),
    _p("Object", f"[+the | this | that] {{color:Color}} [+{_OBJ_HEAD}]"),
    _p("Object", f"[+the | this | that] {{place:Place}} [+{_OBJ_HEAD}]"),
    _p(
        "Object",
        "the (one | segment | object | thing) (on | to | at | in) the {place:Place} [side]",
        generate=False,
    ),
    _p(
        "Object",
        "[the (one | segment | object | thing | ones)] (over | out | off | [all the] way [over"
        " | out | off])"
        " (on | to | at | in) the {place:Place} [side]",
        generate=False,
        speech=False,
    ),
    _p("Object", "(on | to | at) the {place:Place} [side]", generate=False, speech=False),
    # "the other one, the yellow (one)": the contrast named by the words after it
    _p(
        "Object",
        f"the other (one | segment | object | thing | box) [the] {{color:Color}} [+{_OBJ_HEAD}]"
        f" | the other (one | segment | object | thing | box) [the] {{place:Place}}"
        f" [+{_OBJ_HEAD}]",
        generate=False,
        speech=False,
    ),
    _p("Object", f"[+the | this | that] {{size:Size}} [+{_OBJ_HEAD}]"),
    _p(
        "Anaphora",
        "(it | that one | this one | that | this | the segment | this segment | that segment"
        " | the thing | that thing | this thing | the object | this object | that object)",
    ),
    _p("Anaphora", "(the objects | them | those | these | they | those two | these two)"),
    _p("Objects", "{a:Object} and {b:Object}", speech=False),
    # the object after "next to" is where the one meant is, not the one meant
    _p(
        "Located",
        f"(the | that) (one | segment | object | thing | box | piece) [that is | which is]"
        f" [{_POSTURE}] [{_PLACED}] [right | just | directly] (next to | beside | by | near"
        " | behind | in front of | on | upon | under | above | below | underneath | beneath"
        " | to the left of | to the right of | left of | right of | closest to | nearest to"
        " | close to) {landmark:Object}",
        generate=False,
        weight=-0.04,
        speech=False,
    ),
    # ---- relations
    _p(
        "TopOf",
        "[they are | those are | these are | it is] (on top of each other | on top of one another"
        " | one on top of the other"
        " | stacked [up] [on each other | on top of each other] | on top | piled up"
        " | one above the other | above each other | one is on the other)",
    ),
    _p(
        "TopOf",
        f"[they are | those are | these are | it is | {_PART_SUBJECT}] [{_POSTURE}]"
        f" [{_PLACED}] [up] [right | just | directly] (on top [of {_OTHER}]"
        f" | (on | upon | onto | above | over | atop) {_OTHER})",
        generate=False,
        speech=False,
    ),
    _p(
        "NextTo",
        f"[they are | those are | these are | it is | {_PART_SUBJECT}] [{_POSTURE}]"
        f" [{_PLACED}] [right | just | directly] (next to | beside | by | alongside"
        f" | to the (left | right) of | at the side of | against | touching) {_OTHER}",
        generate=False,
        speech=False,
    ),
    _p(
        "InFrontOf",
        f"[they are | those are | these are | it is | {_PART_SUBJECT}] [{_POSTURE}]"
        f" [{_PLACED}] [right | just | directly] (in front of | behind) {_OTHER}",
        generate=False,
        speech=False,
    ),
    _p(
        "NextTo",
        "[they are | those are | these are | it is] (next to each other | next to one another"
        " | side by side | beside each other"
        " | beside one another | one next to the other | one beside the other | next to"
        " | adjacent | left and right | next to it)",
    ),
    _p(
        "InFrontOf",
        "[they are | those are | these are | it is] (in front of each other"
        " | in front of one another | one in front of the other"
        " | one behind the other | behind each other | behind one another | in front"
        " | one behind another | behind it | in front of it)",
    ),
    _p("NextTo", "(beside | alongside | adjacent)", generate=False, speech=False),
    _p(
        "NextTo",
        "[they are | those are | these are | it is] [all] (in a row | in one row"
        " | in a single row)",
        generate=False,
        speech=False,
    ),
    # "it's a stack of two", "a pile": the count after "of" is its own phrase
    _p(
        "TopOf",
        "[they are | those are | these are | it is | that is] (a | one) (stack | pile | tower)"
        " [of]",
        generate=False,
        speech=False,
    ),
    _p(
        "TopOf",
        f"[{_PART_SUBJECT}] [{_POSTURE}] [right | just | directly] (under | below | beneath"
        f" | underneath) {_OTHER}",
        generate=False,
        speech=False,
    ),
    _p(
        "NextTo",
        "(they | those | these | the two | both | that | which) [are] (touch | touching)"
        " [each other"
        " | one another]",
        generate=False,
        speech=False,
    ),
    # ---- counts
    _p(
        "Count",
        "there (is | are | were) (one | a single) (object | thing)",
        fixed={"nobjects": number(1)},
    ),
    _p(
        "Count",
        "there (are | is | were | should be | must be) {nobjects:Number} [+objects | things"
        " | items | of them | boxes | segments]",
    ),
    _p(
        "Count",
        "(i see | i count | i can see | you should see) {nobjects:Number}"
        " [objects | things | items | of them | boxes]",
        speech=False,
    ),
    _p("Count", "{nobjects:Number} (objects | things | items | boxes | of them)"),
    # an empty table: the answer to "is the table empty?" (read only after that question)
    _p(
        "Count",
        "((it | the table) is empty | there (is | are) (nothing | no objects) [on it | on the"
        " table | there] | nothing [is] on it | (it | the table) is (clear | bare))",
        fixed={"nobjects": number(0)},
        generate=False,
        speech=False,
    ),
    _p("Count", "no objects", fixed={"nobjects": number(0)}, user=False),
    # a count told from the robot's
    _p(
        "More",
        "[there (is | are)] {by:Number} more [objects | things | items | boxes | of them]"
        " | (you | you have) (missed | forgot | overlooked) {by:Number} [objects | things"
        " | items | boxes] | you are missing {by:Number} [objects | things | items | boxes]"
        " | {by:Number} too few",
        generate=False,
        speech=False,
    ),
    _p(
        "More",
        "(one | another | an extra | a) (is | was) missing | there is (another | an extra)"
        " [one | object | thing | box] | (you | you have) (missed | forgot | overlooked)"
        " (one | another | an object | a box | a thing) | you are missing (one | an object"
        " | a box | a thing)",
        fixed={"by": number(1)},
        generate=False,
        speech=False,
    ),
    _p(
        "Fewer",
        "{by:Number} (less | fewer) [objects | things | items | boxes]"
        " | [you counted] {by:Number} [object | thing | box | objects | things | boxes] too many",
        generate=False,
        speech=False,
    ),
    _p(
        "Count",
        "(they are | those are | these are) {nobjects:Number} (objects | things | items | boxes)",
        fixed={"of": Concept("Anaphora")},
        weight=0.5,
    ),
    # ---- feedback
    _p(
        "Yes",
        "(yes | yeah | correct | that is correct | that is right | right | yep | yup | sure"
        " | exactly | indeed | okay | ok | absolutely | of course | perfect | true | fine"
        " | good | great | affirmative | precisely"
        " | uhhuh | mhm | that is true | this is correct"
        " | it is correct | that is it | you are right | looks good | looks right"
        " | all good | yes please | please do | go ahead | do it | split it | that is fine"
        " | it is fine | sounds good | all correct | everything is correct | yes it is"
        " | it is | they are | that's right | that's correct | right you are)",
        generate=False,
    ),
    # a hedged or praising yes ("I think so", "well done")
    _p(
        "Yes",
        "((i | i'd) (think | guess | believe | suppose | say) so | think so | i would say so"
        " | well done | good job | nice | definitely)",
        generate=False,
        speech=False,
    ),
    _p(
        "No",
        "(no | nope | wrong | that is wrong | nah | incorrect | not really | not quite"
        " | negative | that is not right | that is not correct | not correct"
        " | that's wrong | you are wrong | not at all | no it is not | no they are not"
        " | they are not | it is not | no way)",
        generate=False,
    ),
    # idioms of agreement, and "right" / "fine" said of the answer
    _p(
        "Yes",
        "((you | you have) got it | got it | spot on | nailed it | you nailed it | bingo"
        " | [that | it | this | everything | all] sounds [+quite | really | totally | perfectly]"
        " (right | good | fine | correct | ok | okay | alright | all right)"
        " | (everything | all) (looks | seems | is) [+quite | really | totally | perfectly]"
        " (right | good | fine | correct | ok | okay | alright | all right)"
        " | [that is | it is | this is] [the] (right | correct) (segmentation | answer | number"
        " | count))",
        generate=False,
        speech=False,
    ),
    # nothing to correct is a yes ("nothing's wrong", "no mistakes"), and agreement
    _p(
        "Yes",
        "([there is] nothing [is] (wrong | missing | to (change | fix | correct)) | none [of them]"
        " [is | are] wrong | no (mistake | mistakes | problem | problems | error | errors"
        " | complaints) | i agree | agreed)",
        generate=False,
        speech=False,
    ),
    # an almost-right answer is not right
    _p(
        "No",
        "((almost | nearly) [right | correct | there] | not exactly [right | correct]"
        " | not entirely [right | correct] | not completely [right | correct]"
        " | (partly | partially) (right | correct))",
        generate=False,
        speech=False,
    ),
    _p("No", "(neither | none) [of them | of those | of the two]", generate=False, speech=False),
    # negation of what follows ("don't merge them", "not the green one", "not on top")
    _p(
        "Not",
        "(not | don't | do not | never | no need to | instead of | rather than)",
        generate=False,
        speech=False,
    ),
    # the two segments asked about are separate objects (the answer "no" to a merge question)
    _p(
        "Separate",
        "[they are | those are | these are | it is | they form | both are | are | is]"
        " [two | 2] [completely | totally | really] (separate | different | distinct"
        " | individual | independent) [objects | things | items | boxes | ones]",
        generate=False,
        speech=False,
    ),
    _p(
        "Separate",
        "(not | never) (the same | one | a single) [object | thing | item | box]"
        " | (keep them | they are) (apart | separate) | each is its own (object | thing)",
        generate=False,
        speech=False,
    ),
    # ---- actions
    # an object the person says is right as it is ("the green one is fine", "leave the
    # green one"): read as a refusal to change it
    _p(
        "Correct",
        "{object:Object} (is | looks | seems) [+quite | really | totally | perfectly]"
        " (fine | ok | okay | good | correct | right | alright | all right | one object"
        " | one thing | a single object | a single thing | okay as it is | fine as it is)"
        " | leave {object:Object} [alone | as it is | like that]",
        generate=False,
        weight=-0.1,
        speech=False,
    ),
    _p(
        "Correct",
        "[there is] nothing [is] wrong with {object:Object} | {object:Object} (has | shows)"
        " nothing wrong",
        generate=False,
        speech=False,
    ),
    # how an object looks is said of it, not of the robot's proposal ("the green one looks
    # fine", "it seems okay"): it wins over a bare "looks good" after the object
    _p(
        "Correct",
        "{object:Object} (looks | seems | appears) [+quite | really | totally | perfectly]"
        " (fine | ok | okay | good | correct | right | alright | all right)",
        generate=False,
        speech=False,
    ),
    _p(
        "Split",
        "(split | divide | separate | cut | segment | break up) {object:Object}"
        " [+into {nobjects:Number} [objects | parts | pieces | things]]",
    ),
    _p(
        "Split",
        "(split | divide | separate | cut | break up) {object:Object} in {nobjects:Number}"
        " [objects | parts | pieces | things]",
        generate=False,
        speech=False,
    ),
    _p(
        "Split",
        "{object:Object} (should be split | needs splitting | needs to be split"
        " | has to be split | must be split | is wrong | is not one object | is not right)",
        generate=False,
        speech=False,
    ),
    _p(
        "Split",
        "{object:Object} (is | contains | has | holds) [actually | really | in fact]"
        " {nobjects:Number}"
        " (objects | things | items | boxes) [in it]",
        generate=False,
        weight=0.5,
        speech=False,
    ),
    _p(
        "Split",
        "there (are | is | were | should be | must be) {nobjects:Number} [objects | things"
        " | items | boxes | pieces | parts] (in | inside | within) {object:Object}",
        generate=False,
        weight=0.5,
        speech=False,
    ),
    _p(
        "Split",
        "(it is | that is | this is | it has | it contains) {nobjects:Number}"
        " (objects | things | items | boxes) [in it | in there]",
        fixed={"object": Concept("Anaphora")},
        generate=False,
        weight=0.5,
    ),
    _p(
        "Merge",
        "(merge | join | combine | fuse) (the | both) [two] {color:Color}"
        " (ones | segments | objects | parts | boxes)",
        generate=False,
    ),
    _p(
        "Merge",
        "(the | both) [two] {color:Color} (ones | segments | objects | parts | boxes)"
        " (are one object | are the same object | belong together | are a single object)",
        generate=False,
        weight=0.5,
    ),
    _p(
        "Merge",
        "(merge | join | combine | fuse | unite | put together) {objects:Objects}",
        generate=False,
        speech=False,
    ),
    _p(
        "Merge",
        "(merge | join | combine | fuse | unite) (them | those | these | the two"
        " [segments] | both [of them] | it)",
        generate=False,
    ),
    _p(
        "Merge",
        "(they are | those are | these are | that is | it is | they form | both are"
        " | it's | are | is | form | are both | are all | make | makes | together (make | form)"
        " | forms) [both | all | together] [part of] (one | a single"
        " | the same | one single) [single] (object | thing | item | box | piece | block)",
        generate=False,
        weight=0.5,
    ),
    _p(
        "Merge",
        "(they are | those are | these are | are | is | it is) [both] (parts | pieces)"
        " of (one | a single | the same) [single] (object | thing | item | box)"
        " | (are | is) [both] [+the] same [one | thing] | belong (together | to the same"
        " (object | thing | box)) | go together",
        generate=False,
        speech=False,
    ),
    _p(
        "Merge",
        "[+the] same (object | thing | item | box) | one and the same",
        generate=False,
        speech=False,
    ),
    _p(
        "Merge",
        "put (them | those | these | both | it) together",
        generate=False,
        speech=False,
    ),
    _p(
        "Merge",
        "(they | those | these | both) (belong together | go together | are together)",
        generate=False,
    ),
    _p(
        "Explore",
        "(find out | figure it out | figure out | check | look) (yourself"
        " | by yourself | on your own | for yourself)",
        generate=False,
    ),
    _p(
        "Explore",
        "(i do not know | i don't know | no idea | not sure | i am not sure"
        " | you tell me | push it | try pushing | push them | dunno | i can't tell"
        " | i cannot tell | explore | you decide)",
        generate=False,
    ),
    # not knowing, and handing the question back
    _p(
        "Explore",
        "(beats me | no clue | not a clue | (i have | i've) no (idea | clue) | hard to (say | tell)"
        " | difficult to (say | tell) | [i] (can't | cannot) say | who knows"
        " | unsure | i am unsure | (check | check it | check them"
        " | check it out) | (have | take) a [closer] look | look closer | look again"
        " | investigate | find out | see for yourself | [you] figure it out | your call"
        " | up to you | it is up to you)",
        generate=False,
        speech=False,
    ),
    # ---- editing terms (self-corrections)
    _p(
        "Editing",
        "(i mean | sorry | rather | or rather | actually | no wait | wait"
        " | scratch that | i meant | correction)",
        generate=False,
    ),
    # ---- robot acts
    _p("CheckScene", "i think {scene:Count}", user=False),
    _p("CheckScene", "is this correct", user=False),
    _p("CheckEmpty", "i don't see any object — is the table empty", user=False),
    _p(
        "AskSplit",
        "[+so ,] should i split {object:Object} [+into {nobjects:Number} objects]",
        user=False,
    ),
    _p("AskRelation", "are the objects [+in {object:Object}] {relation:Relation}", user=False),
    _p("AskWhich", "which one do you mean , {a:Object} or {b:Object}", user=False),
    _p("AskMerge", "are {a:Object} and {b:Object} one object", user=False),
    _p("Hold", "okay , just wait a moment", user=False),
    _p("Thanks", "great , thank you", user=False),
    _p("Describe", "i see {scene:Count}", user=False),
    _p("Acknowledge", "okay", user=False),
    _p("NotUnderstood", "sorry , i did not understand —", user=False),
    _p("NotSeen", "sorry , i do not see {object:Object}", user=False),
    _p("AskMean", "i don't see {a:Object} — do you mean {object:Object}", user=False),
    _p("GiveUp", "sorry , i will leave it as it is", user=False),
)


# Alternatives (words joined by spaces, as :meth:`Grammar.to_jsgf` writes them) that the
# speech grammar leaves out: synonyms and homophones of a kept wording with the same meaning.
# In speech they only add confusions ("nope" beside "no", "right most" beside "rightmost",
# "that" beside "the"); typed input keeps them all. An entry drops the alternatives it equals,
# not every alternative holding its words: "that" (beside "the") goes, "that is correct" stays.
SPEECH_EXCLUDED: tuple[str, ...] = (
    "nope",
    "nah",
    "yeah",
    "yep",
    "yup",
    "mhm",
    "uhhuh",
    "ok",
    "gray",
    "centre",
    "violet",
    "divide",
    "separate",
    "cut",
    "left most",
    "right most",
    "front most",
    "back most",
    "this",
    "that",
    "this one",
    "that one",
    "this segment",
    "that segment",
    "this thing",
    "that thing",
    "this object",
    "that object",
    "this is",
    "split it",
    "do it",
    "please do",
    "the two [ segments ]",
)


class Grammar:
    """An indexed set of phrases.

    Args:
        phrases: the phrases, in order of preference for generation.
    """

    def __init__(self, phrases: Sequence[Phrase] = DOMAIN_PHRASES) -> None:
        self.phrases = tuple(phrases)
        for ph in self.phrases:
            if ph.kind not in ONTOLOGY:
                raise ConfigError(f"phrase {ph.pattern!r}: unknown concept type {ph.kind!r}")
            _ = ph.elems
        self._by_type: dict[str, tuple[Phrase, ...]] = {}

    def phrases_of(self, kind: str) -> tuple[Phrase, ...]:
        """Every phrase whose concept type is ``kind`` or inherits from it."""
        got = self._by_type.get(kind)
        if got is None:
            got = tuple(p for p in self.phrases if isa(p.kind, kind))
            self._by_type[kind] = got
        return got

    @cached_property
    def user_phrases(self) -> tuple[Phrase, ...]:
        """The phrases a person may say at top level."""
        return tuple(p for p in self.phrases if p.user)

    @cached_property
    def vocabulary(self) -> frozenset[str]:
        """Every word of every pattern (punctuation excluded)."""
        return self.words_of(self.phrases)

    def words_of(self, phrases: Iterable[Phrase]) -> frozenset[str]:
        """Every word of these phrases' patterns (punctuation excluded)."""
        words: set[str] = set()

        def walk(elems: Iterable[Elem]) -> None:
            for e in elems:
                if isinstance(e, Tok) and e.word not in PUNCTUATION:
                    words.add(e.word)
                elif isinstance(e, Alt):
                    for o in e.options:
                        walk(o)
                elif isinstance(e, Opt):
                    for o in e.body.options:
                        walk(o)

        for p in phrases:
            walk(p.elems)
        return frozenset(words)

    # ------------------------------------------------------------------ generation

    def generate(self, concept: Concept) -> list[str]:
        """The words (and punctuation tokens) that say ``concept``.

        Raises:
            ConfigError: no phrase of the grammar says this concept with these arguments.
        """
        args = dict(concept.args)
        for ph in self.phrases:
            if ph.kind != concept.kind or not ph.generate:
                continue
            if any(args.get(k) != v for k, v in ph.fixed.items()):
                continue
            free = set(args) - set(ph.fixed)
            if ph.required_slots <= free <= ph.all_slots:
                out = self._gen_seq(ph.elems, args)
                if out is not None:
                    return out
        raise ConfigError(f"the grammar has no phrase that says {concept}")

    def _gen_seq(
        self, elems: Sequence[Elem], args: Mapping[str, Concept | int]
    ) -> list[str] | None:
        out: list[str] = []
        for e in elems:
            if isinstance(e, Tok):
                out.append(e.word)
            elif isinstance(e, Slot):
                val = args.get(e.name)
                if not isinstance(val, Concept):
                    return None
                out.extend(self.generate(val))
            elif isinstance(e, Alt):
                got = self._gen_alt(e, args)
                if got is None:
                    return None
                out.extend(got)
            else:
                names = {s.name for s, _ in _slots([e])}
                if names:
                    if names <= set(args):
                        got = self._gen_alt(e.body, args)
                        if got is None:
                            return None
                        out.extend(got)
                elif e.say:
                    got = self._gen_alt(e.body, args)
                    if got is not None:
                        out.extend(got)
        return out

    def _gen_alt(self, alt: Alt, args: Mapping[str, Concept | int]) -> list[str] | None:
        for option in alt.options:
            names = {s.name for s, _ in _slots(option)}
            if names <= set(args):
                got = self._gen_seq(option, args)
                if got is not None:
                    return got
        return None

    # ------------------------------------------------------------------ JSGF

    def to_jsgf(
        self,
        known_words: Iterable[str] | None = None,
        name: str = "interseg",
        max_alternatives: int | None = None,
        kinds: Iterable[str] | None = None,
        exclude: Iterable[str] = (),
        others_weight: float | None = None,
    ) -> str:
        """The user phrases as a JSGF grammar for speech recognition.

        The public rule ``<utterance>`` is an optional yes / no followed by one phrase (or a
        yes / no alone): the shape of nearly every answer, and a small enough search graph
        for real-time decoding. Typed input is not limited this way.

        Args:
            known_words: the recogniser's dictionary; words outside it (digits, rare
                spellings) are left out of the grammar. None keeps every alphabetic word.
            name: the grammar name.
            max_alternatives: keep only the first alternatives of each choice in a phrase
                (the common wordings come first): a smaller search graph is faster and
                confuses fewer similar words. None keeps all.
            kinds: keep only the content phrases whose concept type is or inherits from one
                of these (the answers expected in a dialog state); yes / no stay. None keeps
                every content phrase.
            exclude: alternatives (their words joined by spaces, e.g. ``"split it"``;
                a single word drops the alternatives that are that word) left out of the
                speech grammar: synonyms and homophones of a kept wording ("nope" beside
                "no", "right most" beside "rightmost") that the recogniser confuses with it
                for no gain in meaning.
            others_weight: with ``kinds``, keep the other content phrases too, each
                weighted by this against 1 for an expected one: the answers expected in
                the dialog state are preferred, an unexpected one can still be heard.
                None leaves the others out.
        """
        known = set(known_words) if known_words is not None else None
        dropped = frozenset(exclude)

        def ok(word: str) -> bool:
            if word in PUNCTUATION or not re.fullmatch(r"[a-z']+", word):
                return False
            return known is None or word in known

        used_types: set[str] = set()

        def ex_seq(elems: Sequence[Elem]) -> str | None:
            parts: list[str] = []
            for e in elems:
                if isinstance(e, Tok):
                    if e.word in PUNCTUATION:
                        continue
                    if not ok(e.word):
                        return None
                    parts.append(e.word)
                elif isinstance(e, Slot):
                    used_types.add(e.type)
                    parts.append(f"<{e.type.lower()}>")
                elif isinstance(e, Alt):
                    got = ex_alt(e)
                    if got is None:
                        return None
                    parts.append(got)
                else:
                    got = ex_alt(e.body)
                    if got is not None:
                        parts.append(f"[ {got} ]")
            return " ".join(parts) if parts else None

        def ex_alt(alt: Alt) -> str | None:
            opts = [s for s in (ex_seq(o) for o in alt.options) if s and s not in dropped]
            if max_alternatives is not None:
                opts = opts[:max_alternatives]
            if not opts:
                return None
            return opts[0] if len(opts) == 1 else "( " + " | ".join(opts) + " )"

        def alts_of(phrases: Iterable[Phrase]) -> list[str]:
            out: list[str] = []
            for p in phrases:
                got = ex_seq(p.elems)
                if got and got not in out:
                    out.append(got)
            return out

        wanted = tuple(kinds) if kinds is not None else None
        spoken = [p for p in self.user_phrases if p.speech]
        contents = [p for p in spoken if not isa(p.kind, "Feedback") and p.kind != "Editing"]
        content = alts_of(
            p for p in contents if wanted is None or any(isa(p.kind, k) for k in wanted)
        )
        content_rule = " | ".join(content)
        if wanted is not None and others_weight is not None:
            others = [a for a in alts_of(contents) if a not in content]
            content_rule = " | ".join(
                [f"/1/ {a}" for a in content] + [f"/{others_weight:g}/ {a}" for a in others]
            )
            content += others
        feedback = alts_of(p for p in spoken if isa(p.kind, "Feedback"))
        top = "<feedback> | [ <feedback> ] <content>" if content else "<feedback>"
        rules = [
            f"public <utterance> = {top} ;",
            *([f"<content> = {content_rule} ;"] if content else []),
            f"<feedback> = {' | '.join(feedback)} ;",
        ]
        done: set[str] = set()
        while used_types - done:
            t = sorted(used_types - done)[0]
            done.add(t)
            body = alts_of(p for p in self.phrases_of(t) if p.speech)
            rules.append(f"<{t.lower()}> = {' | '.join(body) if body else '<VOID>'} ;")
        return f"#JSGF V1.0;\ngrammar {name};\n" + "\n".join(rules) + "\n"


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

    Lower case, punctuation dropped, contractions expanded ("that's" → "that is"), cut-off
    words ("gr-") dropped.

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
        out.extend(_CONTRACTIONS.get(w, w).split())
    return out


def say_number(n: int) -> Concept:
    """The ``Number`` concept for ``n`` (vocalizer helper)."""
    return number(n)


DEFAULT_GRAMMAR = Grammar()
