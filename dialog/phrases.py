"""The domain phrases: every wording the interpreter parses and the vocalizer says.

Why one module of this size: it is data, one table of phrases that the interpreter, the
vocalizer and the speech grammar all read; split by concept, a wording's alternatives and the
phrases that compete with it (a place word that is also a yes) would sit in different files.
"""

from __future__ import annotations

from dialog.concepts import ORDINAL_PLACES, Concept, number
from dialog.patterns import Phrase


def _p(kind: str, pattern: str, **kw: object) -> Phrase:
    return Phrase(kind, pattern, **kw)  # type: ignore[arg-type]


_NUMBER_WORDS = ("one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")
_TEENS = (
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
)
_TENS = ("twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety")
#: The largest count the robot can say (an over-segmented cluttered scene has tens of segments).
MAX_SAID_NUMBER = 99


def _in_words(n: int) -> str:
    """``n`` (11 ≤ n ≤ 99) in words: "seventeen", "twenty one"."""
    if n < 20:
        return _TEENS[n - 11]
    tens, unit = divmod(n, 10)
    return _TENS[tens - 2] + (f" {_NUMBER_WORDS[unit - 1]}" if unit else "")


_BETWEEN = " ".join(f"[, {{{k}:Object}}]" for k in "cdefgh")
_OBJ_HEAD = "segment | one | object | thing | box | part | item | piece | objects | ones"

# Relation phrases: the part that is the subject ("one", "one of them", "the smaller one"),
# how it is placed ("is", "sits", "is resting", "stacked") and the other part.
# The parts of a segment as the person tells them apart ("the small one", "the left box").
_PART_WORD = (
    "smaller | bigger | little | big | upper | top | lower | small | large | larger | bottom"
    " | left | right | leftmost | rightmost | first | second | front | back | higher | taller"
    " | shorter"
)
# What a part of an object is called ("the lid of it", "the handle of the other one").
_PART_NOUN = (
    "lid | cap | top | handle | base | bottom | label | cover | part | piece | bit | end"
    " | stand | rim | knob | spout | sticker | wrapper | side"
)
_PART_HEAD = "one | box | object | thing | part | piece | block"
# What a person calls an object they see ("the box is sitting on the can").
_THING = "can | cup | mug | bottle | bowl | jar | tin | glass | carton | packet | box | ball | lid"
_PART_SUBJECT = (
    f"one [of them | box | object | thing | part | piece | block]"
    f" | the ({_PART_WORD}) ({_PART_HEAD})"
    f" | the ({_PART_HEAD}) (on | at | to) the ({_PART_WORD}) [side] | (the | a) ({_THING})"
)
_POSTURE = "is | are | sits | rests | lies | stands | was | leans | leaning | touches"
_PLACED = "sitting | resting | lying | standing | placed | stacked | piled | put | set | located"
_OTHER = (
    "(each other | one another | the other [one | box | object | thing | part | piece]"
    f" | the ({_PART_WORD}) ({_PART_HEAD}) | another [one | box | object] | it | them"
    f" | (the | a) ({_THING}) | {{b:Object}})"  # b: a segment named ("… on the blue one")
)


