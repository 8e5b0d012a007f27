"""lerobot_orpa.language: what a person says -> the Feedback a policy reads (docs/language.md, docs/CONVENTIONS.md).

The phrase lists here are the development set: every rule of the grammar, said several ways. A phrase reads as
(word, arm) or None where it must not be understood.
"""

import json
import math
import subprocess
import sys
import tomllib
from importlib import import_module
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from lerobot_orpa.core.feedback import DIRECTIONS, ROTATIONS, TOKEN_ID, VOCAB, FeedbackError
from lerobot_orpa.devices.keymap import MagnitudeSteps
from lerobot_orpa.language import ParsedFeedback, parse_feedback, parse_lines
from lerobot_orpa.language.lexicon import HEDGE_STEPS, PHRASES, WORD_STEP

ROOT = Path(__file__).resolve().parents[1]
CM, MM, INCH, DEG = 0.01, 0.001, 0.0254, math.pi / 180


def word(text: str) -> str | None:
    parsed = parse_feedback(text)
    return parsed.token if parsed.understood else None


# A phrase that describes the error names that word.
DESCRIBE = [
    ("too left", "too_left"),
    ("too far to the left", "too_left"),
    ("you're a bit too far to the left", "too_left"),
    ("you're left of the cube", "too_left"),
    ("you are to the left of the block", "too_left"),
    ("you're way off to the left", "too_left"),
    ("it has drifted to the left", "too_left"),
    ("you keep going left", "too_left"),
    ("you're drifting left", "too_left"),
    ("overshot to the right", "too_right"),
    ("you went past it on the right", "too_right"),
    ("you moved too much to the right", "too_right"),
    ("you moved right too much", "too_right"),
    ("the gripper is right of the peg", "too_right"),
    ("it's on the right", "too_right"),
    ("too high", "too_high"),
    ("not so high", "too_high"),
    ("the gripper's sitting too high", "too_high"),
    ("a tad high", "too_high"),
    ("it's a bit high", "too_high"),
    ("up too high", "too_high"),
    ("you're higher than you should be", "too_high"),
    ("you lifted it too high", "too_high"),
    ("it keeps drifting up", "too_high"),
    ("you're above it", "too_high"),
    ("you're too shallow", "too_high"),
    ("slightly low", "too_low"),
    ("way too low", "too_low"),
    ("it is too deep", "too_low"),
    ("it's sagging a bit", "too_low"),
    ("you lowered it too far", "too_low"),
    ("it's gone down too far", "too_low"),
    ("it's lower than the cube", "too_low"),
    ("you're below the target", "too_low"),
    ("too far", "too_far"),
    ("too far away", "too_far"),
    ("too far away from me", "too_far"),
    ("you're too far forward", "too_far"),
    ("it's drifted forward", "too_far"),
    ("you're behind it", "too_far"),
    ("too close", "too_close"),
    ("you're too near", "too_close"),
    ("a little close", "too_close"),
    ("it's too close to me", "too_close"),
    ("too far towards me", "too_close"),
    ("you're too far back", "too_close"),
    ("you're in front of it", "too_close"),
    ("turned too far clockwise", "too_cw"),
    ("rotated too much clockwise", "too_cw"),
    ("you've rotated clockwise too much", "too_cw"),
    ("over-rotated clockwise", "too_cw"),
    ("it's rotated clockwise", "too_cw"),
    ("too counter-clockwise", "too_ccw"),
    ("rotated a bit too far anticlockwise", "too_ccw"),
    ("it's turned counter clockwise a bit", "too_ccw"),
    ("tilted up", "tilted_up"),
    ("the gripper is tilted up too much", "tilted_up"),
    ("pitched up", "tilted_up"),
    ("the nose is too high", "tilted_up"),
    ("nose is pointing up", "tilted_up"),
    ("tilted too far down", "tilted_down"),
    ("it's angled down", "tilted_down"),
    ("nose is down", "tilted_down"),
    ("the nose is too low", "tilted_down"),
]

