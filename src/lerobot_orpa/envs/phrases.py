"""What the simulated operator says in `language` mode: an English phrase for the error it saw.

`say(word, size, arm, rng)` draws one paraphrase of (word, size, arm) and keeps what it means as a Feedback,
the one a perfect parser of docs/CONVENTIONS.md's language returns for it:
- a phrase describing the error names the error's word ("too far left", "the right gripper is 2 cm too low");
  one asking for a correction names the opposite direction ("move right" = too_left), in the frame of
  core.feedback.DIRECTIONS (the operator at the front of the table);
- a size in the phrase gives the vector DIRECTIONS[word] * the size as said ("about 2 cm" = 0.02 m, "5 degrees"
  = 5 pi / 180 rad), a hedge the hedge's size ("a bit" = 1 cm, "a lot" = 5 cm: the parser's), neither zeros;
- an arm named in the phrase gives that arm; none named gives 0 (both / unspecified);
- praise ("perfect", "looks good") is `good`.
A hedge is said only for a size it fits (within HEDGE_FIT of the hedge's own), so a phrase never says "a bit" of
a 5 cm error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_orpa.core.feedback import ARM_ID, ROTATIONS, VECTOR_DIM, Feedback
from lerobot_orpa.language.lexicon import HEDGE_STEPS, WORD_STEP

# Per word: how a person describes the error, and how they ask for its correction (the opposite direction).
DESCRIBE: dict[str, tuple[str, ...]] = {
    "too_left": ("too far left", "too far to the left", "too left", "off to the left"),
    "too_right": ("too far right", "too far to the right", "too right", "off to the right"),
    "too_far": ("too far away", "too far from me", "too far"),
    "too_close": ("too close", "too close to me", "too near"),
    "too_high": ("too high", "too high up", "up too high"),
    "too_low": ("too low", "too low down", "down too low"),
    "too_cw": ("turned too far clockwise", "rotated too much clockwise", "too clockwise"),
    "too_ccw": ("turned too far counterclockwise", "rotated too much anticlockwise", "too counter-clockwise"),
    "tilted_up": ("tilted up", "tilted up too much", "pitched up"),
    "tilted_down": ("tilted down", "tilted down too much", "pitched down"),
}
ASK: dict[str, tuple[str, ...]] = {
    "too_left": ("move right", "go right", "move to the right", "shift right", "more to the right"),
    "too_right": ("move left", "go left", "move to the left", "shift left", "more to the left"),
    "too_far": ("closer to me", "come closer", "move toward me", "bring it closer"),
    "too_close": ("move away from me", "further away", "push it away", "go farther from me"),
    "too_high": ("move down", "go down", "lower it", "go lower"),
    "too_low": ("move up", "go up", "raise it", "go higher"),
    "too_cw": ("turn counterclockwise", "rotate anticlockwise", "turn it counter-clockwise"),
    "too_ccw": ("turn clockwise", "rotate clockwise", "turn it clockwise"),
    "tilted_up": ("tilt down", "tilt it down", "pitch down"),
    "tilted_down": ("tilt up", "tilt it up", "pitch up"),
}
PRAISE = ("perfect", "that's it", "looks good", "good", "spot on", "yes, like that", "great, keep going")
# Hedges the operator says, by where they go and their level; a level's size is the parser's (language.lexicon:
# HEDGE_STEPS word steps of WORD_STEP). A description puts one before its "too" ("a bit too far left"), else
# after it ("tilted up a bit"); a request after it ("go up a little").
HEDGES = {
    ("before", "tiny"): ("a tiny bit", "very slightly"),
    ("before", "small"): ("a bit", "slightly", "a little"),
    ("before", "large"): ("way", "much"),
    ("after", "tiny"): ("a tiny bit", "very slightly"),
    ("after", "small"): ("a bit", "a little", "slightly"),
    ("after", "large"): ("a lot",),
}
HEDGE_FIT = 1.5  # a hedge is said for a size within this factor of its own (or beyond the smallest / largest)
# Units: (SI value of one, spellings (singular, plural), the steps a size is rounded to when said).
UNITS: dict[str, tuple[float, tuple[tuple[str, str], ...], tuple[float, ...]]] = {
    "cm": (0.01, (("cm", "cm"), ("centimetre", "centimetres"), ("centimeter", "centimeters")), (1.0, 0.5)),
    "mm": (0.001, (("mm", "mm"), ("millimetre", "millimetres"), ("millimeter", "millimeters")), (1.0, 5.0)),
    "inch": (0.0254, (("inch", "inches"),), (0.5,)),
    "degree": (math.pi / 180, (("degree", "degrees"), ("deg", "deg")), (1.0, 5.0)),
}
_ONES = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven", "twelve")
NUMBER_WORDS = (*_ONES, "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen", "twenty")
ARM_NAMES = ("arm", "gripper", "hand")


@dataclass(frozen=True)
class Phrase:
    """An utterance and the Feedback it means; `said` is the size as spoken (number, unit), `hedge` the level of
    the hedge said instead, None without one."""

    text: str
    intent: Feedback
    said: tuple[float, str] | None = None
    hedge: str | None = None


def _pick(rng: np.random.Generator, options):
    return options[int(rng.integers(len(options)))]


def _size_text(value: float, unit: str, rng: np.random.Generator) -> str:
    """Digits, or a number word for a whole number up to twenty: "2 cm", "two centimetres", "1.5 inches"."""
    singular, plural = _pick(rng, UNITS[unit][1])
    whole = value == int(value) and value < len(NUMBER_WORDS)
    number = NUMBER_WORDS[int(value)] if whole and rng.random() < 0.4 else f"{value:g}"
    return f"{number} {singular if value == 1 else plural}"


def _said_size(word: str, size: float, rng: np.random.Generator) -> tuple[float, str] | None:
    """The size rounded as a person says it, in a drawn unit; None when it would round to nothing."""
    unit = "degree" if word in ROTATIONS else _pick(rng, ("cm", "cm", "mm", "inch"))
    one, _, steps = UNITS[unit]
    step = _pick(rng, steps)
    value = round(round(size / one / step) * step, 3)
    return (value, unit) if value > 0 else None


def hedge_size(word: str, level: str) -> float:
    """What a hedge of `level` means for `word`, in metres or radians."""
    return HEDGE_STEPS[level] * WORD_STEP["angle" if word in ROTATIONS else "length"]


def _level(word: str, size: float) -> str | None:
    """The hedge whose size is within HEDGE_FIT of the size seen (the smallest below them all, the largest above),
    or None: no hedge says it."""
    sizes = {level: hedge_size(word, level) for level in HEDGE_STEPS}
    smallest, largest = min(sizes, key=sizes.get), max(sizes, key=sizes.get)
    if size <= sizes[smallest]:
        return smallest
    if size >= sizes[largest]:
        return largest
    level = min(sizes, key=lambda name: abs(math.log(size / sizes[name])))
    return level if 1 / HEDGE_FIT <= size / sizes[level] <= HEDGE_FIT else None


def _praise(arm_name: str | None, rng: np.random.Generator) -> str:
    praise = _pick(rng, PRAISE)
    if arm_name is None:
        return praise
    return _pick(rng, (f"{arm_name}: {praise}", f"the {arm_name} {'looks good' if praise == 'good' else 'is good'}"))


def _describe(word: str, arm_name: str | None, size_text: str | None, level: str | None, rng) -> str:
    """A description: "you're a bit too far left", "the right gripper is 2 cm too low", "tilted up by 10 degrees"."""
    error = _pick(rng, DESCRIBE[word])
    too = error.find("too ")
    if size_text is not None:
        options = (f"{error} by {size_text}", f"{error}, about {size_text}")
        error = _pick(rng, (f"{error[:too]}{size_text} {error[too:]}", *options) if too >= 0 else options)
    elif level is not None:
        if too >= 0:
            error = f"{error[:too]}{_pick(rng, HEDGES['before', level])} {error[too:]}"
        else:
            error = f"{error} {_pick(rng, HEDGES['after', level])}"
    if arm_name is None:
        return _pick(rng, (error, f"you're {error}", f"it's {error}", f"the gripper is {error}"))
    return _pick(
        rng,
        (f"the {arm_name} is {error}", f"{arm_name}: {error}", f"{arm_name} is {error}", f"{arm_name}, you're {error}"),
    )


def _ask(word: str, arm_name: str | None, size_text: str | None, level: str | None, rng) -> str:
    """A request: "move right", "go up a little", "left arm: closer to me, about 3 centimetres"."""
    ask = _pick(rng, ASK[word])
    if size_text is not None:
        ask = _pick(rng, (f"{ask} {size_text}", f"{ask} by {size_text}", f"{ask}, about {size_text}"))
    elif level is not None:
        ask = f"{ask} {_pick(rng, HEDGES['after', level])}"
    if arm_name is None:
        return ask
    return _pick(rng, (f"{arm_name}: {ask}", f"{arm_name}, {ask}"))


def say(word: str, size: float, arm: str, rng: np.random.Generator) -> Phrase:
    """One paraphrase of "the `arm` gripper is `size` (m or rad) `word`", drawn from rng, with what it means.

    Half the phrases describe the error, half ask for its correction; half name the arm, half give a size
    (when it does not round to nothing); praise for `good` names the arm a third of the time.
    """
    name_arm = rng.random() < (1 / 3 if word == "good" else 0.5)
    arm_name = f"{arm} {_pick(rng, ARM_NAMES)}" if name_arm else None
    arm_id = ARM_ID[arm] if name_arm else 0
    if word == "good":
        return Phrase(_praise(arm_name, rng), Feedback("good", np.zeros(VECTOR_DIM), arm_id))
    describe = rng.random() < 0.5
    said = _said_size(word, size, rng) if rng.random() < 0.5 else None
    size_text = _size_text(*said, rng) if said is not None else None
    level = _level(word, size) if said is None else None
    text = (_describe if describe else _ask)(word, arm_name, size_text, level, rng)
    if said is not None:
        return Phrase(text, Feedback.directional(word, said[0] * UNITS[said[1]][0], arm_id), said)
    if level is not None:
        return Phrase(text, Feedback.directional(word, hedge_size(word, level), arm_id), hedge=level)
    return Phrase(text, Feedback(word, np.zeros(VECTOR_DIM), arm_id))