def _ordinal_objects() -> list[Phrase]:
    """The phrases of a segment named by its order from the left or the right (before the
    plain place phrase, so the vocalizer says the ordinal around the colour)."""
    out: list[Phrase] = []
    typed, quiet = {"generate": False, "speech": False}, {"speech": False}
    for kind, name in ORDINAL_PLACES.items():
        o, _, side = name.partition(" from the ")
        for pattern, kw in (
            (f"{o} {{color:Color}} [+{_OBJ_HEAD}] from the {side} [side | end]", {}),
            (f"{{color:Color}} ({_OBJ_HEAD}) [that is | which is] {o} from the {side}", typed),
            (f"{o} (one | segment | object | thing | box) from the {side} [side | end]", quiet),
        ):
            fixed = {"place": Concept(kind)}
            out.append(_p("Object", f"[+the | this | that] {pattern}", fixed=fixed, **kw))
    return out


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
    _p("First", "(first | former)", weight=-0.1, generate=False, speech=False),
    _p("Second", "(second | latter)", weight=-0.1, generate=False, speech=False),
    *(_p(k, k.lower(), weight=-0.1, generate=False, speech=False) for k in ("Third", "Fourth")),
    _p("Last", "(last | final)", weight=-0.1, generate=False, speech=False),
    _p("OnTop", "(upper | top)", weight=-0.1, speech=False),
    _p("Biggest", "(biggest | largest | big | large | bigger | larger)", weight=-0.1),
    _p("Smallest", "(smallest | small | little | smaller | tiny)", weight=-0.1),
    # ---- numbers
    *(
        _p("Number", f"({w} | {i + 1})", fixed={"value": i + 1})
        for i, w in enumerate(_NUMBER_WORDS)
    ),
    # counts above ten: said by the robot and understood typed, not in the speech grammar
    *(
        _p("Number", f"({_in_words(n)} | {n})", fixed={"value": n}, speech=False)
        for n in range(11, MAX_SAID_NUMBER + 1)
    ),
    _p("Number", "a single", fixed={"value": 1}, generate=False, speech=False),
    _p("Number", "a pair [of]", fixed={"value": 2}, generate=False, speech=False),
    # ---- objects
    _p(
        "Object", f"[+the | this | that] {{size:Size}} {{color:Color}} [+{_OBJ_HEAD}]", speech=False
    ),
    # "the second blue one from the left", typed also "the blue one second from the left"
    *_ordinal_objects(),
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
        "(that | this) (one | segment | object | thing) (on | to | at | in) the {place:Place}"
        " [side]",
        generate=False,
        speech=False,
    ),
    # a relative clause of place ("the one that's on the left", "the green ones which are
    # sitting on the right"): the place, not an object beside a landmark
    _p(
        "Object",
        "(the | that | this) [{color:Color}] (one | segment | object | thing | box | ones)"
        f" (that | which) (is | are) [{_POSTURE}] [{_PLACED}] [over | out | off]"
        " (on | to | at | in) the {place:Place} [side]",
        generate=False,
        speech=False,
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
        f" | the other (one | segment | object | thing | box) [(on | to | at | in)] [the]"
        f" {{place:Place}} [+{_OBJ_HEAD} | side]",
        generate=False,
        speech=False,
    ),
    _p("Object", f"[+the | this | that] {{size:Size}} [+{_OBJ_HEAD}]"),
    # "no, the other one" to "should I split X?": the segment besides X
    _p(
        "Other",
        "the other (one | segment | object | thing | box)",
        generate=False,
        speech=False,
    ),
    _p(
        "Anaphora",
        "(it | that one | this one | that | this | the segment | this segment | that segment"
        " | the thing | that thing | this thing | the object | this object | that object)",
    ),
    _p("Anaphora", "(the objects | them | those | these | they | those two | these two)"),
    _p("Anaphora", "both of (them | those | these)", generate=False, speech=False),
    _p("Objects", "{a:Object} and {b:Object}", speech=False),
    # three said together: one group ("A, B and C" with its comma lost: dialog.refs.coordinate)
    _p("Objects", "{a:Object} and {b:Object} and {c:Object}", generate=False, speech=False),
    # "merge the red one with the blue one", "no, the red with the yellow"
    _p("Objects", "{a:Object} [together] with {b:Object}", generate=False, speech=False),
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
        f" | to the (left | right) of | at the side of | against | touching | adjacent to)"
        f" {_OTHER}",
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
    # "no, one is behind", "one is further back": the other part is the one asked about
    _p(
        "InFrontOf",
        "one [is] (behind | further (back | in front))",
        generate=False,
        speech=False,
    ),
    _p("NextTo", "(beside | alongside | adjacent)", generate=False, speech=False),
    _p(
        "NextTo",
        "[they are | those are | these are | it is] [all] (in a row | in one row"
        " | in a single row)",
        generate=False,
        speech=False,
    ),
    # "a box with another (box) on it / on top": one part told by the other
    _p(
        "TopOf",
        f"[it is | that is | this is] (a | one) ({_PART_HEAD}) with (another | a second | one more"
        f" | a | a smaller | a bigger) [{_PART_HEAD}] [{_PLACED}] (on (it | top [of it]) | above it"
        " | under it | below it | underneath it | beneath it | atop it)",
        generate=False,
        speech=False,
    ),
    _p(
        "NextTo",
        f"[it is | that is | this is] (a | one) ({_PART_HEAD}) with (another | a second | one more"
        f" | a | a smaller | a bigger) [{_PART_HEAD}] [{_PLACED}] (next to | beside | behind"
        " | in front of) it",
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
    # an enumeration counts what it names ("one green and one yellow", "a red one, a blue one
    # and a green one")
    _p(
        "Count",
        "(one | a) {a:Object} and (one | a) {b:Object}",
        fixed={"nobjects": number(2)},
        generate=False,
        speech=False,
    ),
    _p(
        "Count",
        "(one | a) {a:Object} [and] (one | a) {b:Object} and (one | a) {c:Object}",
        fixed={"nobjects": number(3)},
        generate=False,
        speech=False,
    ),
    # a total said as a conclusion ("…, so three", "that makes four", "three in total")
    _p(
        "Count",
        "(so | that makes | which makes | making | makes) {nobjects:Number} [+objects | things"
        " | items | boxes] [in total | altogether | overall]"
        " | {nobjects:Number} [objects | things | items | boxes] (in total | altogether | overall)",
        generate=False,
        speech=False,
    ),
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
        " [than (that | this | you said | you think | you counted | you see)]"
        " | (you | you have) (missed | forgot | overlooked) {by:Number} [objects | things"
        " | items | boxes] | you are missing {by:Number} [objects | things | items | boxes]"
        " | {by:Number} too few"
        # "there's still one missing", "two (objects) are missing", "one missing"
        " | [there (is | are)] {by:Number} [object | objects | thing | things | item | items"
        " | box | boxes] [(is | are | was | were)] missing",
        generate=False,
        speech=False,
    ),
    _p(
        "More",
        "(one | another | an extra | a) (is | was) missing | [there is] (another | an extra)"
        " (one | object | thing | box) | there is (another | an extra) | (you | you have)"
        " (missed | forgot | overlooked) (one | another | an object | a box | a thing)"
        " | you are missing (one | an object | a box | a thing)",
        fixed={"by": number(1)},
        generate=False,
        speech=False,
    ),
    _p(
        "Fewer",
        "{by:Number} (less | fewer) [objects | things | items | boxes]"
        " [than (that | this | you said | you think | you counted | you see)]"
        " | [you counted] {by:Number} [object | thing | box | objects | things | boxes] too many"
        # "one extra", "you have one extra (segment)": the robot counted that many too many
        " | [you (have | counted | see | said)] {by:Number} extra [object | thing | box | objects"
        " | things | boxes | segment | segments | one | ones]",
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
    # the robot picked the wrong segment: a no, and the segment meant may follow
    _p(
        "No",
        "[that is | it is | you have | you got | you picked] [the] wrong (one | segment | object"
        " | thing | box)",
        generate=False,
        speech=False,
    ),
    # a count said to be beside the robot's ("there are more than that"): a no; the count
    # meant may follow
    _p(
        "No",
        "[there (are | is)] (more | fewer | less) than (that | this | two | you (said | think"
        " | see | counted))",
        generate=False,
        speech=False,
    ),
    # idioms of agreement, and "right" / "fine" said of the answer
    _p(
        "Yes",
        "((you | you have) got it [right | correct] | got it [right | correct] | spot on"
        " | nailed it | you nailed it | bingo"
        " | [that | it | this | everything | all] sounds [+quite | really | totally | perfectly]"
        " (right | good | fine | correct | ok | okay | alright | all right)"
        " | (looks | seems | appears) [+quite | really | totally | perfectly]"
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
        " [is | are] (wrong | missing) | no (mistake | mistakes | problem | problems | error"
        " | errors | complaints) | i agree | agreed)",
        generate=False,
        speech=False,
    ),
    # an almost-right answer is not right
    _p(
        "No",
        "((almost | nearly) [right | correct | there] | not exactly [right | correct]"
        " | not (entirely | completely | totally) [right | correct]"
        " | (partly | partially) (right | correct))",
        generate=False,
        speech=False,
    ),
    _p("No", "(neither | none) [of them | of those | of the two]", generate=False, speech=False),
    # negation of what follows ("don't merge them", "not the green one", "not on top")
    _p(
        "Not",
        "(not | don't | do not | never | no need [to] | there is no need [to] | instead of"
        " | rather than)",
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
        " | (keep them | they are) (apart | separate)"
        " | each (is | one is) (its | it is) own (object | thing | item | box)"
        " | (each | they) (is | are) (its | it is | their) own (object | thing | item | box"
        " | objects | things | items | boxes)"
        " | each [one] (stands | is) on its own",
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
        "(split | divide | separate | cut | break up) {object:Object} (in {nobjects:Number}"
        " [objects | parts | pieces | things] | in half | (along | down | through) the middle"
        " | vertically | horizontally | lengthwise)",  # how to cut it: the split, in two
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
        "{object:Object} (is | contains | has | holds | should be | must be | ought to be"
        " | has to be | needs to be) [actually | really | in fact]"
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
        "[they | those | these | the two | both | it] [should | must | can | need to | needs to"
        " | have to | has to | ought to] be (merged | joined | combined | put together)"
        " [together | into one]",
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
        speech=False,
    ),
    # the same said with its subject, for speech: a bare "are one object" lets the
    # recogniser hear "they are one object" as "right, are one object"
    _p(
        "Merge",
        "(they are | those are | these are | that is | it is | they form | both are)"
        " [both | all | together] [part of] (one | a single | the same | one single) [single]"
        " (object | thing | item | box | piece | block)",
        generate=False,
        weight=0.5,
    ),
    _p(
        "Merge",
        "(they are | those are | these are | are | is | it is) [both] (parts | pieces)"
        " of (one | a single | the same) [single] (object | thing | item | box)"
        " | (are | is) [both] [+the] same [one | thing] | are [both | all] one"
        " | belong (together | to the same"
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
    # one segment said to be a part of the other ("the blue bit is just the lid of it"):
    # one object; the other named only by a pronoun (a colour named there is another segment)
    _p(
        "Merge",
        f"(is | are) (the | a | an) ({_PART_NOUN}) of (it | that | this | them"
        " | the other [one | segment | part | bit] | the same (object | thing))",
        generate=False,
        speech=False,
    ),
    # one of the pair said to belong with the other ("the red one belongs with the green")
    _p(
        "Merge",
        "{a:Object} (belongs | goes) [together] with {b:Object} | {a:Object} is"
        " (attached | stuck | joined) to {b:Object}",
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
        " | up to you | it is up to you"
        " | [you] (choose | pick | decide) [one | yourself | for yourself]"
        " | either [one | of them | is fine | will do | works | way]"
        " | (look | check) [more] (closely | carefully | closer) [yourself]"
        " | [you] figure (that | this | it) out [yourself | by yourself | on your own])",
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
    # up to eight candidates: the first (a), those between (c … h), the last (b)
    _p("AskWhich", f"which one do you mean , {{a:Object}} {_BETWEEN} or {{b:Object}}", user=False),
    _p("AskMerge", "are {a:Object} and {b:Object} one object", user=False),
    _p("Hold", "okay , just wait a moment", user=False),
    _p("Thanks", "great , thank you", user=False),
    _p("Describe", "i see {scene:Count}", user=False),
    _p("Acknowledge", "okay", user=False),
    _p("NotUnderstood", "sorry , i did not understand", user=False),
    _p("NotSeen", "sorry , i do not see {object:Object}", user=False),
    _p("AskMean", "i don't see {a:Object} — do you mean {object:Object}", user=False),
    _p("AskWhichOf", "i don't see {a:Object} — which one do you mean", user=False),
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