# A phrase that asks for a correction names the opposite word.
REQUEST = [
    ("move left", "too_right"),
    ("left", "too_right"),
    ("a bit left", "too_right"),
    ("to the left", "too_right"),
    ("more to the left", "too_right"),
    ("leftwards", "too_right"),
    ("slide left", "too_right"),
    ("scoot over to the left", "too_right"),
    ("go a bit more to the left", "too_right"),
    ("keep going left", "too_right"),
    ("continue left", "too_right"),
    ("it should be more to the left", "too_right"),
    ("a bit to your left", "too_right"),
    ("move left of the cube", "too_right"),
    ("further left", "too_right"),
    ("move right", "too_left"),
    ("shift it right a little", "too_left"),
    ("nudge it right", "too_left"),
    ("more right", "too_left"),
    ("right a bit", "too_left"),
    ("to my right", "too_left"),
    ("higher", "too_low"),
    ("up", "too_low"),
    ("up a touch", "too_low"),
    ("raise it", "too_low"),
    ("raise the gripper", "too_low"),
    ("lift it", "too_low"),
    ("bring it up", "too_low"),
    ("go above the cube", "too_low"),
    ("it should be higher", "too_low"),
    ("could you go a bit higher?", "too_low"),
    ("further up", "too_low"),
    ("lower", "too_high"),
    ("lower it", "too_high"),
    ("lower the arm", "too_high"),
    ("you need to lower it", "too_high"),
    ("it needs to be lower", "too_high"),
    ("go down", "too_high"),
    ("down a bit", "too_high"),
    ("descend", "too_high"),
    ("drop down a bit", "too_high"),
    ("drop", "too_high"),
    ("go deeper", "too_high"),
    ("closer to me", "too_far"),
    ("come closer", "too_far"),
    ("bring it closer", "too_far"),
    ("bring it closer to me", "too_far"),
    ("towards me", "too_far"),
    ("pull it towards me", "too_far"),
    ("move back a bit", "too_far"),
    ("pull back a bit", "too_far"),
    ("back up a bit", "too_far"),
    ("push it away", "too_close"),
    ("move away from me", "too_close"),
    ("further away", "too_close"),
    ("go farther from me", "too_close"),
    ("forward", "too_close"),
    ("move forward a bit", "too_close"),
    ("push it further away", "too_close"),
    ("move behind the cube", "too_close"),
    ("rotate clockwise", "too_ccw"),
    ("turn it a bit clockwise", "too_ccw"),
    ("twist it clockwise", "too_ccw"),
    ("clockwise", "too_ccw"),
    ("yaw clockwise", "too_ccw"),
    ("turn the wrist clockwise", "too_ccw"),
    ("rotate it counterclockwise", "too_cw"),
    ("turn anti clockwise", "too_cw"),
    ("spin it anticlockwise", "too_cw"),
    ("tilt it up", "tilted_down"),
    ("tilt up", "tilted_down"),
    ("pitch up", "tilted_down"),
    ("nose up a bit", "tilted_down"),
    ("angle the gripper up", "tilted_down"),
    ("tilt it down", "tilted_up"),
    ("nose down", "tilted_up"),
    ("pitch the nose down", "tilted_up"),
    ("point it more downwards", "tilted_up"),
    ("aim lower", "tilted_up"),
]


