"""The operator's keymap: which key says which feedback word, and how Shift sets its size.

One table for every front end (terminal keyboard, scripted `key` events, socket clients), so the keys
documented in docs/human_in_the_loop.md are the keys that work everywhere. The letters avoid lerobot's
recording controls (n / r / q, arrows, Esc), which keep their lerobot meaning. The sentence key is the
keyboard's own: it opens a line for a typed sentence (scripts and sockets send a `text` event instead).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from lerobot_orpa.core.feedback import DIRECTIONS, NO_FEEDBACK, ROTATIONS, Feedback
from lerobot_orpa.errors import ConfigError

# key -> feedback word. Table-plane words on w/a/s/d as the operator faces the table (+y away).
KEYMAP = {
    "a": "too_left",
    "d": "too_right",
    "w": "too_far",
    "s": "too_close",
    "h": "too_high",
    "l": "too_low",
    "c": "too_cw",
    "v": "too_ccw",
    "u": "tilted_up",
    "j": "tilted_down",
    "g": "good",
}
CLEAR_KEYS = ("space", "backspace")  # drop all feedback: back to plain ACT
ARM_KEYS = {"0": 0, "1": 1, "2": 2}  # both / left / right (lerobot_orpa.core.feedback.ARMS)
# lerobot's recording controls (lerobot.utils.keyboard_input.init_keyboard_listener), kept as they are.
RECORDING_KEYS = {"right": "right", "n": "right", "left": "left", "r": "left", "esc": "esc", "q": "esc"}
# Keyboard only: opens a line for a sentence (lerobot_orpa.language.parse_feedback); Enter sends it, Esc cancels.
SENTENCE_KEY = "t"

HELP = (
    "operator feedback keys: a/d too left/right, w/s too far/close, h/l too high/low, c/v too cw/ccw, "
    "u/j tilted up/down, g good (holds the correction), space/backspace clear (back to plain ACT), "
    "0/1/2 arm both/left/right; press a word again for a further correction, Shift+key for a big step; "
    "t type a sentence (Enter sends it, Esc cancels); "
    "recording: n/right next episode, r/left re-record, q/esc stop"
)


def is_feedback_key(key: str) -> bool:
    """Whether a key press means anything to KeyFeedback (word, clear or arm key)."""
    return key.lower() in KEYMAP or key in CLEAR_KEYS or key in ARM_KEYS


def is_mapped(key: str) -> bool:
    """Whether a key press means anything to a FeedbackDevice (the same tests as FeedbackDevice.press)."""
    return is_feedback_key(key) or key.lower() in RECORDING_KEYS


@dataclass
class MagnitudeSteps:
    """Continuous feedback from discrete keys: the size one press of a word says (Shift: shift_steps steps)."""

    translation_step: float = 0.01  # metres per step
    rotation_step: float = 0.05  # radians per step
    shift_steps: int = 5

    def __post_init__(self):
        if self.translation_step <= 0 or self.rotation_step <= 0:
            raise ConfigError("--feedback.translation_step and --feedback.rotation_step must be positive")
        if self.shift_steps < 1:
            raise ConfigError(f"--feedback.shift_steps={self.shift_steps}; give the steps Shift+key says, >= 1")


class KeyFeedback:
    """What one key press says. Each press is one utterance, whatever came before: a word key says that word,
    one step in size (Shift+key: shift_steps steps), for the arm chosen last; the policy adds up repeats, so
    the same key twice asks for twice the correction. A clear key says `none`. An arm key chooses the arm of
    the next word and, while a word is in force, says that word again for the new arm; with nothing in force
    it says nothing."""

    def __init__(self, steps: MagnitudeSteps | None = None):
        self.steps_cfg = steps or MagnitudeSteps()
        self.arm = 0

    def press(self, key: str, current: Feedback) -> Feedback | None:
        """What feedback key `key` says with `current` in force; None if it says nothing."""
        lower = key.lower()
        if lower in KEYMAP:
            token = KEYMAP[lower]
            if token not in DIRECTIONS:  # good
                return Feedback(token, arm=self.arm)
            step = self.steps_cfg.rotation_step if token in ROTATIONS else self.steps_cfg.translation_step
            steps = self.steps_cfg.shift_steps if len(key) == 1 and key != lower else 1
            return Feedback.directional(token, steps * step, arm=self.arm)
        if key in CLEAR_KEYS:
            return NO_FEEDBACK
        if key in ARM_KEYS:
            self.arm = ARM_KEYS[key]
            return None if current.token == "none" else replace(current, arm=self.arm)
        raise ValueError(f"key {key!r} is not a feedback key")
