"""The interpreter's word classes: words it skips, drops or reads as changing a meaning."""

from __future__ import annotations

# Words skipped without cost: discourse markers and politeness.
FREE_WORDS = frozenset(
    {
        "well",
        "so",
        "like",
        "just",
        "please",
        "then",
        "and",
        "but",
        "hey",
        "robot",
        "now",
        "think",
        "guess",
        "believe",
        "i",
        "me",
        "really",
        "see",
        "look",
        "oh",
        "thanks",
        "thank",
        "you",
        "hmm",
        "maybe",
        "probably",
        "anyway",
        "okay so",
        "um",
        "alright",
        "would",
        "say",
        "surely",
        "very",
        "much",
        # clause links before a reason or a description of what was just named ("the left
        # one, because it is two boxes", "the yellow one, where one sits on the other")
        "because",
        "since",
        "where",
        "which",
        "whereas",
    }
)
# Restrictive adverbs: "only two", "just the yellow one", "exactly one object" say the same
# as the phrase they modify, so they are left out when a word follows them ("exactly" alone
# is a yes).
RESTRICTIVE = frozenset({"only", "just", "exactly", "merely", "simply", "solely"})
# Intensifiers and hedges before a phrase ("is still two objects", "definitely not one
# object", "probably three") leave its meaning as it is; alone they are left to the grammar
# ("definitely" is a yes, "maybe" is not understood).
INTENSIFIERS = frozenset(
    {
        "still",
        "definitely",
        "certainly",
        "clearly",
        "obviously",
        "surely",
        "basically",
        "honestly",
        "probably",
        "perhaps",
        "maybe",
        "totally",
        "completely",
        "literally",
        "also",
        "really",
        "actually",
    }
)
# Hedges that leave what follows open ("maybe three", "perhaps the left one"): the person is
# not sure, so nothing is changed on their word ("probably", "I think" assert).
DOUBT = frozenset({"maybe", "perhaps", "possibly", "roughly", "approximately"})
# Words of not knowing in a phrase that hands the question back ("I'm not sure", "no idea",
# "I can't tell"): beside a claim they leave it open.
NOT_KNOWING = frozenset(
    {"know", "sure", "unsure", "idea", "clue", "tell", "say", "knows", "dunno", "beats"}
)
# Verbs of posture before a relation ("they are standing side by side", "one sits on the
# other") say no more than "is": left out when a word follows them.
POSTURE = frozenset(
    {
        "stand",
        "stands",
        "standing",
        "sit",
        "sits",
        "sitting",
        "lie",
        "lies",
        "lying",
        "rest",
        "rests",
        "resting",
        "placed",
        "positioned",
        "located",
        "set",
        "balanced",
        "perched",
    }
)
DROPPED_BEFORE_A_WORD = RESTRICTIVE | INTENSIFIERS | POSTURE
# After "not" these are the denial ("not really", "not exactly, there are four"), kept.
KEPT_AFTER_NOT = frozenset({"really", "exactly", "quite", "entirely", "completely", "totally"})
# Modal and request frames before an action ("you should split it", "you need to merge them",
# "can you check", "go ahead and split it", "I want you to push it") ask for the action and
# say no more than it: their words are left out when the frame ends in an action verb.
MODAL_FRAME = frozenset(
    {
        "should",
        "need",
        "needs",
        "have",
        "has",
        "must",
        "can",
        "could",
        "will",
        "would",
        "want",
        "go",
        "try",
        "let",
        "gotta",
        "ought",
        "ahead",
        "to",
        "and",
        "better",
        "had",
        "may",
        "might",
    }
)
# words a frame may hold that are kept ("you", "me", "please" are free; "not" negates the verb)
FRAME_PASS = frozenset({"you", "me", "us", "please", "not", "don't", "just", "i", "we"})
ACTION_VERBS = frozenset(
    {
        "split",
        "divide",
        "separate",
        "cut",
        "break",
        "segment",
        "merge",
        "join",
        "combine",
        "fuse",
        "unite",
        "put",
        "check",
        "explore",
        "push",
        "figure",
        "find",
        "investigate",
        "leave",
        "keep",
    }
)
# Hedges of two words, dropped together ("it is kind of two objects"), and postures of two
# words before a relation ("they are lined up one behind the other").
HEDGE_PAIRS = frozenset({("kind", "of"), ("sort", "of"), ("lined", "up"), ("set", "up")})
# Time adverbials of two words ("you got it right this time") say nothing of the scene.
TIME_PAIRS = frozenset({("this", "time"), ("that", "time"), ("now", "then")})
# Closed-class words: unparsed, they do not make an answer partly understood; any other
# unparsed word between two phrases stops the later one from correcting the earlier
# ("the red one is a cup and the blue one is a box" names two objects, not a correction).
FUNCTION_WORDS = frozenset(
    {
        "the",
        "a",
        "an",
        "is",
        "are",
        "was",
        "were",
        "be",
        "been",
        "of",
        "on",
        "in",
        "into",
        "to",
        "at",
        "it",
        "that",
        "this",
        "these",
        "those",
        "they",
        "them",
        "there",
        "here",
        "with",
        "for",
        "by",
        "as",
        "do",
        "does",
        "one",
        "ones",
        "segment",
        "segments",
        "object",
        "objects",
        "thing",
        "things",
        "table",
        "piece",
        "pieces",
        "part",
        "parts",
        "box",
        "boxes",
        "item",
        "items",
        "bit",
        "bits",
    }
)
# Words that change what an answer means where they stand (polarity, contrast). One left
# unparsed leaves the answer only partly understood (see :attr:`Interpretation.reversing`).
REVERSING = frozenset(
    {
        "not",
        "no",
        "never",
        "nor",
        "neither",
        "none",
        "without",
        "except",
        "unless",
        "separate",
        "separately",
        "apart",
        "different",
        "distinct",
        "wrong",
        "incorrect",
        "don't",
        "didn't",
        "can't",
        "cannot",
        "won't",
        "wouldn't",
        "shouldn't",
        "nothing",
        "other",
        "another",
        "more",
        "less",
        "fewer",
        "than",
        "plus",
        "minus",
        "times",
    }
)
# "one" is a pronoun, not the number, after these words ("the one on the left", "the other
# one") and before these ("one is on the other", "one of them", "one sitting on …").
PRONOUN_BEFORE = frozenset(
    {"the", "this", "that", "which", "other", "each", "another", "every", "wrong", "single"}
)
PRONOUN_AFTER = frozenset(
    {
        "is",
        "was",
        "of",
        "sits",
        "sitting",
        "rests",
        "resting",
        "lies",
        "lying",
        "stands",
        "standing",
        "on",
        "in",
        "behind",
        "next",
        "beside",
        "above",
        "to",
        "at",
        "that",
        "which",
        "placed",
        "stacked",
        "box",
        "part",
        "piece",
    }
)
# Subjects that open a clause of their own: a "no, they're not" before one does not negate it.
CLAUSE_SUBJECTS = frozenset({"there", "it", "they", "i", "we", "you"})
# Words of distinctness between a number and what it counts ("two separate boxes", "three
# different objects") say no more than the count: left out there (elsewhere they reverse).
DISTINCT = frozenset({"separate", "distinct", "different", "individual", "independent"})
NUMBERS = frozenset(
    {"two", "three", "four", "five", "six", "seven", "eight", "nine", "ten"}
    | {str(n) for n in range(2, 11)}
)
COUNT_NOUNS = frozenset(
    {"objects", "things", "items", "boxes", "pieces", "parts", "segments", "blocks", "ones"}
)
SINGULAR_NOUNS = frozenset({"object", "thing", "item", "box", "piece", "part", "segment", "block"})
# What a restrictive adverb after it restricts ("one object only", "two only").
COUNTED = NUMBERS | COUNT_NOUNS | SINGULAR_NOUNS | {"one"}
# Nouns of how an object looks, not what it is ("two colours", "different labels"): a
# number before them counts no objects, so the phrase is left out ("it's one object with
# two colours", "it just has two colours").
ATTRIBUTE_NOUNS = frozenset(
    {
        "colour",
        "colours",
        "shade",
        "shades",
        "tone",
        "tones",
        "pattern",
        "patterns",
        "label",
        "labels",
        "stripe",
        "stripes",
        "texture",
        "textures",
        "print",
        "prints",
    }
)
# What may stand before such a noun in the phrase left out with it: a quantifier, a verb of
# having or a preposition, the pronoun it is said of, and "the same" ("they are the same
# colour" says nothing of being one object).
ATTRIBUTE_LEAD = frozenset(
    NUMBERS
    | {"one", "a", "an", "different", "several", "multiple", "many", "both", "its", "their"}
    | {"has", "have", "got", "with", "in", "of", "it", "they", "that", "this", "just", "only"}
    | {"the", "same", "similar", "matching"}
)

#: Words after a number that make it relative to another count ("one more", "two fewer",
#: "one missing", "one extra", "one too many"): the number is never a count of its own.
COMPARATIVES = frozenset({"more", "less", "fewer", "missing", "extra", "too"})