# More of the development set: (phrase, word or None, arm).
DEVELOPMENT = [
    ("you're a touch too far left", "too_left", 0),
    ("a smidgen too high", "too_high", 0),
    ("you are slightly too close to me", "too_close", 0),
    ("the claw is too low", "too_low", 0),
    ("you are way too far to the right", "too_right", 0),
    ("too far right", "too_right", 0),
    ("too much to the left", "too_left", 0),
    ("overshot the target to the left by 2 cm", "too_left", 0),
    ("you overshot it", None, 0),
    ("you're sitting a bit low", "too_low", 0),
    ("it's hovering too high", "too_high", 0),
    ("you came in too high", "too_high", 0),
    ("it landed too far to the left", "too_left", 0),
    ("it's a couple millimetres too low", "too_low", 0),
    ("you're about five millimetres too high", "too_high", 0),
    ("2mm too far forward", "too_far", 0),
    ("the right arm is 3 degrees too far clockwise", "too_cw", 2),
    ("the gripper is rotated slightly counterclockwise", "too_ccw", 0),
    ("it's twisted clockwise", "too_cw", 0),
    ("the gripper is pitched down", "tilted_down", 0),
    ("the tip is tilted up", "tilted_up", 0),
    ("the gripper points down too much", "tilted_down", 0),
    ("angled too far up", "tilted_up", 0),
    ("go left", "too_right", 0),
    ("head left", "too_right", 0),
    ("steer right a bit", "too_left", 0),
    ("inch left", "too_right", 0),
    ("inch it up", "too_low", 0),
    ("move it up 2 centimetres", "too_low", 0),
    ("Could you raise it a bit?", "too_low", 0),
    ("Can you go lower?", "too_high", 0),
    ("Please lower the gripper slightly", "too_high", 0),
    ("let's go a little higher", "too_low", 0),
    ("I want it more to the right", "too_left", 0),
    ("I'd like it a bit lower", "too_high", 0),
    ("try going up", "too_low", 0),
    ("how about a bit more to the right", "too_left", 0),
    ("needs to be a bit further away", "too_close", 0),
    ("it should be closer to me", "too_far", 0),
    ("should be more clockwise", "too_ccw", 0),
    ("it needs more tilt up", "tilted_down", 0),
    ("more tilt down", "tilted_up", 0),
    ("a bit more counterclockwise", "too_cw", 0),
    ("rotate a little anticlockwise", "too_cw", 0),
    ("turn it counterclockwise by ten degrees", "too_cw", 0),
    ("rotate it five degrees to the clockwise", "too_ccw", 0),
    ("turn ccw", "too_cw", 0),
    ("turn cw 5 deg", "too_ccw", 0),
    ("tilt the nose up", "tilted_down", 0),
    ("nose up", "tilted_down", 0),
    ("nose-down a bit", "tilted_up", 0),
    ("tip it down", "tilted_up", 0),
    ("point the gripper up", "tilted_down", 0),
    ("move toward the front", "too_far", 0),
    ("towards the back", "too_close", 0),
    ("bring it in towards me", "too_far", 0),
    ("go further back", "too_far", 0),
    ("a bit further forward", "too_close", 0),
    ("more forward", "too_close", 0),
    ("away a bit", "too_close", 0),
    ("move it away", "too_close", 0),
    ("the left gripper needs to come towards me", "too_far", 1),
    ("right arm: away from me 1 cm", "too_close", 2),
    ("left hand, a little further from me", "too_close", 1),
    ("your right gripper should go up an inch", "too_low", 2),
    ("the left robot is too high", "too_high", 1),
    ("the right arm's gripper is too high", "too_high", 2),
    ("left one, higher", "too_low", 1),
    ("left side arm, move up", "too_low", 1),
    ("you're good", "good", 0),
    ("we're good", "good", 0),
    ("that's great", "good", 0),
    ("awesome, that's exactly it", "good", 0),
    ("that's correct", "good", 0),
    ("correct", "good", 0),
    ("OK, good", "good", 0),
    ("good position", "good", 0),
    ("perfect position", "good", 0),
    ("that is spot on", "good", 0),
    ("looks about right", "good", 0),
    ("leave it as is", "good", 0),
    ("yes!", "good", 0),
    ("yes yes yes", "good", 0),
    ("right where it needs to be", "good", 0),
    ("bingo", "good", 0),
    ("blah blah", None, 0),
    ("test", None, 0),
    ("hello robot", None, 0),
    ("how are you", None, 0),
    ("what time is it", None, 0),
    ("shift over", None, 0),
    ("straighten it", None, 0),
    ("turn it so it's parallel", None, 0),
    ("closer", None, 0),
    ("further", None, 0),
    ("don't go any higher", None, 0),
    ("no further", None, 0),
    ("not so fast", None, 0),
    ("you're off by about 2 cm", None, 0),
    ("tilt it back", None, 0),
    ("twist to the right", None, 0),
    ("come here", None, 0),
    ("up high", None, 0),
    ("the target is to your left", None, 0),
    ("move it 2 cm further from me", "too_close", 0),
    ("forward 2 cm", "too_close", 0),
    ("a little bit to the right would be good", "too_left", 0),
    ("could be a bit higher", "too_low", 0),
    ("might want to go up a bit", "too_low", 0),
    ("maybe a touch lower", "too_high", 0),
    ("that's too much to the left", "too_left", 0),
    ("you're 2 cm out to the left", "too_left", 0),
    ("off by 2 cm to the left", "too_left", 0),
    ("you missed it by 2 cm to the left", "too_left", 0),
    ("it's skewed clockwise", "too_cw", 0),
    ("the gripper is high", "too_high", 0),
    ("high", "too_high", 0),
    ("low", "too_low", 0),
    ("you're low", "too_low", 0),
    ("a centimetre", None, 0),
    ("one centimeter to the right", "too_left", 0),
    ("1 centimeter lower", "too_high", 0),
    ("a few degrees clockwise", "too_ccw", 0),
    ("like a millimetre up", "too_low", 0),
    ("5 millimeters or so to the left", "too_right", 0),
    ("5mm-ish to the left", "too_right", 0),
    ("10deg clockwise", "too_ccw", 0),
    ("quarter of a centimetre lower", "too_high", 0),
    ("one quarter inch higher", "too_low", 0),
    ("to the left, to the left", "too_right", 0),
    ("right, right", None, 0),
    ("bit right", "too_left", 0),
    ("just a bit right", "too_left", 0),
    ("right a little", "too_left", 0),
    ("more right than that", "too_left", 0),
    ("move left too", "too_right", 0),
    ("left arm too", None, 0),
    ("go right by 2 cm", "too_left", 0),
    ("move right about 2 cm", "too_left", 0),
    ("2 cm to the right", "too_left", 0),
    ("make it higher", "too_low", 0),
    ("get it lower", "too_high", 0),
    ("put it more to the left", "too_right", 0),
    ("it ought to be lower", "too_high", 0),
    ("the height is too low", "too_low", 0),
    ("raise the height a bit", "too_low", 0),
    ("reduce the height", None, 0),
    ("move in +x", None, 0),
    ("you're too far to my left", "too_left", 0),
    ("to your right", "too_left", 0),
    ("a bit to the left and a bit up", None, 0),
    ("perfect, now up", "too_low", 0),
    ("keep it steady", "good", 0),
    ("hold", "good", 0),
    ("good, hold", "good", 0),
    ("hold it higher", "too_low", 0),
    ("move it so that it's above the cube", "too_low", 0),
    ("you should be above the cube", "too_low", 0),
    ("it's a bit left of where it should be", "too_left", 0),
    ("the gripper is too far to the left of the cube", "too_left", 0),
    ("the left side is too high", None, 0),
    ("2 cm higher with the left arm", "too_low", 1),
    ("left arm: up by 1.5 cm", "too_low", 1),
    ("right gripper: rotate 10° counterclockwise", "too_cw", 2),
    ("the right gripper, tilt it down by 5 degrees", "tilted_up", 2),
    ("too low by half an inch", "too_low", 0),
    ("it's three millimetres too far forward", "too_far", 0),
    ("up a centimetre", "too_low", 0),
    ("down a millimetre or two", "too_high", 0),
    ("you need to go left about a centimetre", "too_right", 0),
    ("move the gripper 4mm to the right", "too_left", 0),
    ("rotate the gripper by 0.05 rad clockwise", "too_ccw", 0),
    ("turn it clockwise a quarter turn", "too_ccw", 0),
    ("a half turn", None, 0),
    ("more clockwise by 3 deg", "too_ccw", 0),
    ("rotate clockwise, 5 degrees", "too_ccw", 0),
    ("that's about 2 cm too high", "too_high", 0),
    ("you're about 2cm short of the cube", None, 0),
    ("2 cm past the cube to the left", "too_left", 0),
    ("just slightly more to the left please", "too_right", 0),
    ("ever so slightly up", "too_low", 0),
    ("a little bit more down", "too_high", 0),
    ("a lot more to the right", "too_left", 0),
    ("way more to the right", "too_left", 0),
    ("significantly lower", "too_high", 0),
    ("a fair bit higher", "too_low", 0),
    ("very slightly clockwise", "too_ccw", 0),
    ("somewhat too high", "too_high", 0),
    ("really high", "too_high", 0),
    ("too high by a lot", "too_high", 0),
    ("you're a tiny bit left", "too_left", 0),
    ("you're a little too close to me", "too_close", 0),
    ("come a bit closer to me", "too_far", 0),
    ("push it a little further from me", "too_close", 0),
    ("stop there, perfect", "good", 0),
    ("that works", "good", 0),
    ("correct position", "good", 0),
    ("great job, that's it", "good", 0),
    ("looks good to me", "good", 0),
    ("left arm perfect, right arm perfect", None, 0),
    ("both look good", "good", 0),
    ("not bad", None, 0),
    ("meh", None, 0),
    ("ugh", None, 0),
    ("oops", None, 0),
    ("haha", None, 0),
    ("robot", None, 0),
    ("gripper", None, 0),
    ("left arm", None, 0),
    ("the left arm", None, 0),
    ("centimetre", None, 0),
    ("degrees", None, 0),
    ("clockwise or counterclockwise?", None, 0),
    ("left or right?", None, 0),
    ("which way?", None, 0),
    ("where are you going", None, 0),
    ("go", None, 0),
    ("faster", None, 0),
    ("slower", None, 0),
    ("careful", None, 0),
    ("watch out", None, 0),
]


