"""The words the grammar knows, as a phrase table: word sequences -> the items the clause rules read.

Tables are written as data (directions by family and form, verbs by what they do, hedges by size, praise,
refusals with their reason) and expanded once at import into `PHRASES`, a dict from word tuples to items.
A pattern word `?det` stands for an optional determiner (the, your, my, our), `?it` for an optional object
pronoun (it, them, this, that). docs/language.md lists what each table means.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

from lerobot_orpa.core.feedback import DIRECTIONS

# Item kinds. A direction word (DIR) carries its family and form; cues (COPULA, MODAL, TOO, ...) set the polarity
# of the directions in their clause; the rest carry a size, an arm, praise or a reason to refuse.
DIR, VERB, CTX = "dir", "verb", "ctx"
COPULA, MODAL, TOO, OVER, MORE, LESS, NOT, SO, ENOUGH, KEEP = (
    "copula", "modal", "too", "over", "more", "less", "not", "so", "enough", "keep"
)  # fmt: skip
HEDGE, SIZE, UNITLESS, ARM, PRAISE, NEARLY, BLOCK, SEP, SUBJECT, OBJECT, ORDINAL, PREP, UNKNOWN = (
    "hedge", "size", "unitless", "arm", "praise", "nearly", "block", "sep", "subject", "object", "ordinal", "prep",
    "unknown",
)  # fmt: skip
# Direction forms: an adjective describes a state ("high"), a comparative or an adverb asks for a motion
# ("higher", "up", "to the left"), a locative says where ("left of", "above") and needs a copula or a verb to
# say which; verb forms carry a direction of their own ("raise", "lowered").
ADJ, COMP, ADV, LOC, BASE, PAST, ING, THIRD = "adj", "comp", "adv", "loc", "base", "past", "ing", "third"


@dataclass(frozen=True, slots=True)
class Item:
    """One unit of meaning; `word` is the text it came from, for the reason a reading gives."""

    kind: str
    value: object = None
    form: str = ""
    word: str = ""
    flags: frozenset = frozenset()


# Families: a direction word names one; `FAMILY_TOKEN` is the word describing it as an error (a request for it
# corrects the opposite word, core.feedback.OPPOSITE: asking for "up" says the error is `too_low`).
FAMILY_TOKEN = {
    "left": "too_left",
    "right": "too_right",
    "far": "too_far",
    "close": "too_close",
    "high": "too_high",
    "low": "too_low",
    "cw": "too_cw",
    "ccw": "too_ccw",
    "pitch_up": "tilted_up",
    "pitch_down": "tilted_down",
}
assert set(FAMILY_TOKEN.values()) == set(DIRECTIONS)
VERTICAL = {"high": "pitch_up", "low": "pitch_down"}  # what up / down mean next to a pitch word ("tilt it up")
SAID = {  # how a reading names the motion asked for
    "left": "left",
    "right": "right",
    "far": "away from the operator",
    "close": "towards the operator",
    "high": "up",
    "low": "down",
    "cw": "clockwise",
    "ccw": "counterclockwise",
    "pitch_up": "tilting up",
    "pitch_down": "tilting down",
}

DETERMINERS = ("the", "your", "my", "our")
OBJECT_PRONOUNS = ("it", "them", "this", "that")

# Flags on direction words.
WEAK = "weak"  # "close" / "far" alone: "you're close" is nearly there, not a direction; needs too / a bit / to me
INTENSIFIER = "intensifier"  # "far" / "further" / "closer" before another direction: "too far left", "further up"
BACK = "back"  # "back": towards the operator, but "go back" / "put it back" / "back to" return somewhere
DROP = "drop"  # "drop": down, but "drop it" / "drop the cube" alone can mean let go
NEEDS_ANCHOR = "needs_anchor"  # "closer" / "further" alone: closer to what? ("closer to me" is a direction)
RELATIVE = "relative"  # may take an object ("closer to the cube"), which is no direction in the operator's frame
BARE_RIGHT = "bare_right"  # the word "right" alone: the direction, or "correct"

DIRECTION_PHRASES: dict[str, dict[str, tuple[str, ...]]] = {
    "left": {
        ADV: ("left", "leftward", "leftwards", "to ?det left", "towards ?det left", "toward ?det left",
              "to ?det left side", "to ?det left hand side", "towards ?det left side"),
        LOC: ("left of", "to ?det left of", "on ?det left", "on ?det left of", "on ?det left side",
              "on ?det left side of", "on ?det left hand side", "at ?det left"),
    },
    "right": {
        ADV: ("right", "rightward", "rightwards", "to ?det right", "towards ?det right", "toward ?det right",
              "to ?det right side", "to ?det right hand side", "towards ?det right side"),
        LOC: ("right of", "to ?det right of", "on ?det right", "on ?det right of", "on ?det right side",
              "on ?det right side of", "on ?det right hand side", "at ?det right"),
    },
    "far": {
        ADJ: ("far away", "far from me", "far from us", "far away from me"),
        COMP: ("farther away", "further away", "farther from me", "further from me", "further away from me",
               "farther away from me"),
        ADV: ("away", "away from me", "away from us", "forward", "forwards", "to ?det back", "towards ?det back",
              "toward ?det back", "to ?det far side", "towards ?det far side"),
        LOC: ("behind", "at ?det back", "in back of", "at ?det far side"),
    },
    "close": {
        ADJ: ("close to me", "close to us", "near me", "near to me", "near us"),
        COMP: ("closer to me", "closer to us", "nearer to me", "nearer me", "closer towards me", "closer toward me",
               "nearer to us"),
        ADV: ("towards me", "toward me", "towards us", "toward us", "backward", "backwards",
              "back towards me", "back toward me", "back to me", "to ?det front", "towards ?det front",
              "toward ?det front", "in my direction", "my way"),
        LOC: ("in front of", "in front", "at ?det front", "on ?det near side", "at ?det near side"),
    },
    "high": {
        ADJ: ("high", "shallow", "high up"),
        COMP: ("higher", "shallower", "higher up"),
        ADV: ("up", "upward", "upwards", "skyward", "skywards"),
        LOC: ("above", "on top of", "over top of"),
    },
    "low": {
        ADJ: ("low", "deep", "low down"),
        COMP: ("lower", "deeper", "lower down"),
        ADV: ("down", "downward", "downwards"),
        LOC: ("below", "beneath", "under", "underneath"),
    },
    "cw": {ADV: ("clockwise", "cw", "clock wise")},
    "ccw": {
        ADV: ("counterclockwise", "counter clockwise", "counter clock wise", "anticlockwise", "anti clockwise",
              "anti clock wise", "ccw", "contraclockwise", "widdershins")
    },
}  # fmt: skip
# Single words with flags (they also need phrases of their own above to be found as part of longer ones).
FLAGGED_DIRECTIONS = {
    ("far",): ("far", ADJ, {WEAK, INTENSIFIER, RELATIVE}),
    ("farther",): ("far", COMP, {INTENSIFIER, NEEDS_ANCHOR, RELATIVE}),
    ("further",): ("far", COMP, {INTENSIFIER, NEEDS_ANCHOR, RELATIVE}),
    ("close",): ("close", ADJ, {WEAK, RELATIVE}),
    ("near",): ("close", ADJ, {WEAK, RELATIVE}),
    ("closer",): ("close", COMP, {INTENSIFIER, NEEDS_ANCHOR, RELATIVE}),
    ("nearer",): ("close", COMP, {INTENSIFIER, NEEDS_ANCHOR, RELATIVE}),
    ("back",): ("close", ADV, {BACK, RELATIVE}),
    ("away",): ("far", ADV, {RELATIVE}),
    ("right",): ("right", ADV, {BARE_RIGHT}),
}

# Verbs: base form asks, past form describes what happened, -ing form needs a copula ("you're drifting left")
# or "keep" to say which. Irregular forms: (third person, past forms, -ing).
IRREGULAR = {
    "go": ("goes", ("went", "gone"), "going"),
    "come": ("comes", ("came",), "coming"),
    "bring": ("brings", ("brought",), "bringing"),
    "get": ("gets", ("got", "gotten"), "getting"),
    "make": ("makes", ("made",), "making"),
    "swing": ("swings", ("swung",), "swinging"),
    "put": ("puts", (), "putting"),
    "set": ("sets", (), "setting"),
    "take": ("takes", ("took", "taken"), "taking"),
    "draw": ("draws", ("drew", "drawn"), "drawing"),
    "slide": ("slides", ("slid",), "sliding"),
    "creep": ("creeps", ("crept",), "creeping"),
    "spin": ("spins", ("spun",), "spinning"),
    "send": ("sends", ("sent",), "sending"),
    "rise": ("rises", ("rose", "risen"), "rising"),
    "sink": ("sinks", ("sank", "sunk"), "sinking"),
    "fall": ("falls", ("fell", "fallen"), "falling"),
    "lean": ("leans", ("leaned", "leant"), "leaning"),
    "hold": ("holds", ("held",), "holding"),
    "lead": ("leads", ("led",), "leading"),
    "swivel": ("swivels", ("swivelled", "swiveled"), "swivelling"),
    "overshoot": ("overshoots", ("overshot",), "overshooting"),
    "land": ("lands", ("landed",), "landing"),
}
DOUBLED = frozenset({"step", "drop", "dip", "slip", "sag", "jog", "tip", "bob", "nip"})
MOTION_VERBS = (
    "move", "go", "bring", "shift", "slide", "put", "nudge", "come", "get", "make", "push", "pull", "steer", "swing",
    "head", "step", "scoot", "scooch", "budge", "adjust", "translate", "position", "reposition", "place", "carry",
    "take", "drag", "draw", "pan", "veer", "drift", "creep", "reach", "set", "ease", "send", "guide", "jog", "bump",
    "tweak", "shove", "slip", "wander", "stray", "sweep", "hold", "lead", "shuffle", "skew", "land", "inch", "correct",
    "offset", "float", "wobble",
)  # fmt: skip
ROTATION_VERBS = ("rotate", "turn", "twist", "spin", "swivel", "yaw", "revolve", "crank")
PITCH_VERBS = ("tilt", "pitch", "angle", "point", "aim", "lean", "incline", "cant", "tip")
ROLL_VERBS = ("roll", "bank")
RAISE_VERBS = ("raise", "lift", "elevate", "rise", "hoist")
LOWER_VERBS = ("drop", "descend", "sink", "dip", "sag", "fall", "droop")
RETURN_VERBS = frozenset({"go", "put", "get", "set", "bring", "return", "come", "take", "send", "push", "turn"})
TOWARD_SPEAKER_VERBS = frozenset({"come", "bring", "pull", "draw"})  # "come closer", "bring it closer": to me

HEDGES = {
    "tiny": (
        "a tiny bit", "tiny bit", "a tiny amount", "a teeny bit", "a teensy bit", "a hair", "a smidge", "a smidgen",
        "a smidgeon", "very slightly", "ever so slightly", "barely", "the tiniest bit", "a tiny little bit",
        "a little tiny bit", "the slightest bit", "a wee bit", "just a hair",
    ),
    "small": (
        "a bit", "a little", "a little bit", "little", "bit", "slightly", "slight", "a tad", "tad", "a touch",
        "somewhat", "a small amount", "a small bit", "a fraction", "marginally", "ish", "a little way", "a skosh",
    ),
    "large": (
        "a lot", "lots", "way", "much", "a great deal", "a good deal", "quite a bit", "quite a lot", "a good bit",
        "a fair bit", "a good amount", "a fair amount", "significantly", "considerably", "substantially",
        "dramatically", "massively", "hugely", "greatly", "really", "very", "super", "a ton", "tons", "heaps",
        "loads", "a whole lot", "a long way", "plenty", "very much", "a load",
    ),
}  # fmt: skip
# The hedges' sizes in multiples of the 2 cm / 0.1 rad word step (act_ik's offset_size / rotation_size): "a bit"
# is half a step (1 cm / 0.05 rad, one key press of devices.keymap.MagnitudeSteps), "a lot" 2.5 steps (5 cm /
# 0.25 rad, one Shift press), "a tiny bit" a quarter.
WORD_STEP = {"length": 0.02, "angle": 0.1}
HEDGE_STEPS = {"tiny": 0.25, "small": 0.5, "large": 2.5}

# Units: kind and SI value of one. "in" and "turn" count only after a number (quantities in tokens.py).
_MM = ("mm", "mms", "millimetre", "millimetres", "millimeter", "millimeters", "millis")
_CM = ("cm", "cms", "centimetre", "centimetres", "centimeter", "centimeters", "centis")
UNITS = {
    **dict.fromkeys(_MM, ("length", 1e-3)),
    **dict.fromkeys(_CM, ("length", 1e-2)),
    **dict.fromkeys(("m", "metre", "metres", "meter", "meters"), ("length", 1.0)),
    **dict.fromkeys(("in", "inch", "inches", '"'), ("length", 0.0254)),
    **dict.fromkeys(("ft", "foot", "feet"), ("length", 0.3048)),
    **dict.fromkeys(("deg", "degs", "degree", "degrees", "°"), ("angle", math.pi / 180)),
    **dict.fromkeys(("rad", "rads", "radian", "radians"), ("angle", 1.0)),
    **dict.fromkeys(("turn", "turns", "revolution", "revolutions", "rev", "revs"), ("angle", 2 * math.pi)),
}
NEEDS_NUMBER_UNITS = frozenset({"in", "turn", "turns", "rev", "revs", "m"})
FRACTIONS = {"half": 2, "halves": 2, "quarter": 4, "quarters": 4, "third": 3, "thirds": 3}

ARM_NOUNS = ("arm", "arms", "gripper", "grippers", "hand", "hands", "claw", "claws", "manipulator", "wrist", "robot",
             "effector", "end effector", "finger", "fingers", "jaw", "jaws")  # fmt: skip
ARM_SUBJECT_VERBS = frozenset({"is", "was", "needs", "need", "should", "must", "has", "looks", "seems", "can", "could",
                               "went", "moved", "will", "would", "appears", "sits"})  # fmt: skip
SIDES = {"left": 1, "right": 2}

PRAISE_PHRASES = (
    "good", "great", "perfect", "perfectly", "nice", "excellent", "awesome", "fantastic", "brilliant", "lovely",
    "superb", "ideal", "correct", "exactly", "precisely", "yes", "yeah", "yep", "yup", "yes yes", "bingo", "splendid",
    "beautiful", "sweet", "wonderful", "terrific", "marvelous", "marvellous", "outstanding", "flawless", "fine",
    "spot on", "bang on", "dead on", "right on", "on target", "on point", "on the money", "on the spot", "nailed it",
    "well done", "good job", "nice job", "great job", "nice work", "good work", "there you go", "there you are",
    "there it is", "that is it", "this is it", "that is the spot", "that will do", "that works", "you got it",
    "got it", "so far so good", "all good", "good enough", "you are there", "we are there", "keep going",
    "carry on", "keep it there", "keep it like that", "hold it there", "hold there", "hold it", "hold still",
    "stay there", "stay put", "stay", "stop there", "stop right there", "leave it there", "leave it", "like that",
    "just like that", "that is fine", "that is ok", "that is okay", "that is alright", "it is fine", "it is ok",
    "looks ok", "looks okay", "looks fine", "right there", "right here", "that is the one", "looking good",
    "right where it should be", "right where it needs to be", "right where i want it", "exactly where it should be",
    "just where it should be", "all set", "that is where it should be", "keep it steady", "hold steady", "steady",
    "hold position", "hold that", "hold it steady",
)  # fmt: skip
# "right" as "correct": these, followed by the end of a clause (or "there", "now", "on"), are praise.
PRAISE_RIGHT = ("that is right", "it is right", "you are right", "looks right", "look right", "looking right",
                "seems right", "just right", "exactly right", "perfectly right", "quite right", "about right",
                "looks about right", "feels right", "that is all right", "that looks right", "that is just right",
                "that is exactly right", "is right", "are right", "dead right", "all right")  # fmt: skip
PRAISE_RIGHT_FOLLOW = frozenset({"", "there", "here", "now", "on", "so"})
NEARLY_PHRASES = ("almost", "nearly", "getting there", "almost there", "nearly there", "close enough",
                  "not there", "wrong", "not quite there", "so close", "very close", "pretty close")  # fmt: skip

# Refusals: a phrase that changes what the directions around it mean in ways the grammar does not follow.
# fmt: off
BLOCKS = {
    "a condition or another time, not the error now": (
        "if", "unless", "when", "whenever", "before", "earlier", "previously", "used to", "last time", "once",
    ),
    "it negates or replaces a direction": (
        "avoid", "prevent", "without", "instead of", "rather than", "would rather", "except", "opposite", "reverse",
        "undo", "cancel", "ignore", "forget", "never mind", "nevermind", "scratch that", "other", "nor", "neither",
        "either", "hardly", "no longer", "wrong way", "wrong direction", "back and forth",
    ),
    "an undershoot does not say which way the error is": (
        "undershot", "undershoot", "undershooting", "fell short", "came up short",
    ),
    "a gripper or task command, not a correction": (
        "pick", "grab", "grasp", "release", "let go", "open", "close ?det gripper", "close it", "close them",
        "close ?det hand", "close ?det fingers", "close ?det claw", "pick ?it up", "put ?it down", "set ?it down",
    ),
    "the robot's side is not a direction in the operator's frame": (
        "towards you", "toward you", "away from you", "to you", "towards yourself", "toward yourself",
        "towards the robot", "toward the robot",
    ),
    "speed, not direction": ("slow down", "speed up", "calm down", "hurry up"),
    "backing off moves away from something, not in a direction of the operator's frame": ("back off", "ease off"),
    "a gesture ('this way') says no direction in words": ("this way", "that way", "over here", "over there"),
    "a diagonal names two directions; give one": ("diagonal", "diagonally", "upside down"),
    "a question about the state, not feedback": ("what is up", "up to you"),
}
# fmt: on
ROLL_REASON = "roll is not in the vocabulary (turns are yaw about the vertical, tilts are pitch)"

COPULAS = ("is", "are", "am", "was", "were", "been", "being", "looks", "looking", "seems", "seem", "appears",
           "appear", "sits", "sitting", "remains", "stays", "feels", "lies", "ended up", "end up", "ends up",
           "ending up")  # fmt: skip
MODALS = ("should", "need", "needs", "need to", "needs to", "must", "have to", "has to", "had to", "gotta", "got to",
          "want", "wants", "would like", "would", "could", "can", "will", "let", "let us", "try", "be",
          "supposed to", "ought to", "meant to", "make sure", "how about", "what about", "shall", "mind")  # fmt: skip
QUESTION_OPENERS = frozenset({"can", "could", "would", "will", "how about", "what about", "mind", "shall"})
FILLERS = (
    "uh", "uhh", "uhm", "um", "umm", "er", "erm", "err", "ah", "ahh", "eh", "hmm", "hm", "mm", "mmm", "oh", "ooh",
    "okay", "ok", "k", "kk", "alright", "well", "like", "just", "please", "pls", "plz", "kindly", "now", "hey", "hi",
    "yo", "buddy", "again", "still", "actually", "basically", "literally", "maybe", "perhaps", "probably", "possibly",
    "might", "may", "i think", "i guess", "i mean", "i believe", "i would say", "you know", "kind of", "sort of",
    "kinda", "sorta", "the", "a", "an", "it", "them", "this", "that", "these", "those", "its", "there", "thing",
    "some", "by", "about", "around", "roughly", "approximately", "approx", "~", "+", "even", "only", "do", "does",
    "did", "your", "my", "our", "their", "on", "at", "into", "onto", "for", "over", "side", "direction", "position",
    "spot", "here", "thanks", "thank you", "yet", "already", "wait",
    "hold on", "sec", "a sec", "moment", "a moment", "sorry", "oops", "whoa", "woah", "careful", "carefully",
    "slowly", "gently", "quickly", "right away", "right now", "all right", "real quick", "quite", "pretty", "rather",
    "fairly", "seen from above", "from above", "viewed from above", "looking from above", "from the top",
    "from my side", "from my view", "from where i stand", "from my perspective", "from my point of view",
    "point of view", "at this point", "at that point", "as far as", "to some degree", "to a degree", "up to",
    "until", "one more time", "once more", "once again", "line ?it up", "set ?it up", "left over", "leftover",
    "as well", "then", "in", "out", "me", "us", "of it",
)  # fmt: skip
OBJECT_NOUNS = ("cube", "cubes", "block", "blocks", "box", "peg", "pegs", "socket", "hole", "object", "target", "ball",
                "item", "piece", "part", "bowl", "cup", "mug", "bottle", "the thing", "goal", "destination", "mark",
                "slot")  # fmt: skip
PITCH_NOUNS = ("nose", "nose of", "angle")
SEPARATORS = (",", ";", ":", ".", "!", "?", "and", "but", "then", "and then", "also", "plus", "or", "and also")
PREPOSITIONS = ("to", "towards", "toward", "from", "of", "with")  # after "closer" / "away": relative to something
SUBJECTS = {"you": "you", "it": "it", "that": "it", "this": "it", "he": "it", "she": "it", "they": "it", "i": "i",
            "we": "you"}  # fmt: skip


def verb_forms(base: str) -> dict[str, tuple[str, ...]]:
    """{BASE: (base,), THIRD: (...), PAST: (...), ING: (...)} by English spelling rules, irregulars from the table."""
    if base in IRREGULAR:
        third, pasts, ing = IRREGULAR[base]
        return {BASE: (base,), THIRD: (third,), PAST: pasts, ING: (ing,)}
    third = base + ("es" if base.endswith(("s", "sh", "ch", "x", "z")) else "s")
    if base in DOUBLED:
        past, ing = base + base[-1] + "ed", base + base[-1] + "ing"
    elif base.endswith("e"):
        past, ing = base + "d", base[:-1] + "ing"
    else:
        past, ing = base + "ed", base + "ing"
    return {BASE: (base,), THIRD: (third,), PAST: (past,), ING: (ing,)}


@dataclass(frozen=True, slots=True)
class Entry:
    """A phrase's items; `follow`, when set, holds what the next word must be ("" = the end of a clause)."""

    items: tuple[Item, ...]
    follow: frozenset | None = None


