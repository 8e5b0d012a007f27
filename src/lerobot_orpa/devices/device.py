"""FeedbackDevice: where operator feedback comes from during a session (keyboard, script, socket).

Not lerobot's `Teleoperator.send_feedback` (robot -> teleop haptics): this is what the person says about
the robot's error, as lerobot_orpa.core.feedback.Feedback. The feedback holds until replaced or cleared and is
read once per control step with poll(step). A sentence the person says (typed, scripted, sent) is parsed by
lerobot_orpa.language.parse_feedback: understood, it replaces the feedback; not understood, it changes nothing.
Either way it is kept as said, in `said` after the poll it took effect at, so a recording keeps what the
person said. A device that breaks never stops the robot: poll logs the failure once and answers `none` from
then on, so the policy falls back to plain ACT.
"""

from __future__ import annotations

import abc
import logging
import threading
import time

from lerobot.utils.keyboard_input import apply_recording_control

from lerobot_orpa.core.feedback import NO_FEEDBACK, Feedback
from lerobot_orpa.errors import OrpaError
from lerobot_orpa.language import ParsedFeedback

from .events import FeedbackEvent
from .keymap import RECORDING_KEYS, KeyFeedback, MagnitudeSteps

logger = logging.getLogger(__name__)


class FeedbackDeviceError(OrpaError, RuntimeError):
    """The feedback device stopped working (lost terminal, dead socket, ...)."""


class FeedbackDevice(abc.ABC):  # noqa: B024  every hook has a default; subclasses override some
    """events: lerobot's recording-control flags (exit_early / rerecord_episode / stop_recording) that the
    recording keys set, shared with lerobot's record loop; None to ignore those keys."""

    def __init__(self, steps: MagnitudeSteps | None = None, events: dict | None = None):
        self.keys = KeyFeedback(steps)
        self.events = events
        self.failed = False
        self.episode = 0
        self.changed_at: float | None = None  # perf_counter of the last change, for latency
        self.said: list[str] = []  # the sentences that took effect at the last poll, as said
        self._current: Feedback = NO_FEEDBACK
        self._heard: list[str] = []  # said since the last poll
        self._lock = threading.Lock()

    def connect(self) -> None:  # noqa: B027
        """Open the source; default: nothing to open."""

    def disconnect(self) -> None:  # noqa: B027
        """Close the source; default: nothing to close."""

    def start_episode(self, episode: int) -> None:
        """Episode `episode` of the session begins (again, after a re-record): nobody has said anything yet."""
        self.episode = episode
        with self._lock:
            self.keys.reset()
            self._heard = []
            self._set(NO_FEEDBACK)

    def press(self, key: str) -> None:
        """One key from any front end: lerobot's recording controls, else the feedback keymap."""
        if key.lower() in RECORDING_KEYS:
            if self.events is not None:
                apply_recording_control(RECORDING_KEYS[key.lower()], self.events)
            return
        with self._lock:
            if self.keys.press(key):
                self._set(self.keys.feedback)
            else:
                logger.debug("operator feedback: key %r is not mapped", key)

    def give(self, feedback: Feedback) -> None:
        """Feedback stated directly (scripted or socket events with a token)."""
        with self._lock:
            self._give(feedback)

    def hear(self, sentence: ParsedFeedback) -> None:
        """A sentence the person said, parsed: it replaces the feedback if understood, and is kept as said
        either way (a person said it: it is data, even when it changes nothing)."""
        if sentence.understood:
            logger.info("operator feedback: heard %r as %s (%s)", sentence.text, sentence.token, sentence.reason)
        else:
            logger.warning(
                "operator feedback: did not understand %r (%s); the feedback stays as it was",
                sentence.text,
                sentence.reason,
            )
        with self._lock:
            self._heard.append(sentence.text)
            if sentence.understood:
                self._give(sentence)

    def apply(self, event: FeedbackEvent) -> None:
        """One scripted or socket event: a key press, a sentence or a stated feedback."""
        if event.key is not None:
            self.press(event.key)
        elif event.sentence is not None:
            self.hear(event.sentence)
        else:
            self.give(event.feedback)

    def _give(self, feedback: Feedback) -> None:
        self.keys.token, self.keys.arm = feedback.token, feedback.arm
        self.keys.steps = self.keys.steps_of(feedback)
        self._set(feedback)

    def _set(self, feedback: Feedback) -> None:
        self._current = feedback
        self.changed_at = time.perf_counter()
        logger.info(
            "operator feedback: %s vector=%s arm=%d", feedback.token, feedback.vector.round(3).tolist(), feedback.arm
        )

    def _update(self, step: int) -> None:  # noqa: B027
        """Bring in what arrived by control step `step` of the episode; raise FeedbackDeviceError if broken."""

    def poll(self, step: int) -> Feedback:
        """The feedback in force at control step `step` of the current episode (never raises); `said` is then
        what was said since the last poll, which took effect at this step."""
        self.said = []
        if self.failed:
            return NO_FEEDBACK
        try:
            self._update(step)
        except Exception as e:  # a broken device must not stop the robot
            self.failed = True
            logger.error(
                "operator feedback device failed (%s: %s); continuing with no feedback (plain ACT)", type(e).__name__, e
            )
            return NO_FEEDBACK
        with self._lock:
            self.said, self._heard = self._heard, []
            return self._current


class NoFeedbackDevice(FeedbackDevice):
    """No operator at all."""