@pytest.mark.parametrize(("text", "token"), DESCRIBE)
def test_a_phrase_that_describes_the_error_names_its_word(text, token):
    parsed = parse_feedback(text)
    assert (parsed.token, parsed.understood) == (token, True), parsed.reason
    assert parsed.reason.startswith("describes the error")


@pytest.mark.parametrize(("text", "token"), REQUEST)
def test_a_phrase_that_asks_for_a_correction_names_the_opposite_word(text, token):
    parsed = parse_feedback(text)
    assert (parsed.token, parsed.understood) == (token, True), parsed.reason
    assert parsed.reason.startswith("asks for a correction")


@pytest.mark.parametrize(("text", "token", "arm"), DEVELOPMENT)
def test_the_development_phrases_read_as_meant(text, token, arm):
    parsed = parse_feedback(text)
    assert (parsed.token if parsed.understood else None, parsed.arm) == (token, arm), parsed.reason


def test_every_directional_word_is_reached_by_a_description_and_by_a_request():
    assert {t for _, t in DESCRIBE} == set(DIRECTIONS) == {t for _, t in REQUEST}


@pytest.mark.parametrize(
    ("text", "token", "arm"),
    [
        ("left arm, move right", "too_left", 1),
        ("move the left arm to the right", "too_left", 1),
        ("right arm right", "too_left", 2),
        ("your right hand is too low", "too_low", 2),
        ("left gripper: too high", "too_high", 1),
        ("right gripper down a bit", "too_high", 2),
        ("the left one is too far forward", "too_far", 1),
        ("the one on the left is too low", "too_low", 1),
        ("the gripper on the right should move up", "too_low", 2),
        ("the right one, 2 cm to the left", "too_right", 2),
        ("the left is too high", "too_high", 1),
        ("left arm's too high", "too_high", 1),
        ("the left-hand gripper is tilted up", "tilted_up", 1),
        ("left claw a bit lower", "too_high", 1),
        ("with the right arm, go up", "too_low", 2),
        ("rotate the left gripper 20 degrees clockwise", "too_ccw", 1),
        ("left arm is fine, right arm too high", "too_high", 2),
        ("both arms up", "too_low", 0),
        ("left and right arms too high", "too_high", 0),
        ("the gripper is too far left", "too_left", 0),
        ("move right", "too_left", 0),
        ("left hand: perfect", "good", 1),
        ("the right gripper looks good", "good", 2),
    ],
)
def test_a_named_arm_sets_the_arm_and_none_named_is_both(text, token, arm):
    parsed = parse_feedback(text)
    assert (parsed.token, parsed.arm, parsed.understood) == (token, arm, True), parsed.reason