def _expand(pattern: str) -> list[tuple[str, ...]]:
    """All word tuples a pattern stands for, the optional slots (?det, ?it) present or not."""
    options = []
    for word in pattern.split():
        if word == "?det":
            options.append(((), *((w,) for w in DETERMINERS)))
        elif word == "?it":
            options.append(((), *((w,) for w in OBJECT_PRONOUNS)))
        else:
            options.append(((word,),))
    return [tuple(w for part in combo for w in part) for combo in itertools.product(*options)]


def _build() -> dict[tuple[str, ...], tuple[Entry, ...]]:
    table: dict[tuple[str, ...], list[Entry]] = {}

    def add(pattern: str, *items: Item, follow=None, replace=True):
        """A conditional entry (`follow`) goes first and the unconditional one stays as its fallback; a later
        unconditional entry replaces an earlier one unless `replace` is False."""
        for words in _expand(pattern):
            if not words:
                continue
            said = " ".join(words)
            found = tuple(dataclasses.replace(it, word=said) if "?" in it.word else it for it in items)
            entries = table.setdefault(words, [])
            if follow is not None:
                entries.insert(0, Entry(found, frozenset(follow)))
            elif replace or all(e.follow is not None for e in entries):
                entries[:] = [e for e in entries if e.follow is not None] + [Entry(found)]

    for pattern in FILLERS:
        add(pattern)
    for pattern in PREPOSITIONS:
        add(pattern, Item(PREP, word=pattern))
    for name, word in SUBJECTS.items():
        add(name, Item(SUBJECT, word, word=name))
    for pattern in OBJECT_NOUNS:
        add(pattern, Item(OBJECT, word=pattern))
        add(f"the {pattern}", Item(OBJECT, word=pattern))
    for pattern in COPULAS:
        add(pattern, Item(COPULA, word=pattern))
    for pattern in MODALS:
        add(pattern, Item(MODAL, word=pattern))
    add("too", Item(TOO, word="too"))
    add("too much", Item(TOO, word="too much"))
    add("overly", Item(TOO, word="overly"))
    add("excessively", Item(TOO, word="excessively"))
    for lead in ("far", "way", "much", "a lot", "a bit", "a little", "slightly", "a tad", "a tiny bit"):
        level = next(level for level, phrases in HEDGES.items() if lead in phrases) if lead != "far" else "large"
        add(f"{lead} too", Item(HEDGE, level, word=lead), Item(TOO, word="too"))
        add(f"{lead} too much", Item(HEDGE, level, word=lead), Item(TOO, word="too"))
    for pattern in ("off", "overshot", "overshoot", "overshooting", "overdid", "overdone", "overcorrected",
                    "overcorrecting", "overdoing", "overextended", "past", "beyond", "missed", "miss"):  # fmt: skip
        add(pattern, Item(OVER, word=pattern))
    for pattern in ("more", "even more", "another", "extra", "additional", "any more"):
        add(pattern, Item(MORE, word=pattern))
    add("less", Item(LESS, word="less"))
    for pattern in ("not", "never", "no", "no more", "not any more", "stop", "quit"):
        add(pattern, Item(NOT, word=pattern))
    for pattern in ("so", "as", "so much", "as much", "that much", "this much"):
        add(f"not {pattern}", Item(NOT, word="not"), Item(SO, word=pattern))
    for pattern in ("so", "as", "so much", "as much", "that much", "this much"):  # cues only after "not"
        add(pattern, Item(SO, word=pattern))
    add("enough", Item(ENOUGH, word="enough"))
    for pattern in ("keep", "continue", "start", "begin", "carry on"):
        add(pattern, Item(KEEP, word=pattern))
    for pattern in ("keeps", "continues", "starts", "you keep", "it keeps", "you are still", "it is still"):
        add(pattern, Item(KEEP, "habit", word=pattern))
    for level, phrases in HEDGES.items():
        for pattern in phrases:
            add(pattern, Item(HEDGE, level, word=pattern))
    for pattern in PITCH_NOUNS:
        add(pattern, Item(CTX, "pitch", word=pattern))
    for pattern in ("yaw", "heading", "rotation", "orientation"):
        add(pattern, Item(CTX, "rotation", word=pattern))
    add("roll", Item(CTX, "roll", word="roll"))

    # Verbs (their forms), then directions over them: "lower" is a comparative first, its other forms verbs.
    verbs = [(MOTION_VERBS, None), (ROTATION_VERBS, "rotation"), (PITCH_VERBS, "pitch"), (ROLL_VERBS, "roll")]
    for bases, ctx in verbs:
        for base in bases:
            for form, words in verb_forms(base).items():
                for word in words:
                    add(word, Item(VERB, ctx, form, word=word, flags=frozenset({base})), replace=False)
    for family, bases in (("high", RAISE_VERBS), ("low", (*LOWER_VERBS, "lower"))):
        for base in bases:
            for form, words in verb_forms(base).items():
                if base == "lower" and form == BASE:
                    continue
                flags = frozenset({DROP}) if base == "drop" else frozenset()
                for word in words:
                    add(word, Item(DIR, family, form, word=word, flags=flags))
    for pattern in ("lower ?it", "lower ?det gripper", "lower ?det arm", "lower ?det hand"):  # the verb, not "lower"
        for words in _expand(pattern):
            if len(words) > 1:
                add(" ".join(words), Item(DIR, "low", BASE, word=" ".join(words)))
    add("back ?it up", Item(DIR, "close", ADV, word="back up", flags=frozenset({BACK})))
    add("inch", Item(VERB, None, BASE, word="inch", flags=frozenset({"inch"})), Item(HEDGE, "small", word="inch"))
    for pattern in ("over rotated", "overrotated", "over turned", "overturned", "over rotating", "over twisted"):
        add(pattern, Item(OVER, word="over"), Item(VERB, "rotation", PAST, word=pattern))
    for pattern in ("over tilted", "overtilted", "over pitched"):
        add(pattern, Item(OVER, word="over"), Item(VERB, "pitch", PAST, word=pattern))

    for family, forms in DIRECTION_PHRASES.items():
        for form, phrases in forms.items():
            for pattern in phrases:
                add(pattern, Item(DIR, family, form, word=pattern))
    for words, (family, form, flags) in FLAGGED_DIRECTIONS.items():
        add(" ".join(words), Item(DIR, family, form, word=" ".join(words), flags=frozenset(flags)))
    for lead in ("that", "this"):  # "not that high": as "not so high"
        for word in ("high", "low", "far", "close", "near", "deep", "shallow"):
            add(f"{lead} {word}", Item(SO, word=lead), *table[(word,)][-1].items)
    for word in ("leftish", "rightish", "higherish", "lowerish"):
        stem = word.removesuffix("ish")
        family = {"left": "left", "right": "right", "higher": "high", "lower": "low"}[stem]
        add(word, Item(DIR, family, COMP if stem.endswith("er") else ADV, word=stem), Item(HEDGE, "small", word="ish"))

    # Arms: "left arm", "your right hand", "the left-hand gripper", "the one on the left", "both arms".
    for side, arm in SIDES.items():
        for noun in ARM_NOUNS:
            add(f"?det {side} {noun}", Item(ARM, arm, word=f"{side} {noun}"))
            add(f"?det {side} hand {noun}", Item(ARM, arm, word=f"{side} hand {noun}"))
            add(f"?det {side} side {noun}", Item(ARM, arm, word=f"{side} side {noun}"))
            add(f"?det {noun} on ?det {side}", Item(ARM, arm, word=f"{noun} on the {side}"))
            add(f"?det {noun} on ?det {side} side", Item(ARM, arm, word=f"{noun} on the {side}"))
            add(f"on ?det {side} {noun}", Item(ARM, arm, word=f"{side} {noun}"))
            add(f"for ?det {side} {noun}", Item(ARM, arm, word=f"{side} {noun}"))
        add(f"?det {side} hand side", Item(DIR, side, LOC, word=f"{side} hand side"))
        add(f"the {side}", Item(ARM, arm, word=f"the {side}"), follow=ARM_SUBJECT_VERBS)
    for noun in ARM_NOUNS:
        add(noun)
        add(f"both {noun}", Item(ARM, 0, word=f"both {noun}"))
        add(f"?det left and ?det right {noun}", Item(ARM, 0, word=f"left and right {noun}"))
        add(f"?det other {noun}", Item(BLOCK, "'the other arm' does not say which arm", word=f"other {noun}"))
    add("both", Item(ARM, 0, word="both"))

    for pattern in PRAISE_PHRASES:
        add(pattern, Item(PRAISE, word=pattern))
    for pattern in PRAISE_RIGHT:
        for said in (pattern, f"{pattern} to me", f"{pattern} from here"):  # "looks right to me"
            add(said, Item(PRAISE, word=said), follow=PRAISE_RIGHT_FOLLOW)
    add("right on", Item(PRAISE, word="right on"))
    add("good one", Item(PRAISE, word="good one"))
    for pattern in NEARLY_PHRASES:
        add(pattern, Item(NEARLY, word=pattern))
    for pattern in ("better", "that is better", "much better", "a lot better", "getting better"):
        add(pattern, Item(NEARLY, word=pattern), follow={""})  # at a clause's end; "better higher" is a request
    for pattern in ("do not move", "hold", "freeze"):  # at a clause's end; "hold it higher" is a request
        add(pattern, Item(PRAISE, word=pattern), follow={""})
    for reason, phrases in BLOCKS.items():
        for pattern in phrases:
            add(pattern, Item(BLOCK, reason, word=pattern))
    for pattern in SEPARATORS:
        add(pattern, Item(SEP, word=pattern))
    return {words: tuple(entries) for words, entries in table.items()}


PHRASES = _build()
MAX_PHRASE = max(map(len, PHRASES))
