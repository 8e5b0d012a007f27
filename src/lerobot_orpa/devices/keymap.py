"""The operator's keymap: which key says which feedback word, and how repeats and Shift set its size.

One table for every front end (terminal keyboard, scripted `key` events, socket clients), so the keys
documented in docs/human_in_the_loop.md are the keys that work everywhere. The letters avoid lerobot's
recording controls (n / r / q, arrows, Esc), which keep their lerobot meaning. The sentence key is the
keyboard's own: it opens a line for a typed sentence (scripts and sockets send a `text` event instead).
"""

from __future__ import annotations

from dataclasses import dataclass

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
    "u/j tilted up/down, g good, space/backspace clear (plain ACT), 0/1/2 arm both/left/right; "
    "press a word again for a larger error, Shift+key for a big step; "
    "t type a sentence (Enter sends it, Esc cancels); "
    "recording: n/right next episode, r/left re-record, q/esc stop"
)


def is_mapped(key: str) -> bool:
    """Whether a key press means anything to a FeedbackDevice (the same tests as FeedbackDevice.press)."""
    lower = key.lower()
    return lower in KEYMAP or lower in RECORDING_KEYS or key in CLEAR_KEYS or key in ARM_KEYS


@dataclass
class MagnitudeSteps:
    """Continuous feedback from discrete keys: each press of the same word adds one step (Shift: shift_steps)."""

    translation_step: float = 0.01  # metres per step
    rotation_step: float = 0.05  # radians per step
    max_steps: int = 10
    shift_steps: int = 5

    def __post_init__(self):
        if self.translation_step <= 0 or self.rotation_step <= 0:
            raise ConfigError("--feedback.translation_step and --feedback.rotation_step must be positive")
        if self.max_steps < 1 or not 1 <= self.shift_steps <= self.max_steps:
            raise ConfigError(
                "--feedback.max_steps must be >= 1 and 1 <= --feedback.shift_steps <= --feedback.max_steps"
            )


class KeyFeedback:
    """The feedback a sequence of key presses amounts to; it holds until replaced or cleared."""

    def __init__(self, steps: MagnitudeSteps | None = None):
        self.steps_cfg = steps or MagnitudeSteps()
        self.reset()

    def reset(self) -> None:
        self.token, self.steps, self.arm = "none", 0, 0

    def press(self, key: str) -> bool:
        """Apply one key; True if it is a feedback key (whether or not the feedback changed)."""
        lower = key.lower()
        shift = len(key) == 1 and key != lower
        if lower in KEYMAP:
            token = KEYMAP[lower]
            add = self.steps_cfg.shift_steps if shift else 1
            self.steps = min(self.steps + add if token == self.token else add, self.steps_cfg.max_steps)
            self.token = token
        elif key in CLEAR_KEYS:
            self.token, self.steps = "none", 0
        elif key in ARM_KEYS:
            self.arm = ARM_KEYS[key]
        else:
            return False
        return True

    def steps_of(self, feedback: Feedback) -> int:
        """How many key steps a stated feedback's magnitude is, so a later repeat key grows it."""
        if feedback.token not in DIRECTIONS:
            return 0
        rotation = feedback.token in ROTATIONS
        size = float(abs(feedback.vector[3:] if rotation else feedback.vector[:3]).max())
        step = self.steps_cfg.rotation_step if rotation else self.steps_cfg.translation_step
        return max(1, round(size / step))

    @property
    def feedback(self) -> Feedback:
        if self.token == "none":
            return NO_FEEDBACK
        if self.token not in DIRECTIONS:  # good
            return Feedback(self.token, arm=self.arm)
        step = self.steps_cfg.rotation_step if self.token in ROTATIONS else self.steps_cfg.translation_step
        return Feedback.directional(self.token, self.steps * step, arm=self.arm)