@pytest.mark.parametrize(
    "text",
    ["left arm up, right arm up", "left arm, right arm, up", "other arm up", "the other hand, higher"],
)
def test_two_arms_or_an_unnamed_other_arm_are_refused(text):
    assert word(text) is None


@pytest.mark.parametrize(
    ("text", "token", "size"),
    [
        ("2 cm too high", "too_high", 2 * CM),
        ("two centimetres to the left", "too_right", 2 * CM),
        ("move left two centimeters", "too_right", 2 * CM),
        ("half a centimetre higher", "too_low", 0.5 * CM),
        ("1.5cm lower", "too_high", 1.5 * CM),
        ("up 1,5 cm", "too_low", 1.5 * CM),
        ("up .5 cm", "too_low", 0.5 * CM),
        ("up zero point five centimetres", "too_low", 0.5 * CM),
        ("move left twenty five millimetres", "too_right", 25 * MM),
        ("lower by 10mm", "too_high", 10 * MM),
        ("an inch to the right", "too_left", INCH),
        ("you're about an inch too far right", "too_right", INCH),
        ("move up 1 1/2 inches", "too_low", 1.5 * INCH),
        ("move up ½ inch", "too_low", 0.5 * INCH),
        ("three quarters of an inch lower", "too_high", 0.75 * INCH),
        ("a quarter inch higher", "too_low", 0.25 * INCH),
        ("move up one and a half centimetres", "too_low", 1.5 * CM),
        ("about a centimetre and a half lower", "too_high", 1.5 * CM),
        ("a couple of centimetres to the left", "too_right", 2 * CM),
        ("2 metres left", "too_right", 2.0),
        ("a foot to the left", "too_right", 0.3048),
        ("move 5 to 10 mm left", "too_right", 7.5 * MM),
        ("go up about 2-3 cm", "too_low", 2.5 * CM),
        ("another 2 cm left", "too_right", 2 * CM),
        ("left, 2 cm", "too_right", 2 * CM),
        ("the right one, 2 cm to the left", "too_right", 2 * CM),
        ("ten degrees clockwise", "too_ccw", 10 * DEG),
        ("ten degrees too far clockwise", "too_cw", 10 * DEG),
        ("turn clockwise 10°", "too_ccw", 10 * DEG),
        ("spin it anticlockwise 15 degrees", "too_cw", 15 * DEG),
        ("rotate clockwise 0.1 rad", "too_ccw", 0.1),
        ("0.2 radians counterclockwise", "too_cw", 0.2),
        ("a quarter turn counterclockwise", "too_cw", math.pi / 2),
        ("an eighth of a turn clockwise", "too_ccw", math.pi / 4),
        ("it's pitched up 10 degrees", "tilted_up", 10 * DEG),
        ("tilt up by 5°", "tilted_down", 5 * DEG),
    ],
)
def test_an_explicit_size_sets_the_vector_to_the_words_direction_times_it(text, token, size):
    parsed = parse_feedback(text)
    assert (parsed.token, parsed.understood) == (token, True), parsed.reason
    np.testing.assert_allclose(parsed.vector, DIRECTIONS[token] * size, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    ("text", "level"),
    [
        ("a bit more to the left", "small"),
        ("slightly clockwise", "small"),
        ("a little to the left please", "small"),
        ("tilted up a bit", "small"),
        ("a tiny bit lower", "tiny"),
        ("a hair to the left", "tiny"),
        ("way too far left", "large"),
        ("a lot higher", "large"),
        ("much higher", "large"),
        ("far to the left", "large"),
        ("turn way clockwise", "large"),
    ],
)
def test_a_hedge_sizes_the_vector_by_its_documented_step(text, level):
    parsed = parse_feedback(text)
    kind = "angle" if parsed.token in ROTATIONS else "length"
    np.testing.assert_allclose(parsed.vector, DIRECTIONS[parsed.token] * HEDGE_STEPS[level] * WORD_STEP[kind])


def test_a_bit_is_one_key_press_and_a_lot_one_shift_press():
    """The hedges' sizes are the keyboard's: 'a bit' = one press of a feedback key, 'a lot' = one Shift press."""
    keys = MagnitudeSteps()
    for text, step in (("a bit higher", keys.translation_step), ("a bit clockwise", keys.rotation_step)):
        assert np.abs(parse_feedback(text).vector).max() == pytest.approx(step)
    for text, step in (("a lot higher", keys.translation_step), ("a lot clockwise", keys.rotation_step)):
        assert np.abs(parse_feedback(text).vector).max() == pytest.approx(keys.shift_steps * step)


@pytest.mark.parametrize("text", ["too left", "move right", "higher", "tilt it up", "too far", "perfect"])
def test_without_a_size_or_hedge_the_vector_is_zeros(text):
    parsed = parse_feedback(text)
    assert parsed.understood and not np.signbit(parsed.vector).any()
    np.testing.assert_array_equal(parsed.vector, np.zeros(6))


@pytest.mark.parametrize(
    "text",
    ["rotate 2 cm clockwise", "tilt up 2 cm", "move 10 degrees left", "move up 5 degrees", "a bit higher, 3 degrees"],
)
def test_a_rotation_in_length_or_a_translation_in_angle_is_refused(text):
    parsed = parse_feedback(text)
    assert (parsed.token, parsed.understood) == ("none", False) and "sized in" in parsed.reason


@pytest.mark.parametrize(
    "text",
    ["2 cm, I mean 3 cm left", "left 2", "move 2 left", "12345", "-2 cm left", "minus two centimetres left",
     "0 cm left", "100000000000000000000000000000000000000000 m left", "a bit, no, a lot higher", "5 degrees",
     "2 cm"],
)  # fmt: skip
def test_a_size_that_cannot_be_read_is_refused(text):
    assert word(text) is None


@pytest.mark.parametrize(
    "text",
    ["good", "perfect!", "that's it", "looks right", "that looks right", "that's right", "just right", "yes, like that",
     "great, keep going", "spot on, well done", "right on target", "right there", "nailed it", "keep it there",
     "stay there", "good enough", "so far so good", "perfect, stop", "that'll do", "you're right", "excellent",
     "looks good to me", "looks right to me", "hold", "don't move"],
)  # fmt: skip
def test_praise_is_good(text):
    parsed = parse_feedback(text)
    assert (parsed.token, parsed.understood) == ("good", True), parsed.reason
    np.testing.assert_array_equal(parsed.vector, np.zeros(6))


@pytest.mark.parametrize(
    ("text", "token"),
    [
        ("right", None),
        ("right!", None),
        ("left, right", None),
        ("to the right", "too_left"),
        ("you are right of the cube", "too_right"),
        ("right, now a bit higher", "too_low"),
        ("that's right, now lower", "too_high"),
        ("all right, move up", "too_low"),
        ("right arm right", "too_left"),
        ("you're right above the cube", "too_high"),
        ("good, now a bit more to the right", "too_left"),
    ],
)
def test_right_as_correct_is_told_from_the_direction_right(text, token):
    assert word(text) == token


@pytest.mark.parametrize(
    ("text", "token"),
    [
        ("You're TOO LEFT!!!", "too_left"),
        ("youre too left", "too_left"),
        ("its too high", "too_high"),
        ("it’s too high", "too_high"),
        ("It's a little bit too far to the right, I think.", "too_right"),
        ("Uh, um, okay so, like, move it left, please.", "too_right"),
        ("um, you're, like, a bit high", "too_high"),
        ("ok so, uh, a bit left", "too_right"),
        ("hey robot go up", "too_low"),
        ("Move. Left.", "too_right"),
        ("OK. Higher.", "too_low"),
        ("left left left", "too_right"),
        ("too_left", "too_left"),
        ("tilted_down", "tilted_down"),
        ("no, left", "too_right"),
        ("stop, too high", "too_high"),
        ("move 🙂 left", "too_right"),
    ],
)
def test_case_punctuation_contractions_and_filler_are_tolerated(text, token):
    assert word(text) == token


@pytest.mark.parametrize(
    "text",
    ["", "   ", "asdf", "hello", "banana", "the quick brown fox jumps over the lazy dog", "lorem ipsum dolor sit amet",
     "!!!", "?", "🙂", "левее", "izquierda", "ok", "uh", "none", "too", "move", "a little", "more", "stop", "sideways",
     "almost there", "that's better", "not quite", "not good", "wrong", "you're close", "so close"],
)  # fmt: skip
def test_gibberish_filler_and_phrases_without_a_direction_are_not_understood(text):
    parsed = parse_feedback(text)
    assert (parsed.token, parsed.understood) == ("none", False)
    assert parsed.reason and "\n" not in parsed.reason
    np.testing.assert_array_equal(parsed.vector, np.zeros(6))


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("too high and too low", "contradicts"),
        ("move left and right", "contradicts"),
        ("too left and too right", "contradicts"),
        ("too high, move up", "contradicts"),
        ("up and down", "contradicts"),
        ("clockwise and counterclockwise", "contradicts"),
        ("left arm up, right arm down", "contradicts"),
        ("move left and up", "two corrections"),
        ("2 cm left and 3 cm up", "two corrections"),
        ("left, up", "two corrections"),
    ],
)
def test_contradictions_and_two_corrections_in_one_phrase_are_refused(text, why):
    parsed = parse_feedback(text)
    assert not parsed.understood and why in parsed.reason


@pytest.mark.parametrize(
    ("text", "token"),
    [
        ("too high, move down", "too_high"),
        ("too far left, move right", "too_left"),
        ("it's too high lower it", "too_high"),
    ],
)
def test_a_description_and_a_request_of_one_correction_agree(text, token):
    assert word(text) == token


@pytest.mark.parametrize(
    ("text", "token"),
    [
        ("not so far to the left", "too_left"),
        ("not as high", "too_high"),
        ("not that high", "too_high"),
        ("don't go so high", "too_high"),
        ("don't turn so far clockwise", "too_cw"),
        ("don't lower it so much", "too_low"),
        ("less to the right", "too_right"),
        ("a bit less clockwise", "too_cw"),
        ("not high enough", "too_low"),
        ("it isn't high enough", "too_low"),
        ("you didn't go far enough to the left", "too_right"),
        ("you are not far enough forward", "too_close"),
        ("that's high enough, now go left", "too_right"),
        ("don't go left", None),
        ("do not move up", None),
        ("never go left", None),
        ("no more to the left", None),
        ("stop going up", None),
        ("not left", None),
        ("not higher", None),
        ("not too high", None),
        ("don't go too high", None),
        ("it's not too high", None),
        ("you aren't left of the cube", None),
        ("high enough", None),
        ("you didn't go far enough", None),
        ("not up, down", None),
    ],
)
def test_negations_describe_the_error_or_are_refused(text, token):
    """'not so high' / 'less high' name the error; 'not high enough' asks for more; 'don't go left' says what not
    to do, which is no error (the gripper may be right where it is): refused."""
    assert word(text) == token


@pytest.mark.parametrize(
    "text",
    [
        "a bit closer",
        "get closer",
        "closer to the cube",
        "it's too close to the cube",
        "go further",
        "go back",
        "come back",
        "put it back",
        "back off a bit",
        "you went too far",
        "drop it",
        "drop the cube",
        "turn left",
        "rotate right",
        "rotate 45°",
        "tilt left",
        "tilt it forward",
        "roll clockwise",
        "left of the cube",
        "behind the cube",
        "right above the cube",
        "is it too high?",
        "is it too high",
        "higher?",
        "the cube is too far left",
        "the peg is too high",
        "I moved it left",
        "if it's too high, lower it",
        "when you're above the cube, go down",
        "it was too high before",
        "avoid going left",
        "go right instead of left",
        "the other way",
        "this way",
        "move diagonally left",
        "pick it up",
        "close the gripper",
        "slow down",
        "what's up",
        "almost too high",
    ],
)
def test_ambiguous_phrases_are_refused_not_guessed(text):
    """Each has a reading the wrong way round (closer to what? back as in return? drop as in let go?)."""
    parsed = parse_feedback(text)
    assert (parsed.token, parsed.understood) == ("none", False), parsed.reason
    assert parsed.reason


def test_a_polite_question_is_a_request():
    assert word("can you move left?") == word("would you mind moving it left") == "too_right"


def test_non_str_input_raises_a_feedback_error_naming_the_type():
    for value, name in ((b"too left", "bytes"), (None, "NoneType"), (3, "int"), (["left"], "list")):
        with pytest.raises(FeedbackError, match=name):
            parse_feedback(value)


def test_the_reading_is_a_feedback_with_the_text_and_prints_as_the_cli_line():
    parsed = parse_feedback("left gripper, 2 cm higher")
    assert isinstance(parsed, ParsedFeedback) and parsed.text == "left gripper, 2 cm higher"
    line = parsed.as_json()
    assert line["word"] == "too_low" and line["token"] == TOKEN_ID["too_low"] and line["arm"] == 1
    np.testing.assert_allclose(line["vector"], [0, 0, -0.02, 0, 0, 0], atol=1e-7)
    assert line["understood"] is True and "left arm" in line["reason"] and json.loads(json.dumps(line)) == line


_GRAMMAR_WORDS = sorted({w for words in PHRASES for w in words} | {"2", "1.5", "-", "/", ",", ".", "?", "!", "cm"})


@settings(max_examples=400, deadline=None)
@given(st.one_of(st.text(), st.lists(st.sampled_from(_GRAMMAR_WORDS), max_size=14).map(" ".join)))
@example("")
@example("\x00\u200b\ufeff")
@example("9" * 400 + " cm left")
@example("1/0 inch left")
@example("a 1/0 turn clockwise")
@example("left " * 2000)
@example("far a bit " * 500)
@example("is, " * 2000)
@example("½⁄¼ °°° \"\" '''")
def test_any_text_reads_as_a_vocabulary_word_and_never_raises(text):
    parsed = parse_feedback(text)
    assert isinstance(parsed, ParsedFeedback) and parsed.token in VOCAB and parsed.arm in (0, 1, 2)
    assert parsed.vector.shape == (6,) and np.isfinite(parsed.vector).all() and parsed.vector.dtype == np.float32
    assert parsed.understood == (parsed.token != "none") and parsed.text == text
    assert parsed.reason and "\n" not in parsed.reason and len(parsed.reason) < 300  # one line
    if not parsed.understood:
        np.testing.assert_array_equal(parsed.vector, np.zeros(6))
    assert parse_feedback(text).as_json() == parsed.as_json()  # deterministic
    json.dumps(parsed.as_json())


def test_parse_lines_gives_one_object_per_line_without_its_newline():
    out = list(parse_lines(["too high\n", "banana\r\n", "perfect"]))
    assert [o["text"] for o in out] == ["too high", "banana", "perfect"]
    assert [(o["word"], o["understood"]) for o in out] == [("too_high", True), ("none", False), ("good", True)]


def _cli(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "lerobot_orpa.scripts.parse", *args]
    return subprocess.run(cmd, input=stdin, capture_output=True, text=True, timeout=120, check=False)


def test_the_cli_prints_one_json_line_per_argument_and_exits_0_on_a_phrase_it_does_not_understand():
    result = _cli("move left 2 cm", "banana", "the left arm is perfect")
    assert result.returncode == 0, result.stderr
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert [set(o) for o in lines] == [{"text", "word", "token", "arm", "vector", "understood", "reason"}] * 3
    assert lines == list(parse_lines(["move left 2 cm", "banana", "the left arm is perfect"]))
    assert [(o["word"], o["arm"], o["understood"]) for o in lines] == [
        ("too_right", 0, True),
        ("none", 0, False),
        ("good", 1, True),
    ]


def test_the_cli_reads_one_utterance_a_line_from_stdin_when_given_none():
    result = _cli(stdin="too high\n\nturn clockwise 10 degrees\nuh\n")
    assert result.returncode == 0, result.stderr
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert [o["text"] for o in lines] == ["too high", "turn clockwise 10 degrees", "uh"]
    assert [o["word"] for o in lines] == ["too_high", "too_ccw", "none"]
    assert lines[1]["vector"][5] == pytest.approx(10 * DEG)


def test_lerobot_orpa_parse_is_the_scripts_main():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    module, name = scripts["lerobot-orpa-parse"].split(":")
    assert getattr(import_module(module), name) is import_module("lerobot_orpa.scripts.parse").main
