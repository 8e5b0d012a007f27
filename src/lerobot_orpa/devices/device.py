"""FeedbackDevice: where operator feedback comes from during a session (keyboard, script, socket).

Not lerobot's `Teleoperator.send_feedback` (robot -> teleop haptics): this is what the person says about
the robot's error, as lerobot_orpa.core.feedback.Feedback. The feedback holds until replaced or cleared and is
read once per control step with poll(step).

Everything said is an utterance, numbered 1, 2, ... in the episode (Feedback.utterance; 0 before the first):
each press of a word, `good` or a clear key, each stated feedback (a `token` event) and each understood
sentence, so a policy, which reads the latched feedback every step, tells the same word said twice from one
word held, and adds up the repeats. An arm key is one only while a word is in force (keymap.KeyFeedback).
Each poll brings in at most one utterance, so none is lost to the policy: two said within one control step
take effect at two successive steps, in order.

A sentence the person says (typed, scripted, sent) is parsed by lerobot_orpa.language.parse_feedback:
understood, it replaces the feedback; not understood, it changes nothing. Either way it is kept as said, in
`said` after the poll it took effect at, so a recording keeps what the person said. A device that breaks
never stops the robot: poll logs the failure once and answers `none` from then on, so the policy falls back
to plain ACT.
"""

from __future__ import annotations

import abc
import logging
import threading
import time
from dataclasses import dataclass, replace

from lerobot.utils.keyboard_input import apply_recording_control

from lerobot_orpa.core.feedback import NO_FEEDBACK, Feedback
from lerobot_orpa.errors import OrpaError
from lerobot_orpa.language import ParsedFeedback

from .events import FeedbackEvent
from .keymap import RECORDING_KEYS, KeyFeedback, MagnitudeSteps, is_feedback_key

logger = logging.getLogger(__name__)


class FeedbackDeviceError(OrpaError, RuntimeError):
    """The feedback device stopped working (lost terminal, dead socket, ...)."""


@dataclass(frozen=True)
class Said:
    """One thing said and not yet polled: an utterance (feedback) or a sentence not understood (text only)."""

    at: float  # perf_counter when it arrived, for latency
    feedback: Feedback | None
    text: str | None = None


class FeedbackDevice(abc.ABC):  # noqa: B024  every hook has a default; subclasses override some
    """events: lerobot's recording-control flags (exit_early / rerecord_episode / stop_recording) that the
    recording keys set, shared with lerobot's record loop; None to ignore those keys. The input methods
    (press, give, hear, apply) take `at`, when the input arrived (perf_counter; default: now)."""

    def __init__(self, steps: MagnitudeSteps | None = None, events: dict | None = None):
        self.keys = KeyFeedback(steps)
        self.events = events
        self.failed = False
        self.episode = 0
        self.utterance = 0  # the number of the last utterance said in this episode
        self.changed_at: float | None = None  # when the utterance in force arrived, for latency
        self.said: list[str] = []  # the sentences that took effect at the last poll, as said
        self._current: Feedback = NO_FEEDBACK  # in force: the last utterance polled
        self._latest: Feedback = NO_FEEDBACK  # the last utterance said, polled or not
        self._unpolled: list[Said] = []  # said since the last poll, in order
        self._lock = threading.Lock()

    def connect(self) -> None:  # noqa: B027
        """Open the source; default: nothing to open."""

    def disconnect(self) -> None:  # noqa: B027
        """Close the source; default: nothing to close."""

    def start_episode(self, episode: int) -> None:
        """Episode `episode` of the session begins (again, after a re-record): nobody has said anything yet."""
        self.episode = episode
        with self._lock:
            self.keys.arm = 0
            self.utterance = 0
            self.changed_at = None
            self._current = self._latest = NO_FEEDBACK
            self._unpolled = []

    def press(self, key: str, at: float | None = None) -> None:
        """One key from any front end: lerobot's recording controls, else the feedback keymap."""
        if key.lower() in RECORDING_KEYS:
            if self.events is not None:
                apply_recording_control(RECORDING_KEYS[key.lower()], self.events)
            return
        if not is_feedback_key(key):
            logger.debug("operator feedback: key %r is not mapped", key)
            return
        with self._lock:
            feedback = self.keys.press(key, self._latest)
            if feedback is not None:
                self._say(feedback, at)

    def give(self, feedback: Feedback, at: float | None = None) -> None:
        """Feedback stated directly (scripted or socket events with a token)."""
        with self._lock:
            self._give(feedback, at)

    def hear(self, sentence: ParsedFeedback, at: float | None = None) -> None:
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
            if sentence.understood:
                self._give(sentence, at, sentence.text)
            else:
                self._unpolled.append(Said(_now(at), None, sentence.text))

    def apply(self, event: FeedbackEvent, at: float | None = None) -> None:
        """One scripted or socket event: a key press, a sentence or a stated feedback."""
        if event.key is not None:
            self.press(event.key, at)
        elif event.sentence is not None:
            self.hear(event.sentence, at)
        else:
            self.give(event.feedback, at)

    def _give(self, feedback: Feedback, at: float | None, text: str | None = None) -> None:
        self.keys.arm = feedback.arm  # the next word key is about the same arm
        self._say(feedback, at, text)

    def _say(self, feedback: Feedback, at: float | None, text: str | None = None) -> None:
        """A new utterance: `feedback`, numbered next in the episode."""
        self.utterance += 1
        self._latest = replace(feedback, utterance=self.utterance)
        self._unpolled.append(Said(_now(at), self._latest, text))
        logger.info(
            "operator feedback: utterance %d: %s vector=%s arm=%d",
            self.utterance,
            feedback.token,
            feedback.vector.round(3).tolist(),
            feedback.arm,
        )

    def _update(self, step: int) -> None:  # noqa: B027
        """Bring in what arrived by control step `step` of the episode; raise FeedbackDeviceError if broken."""

    def poll(self, step: int) -> Feedback:
        """The feedback in force at control step `step` of the current episode (never raises): the next
        utterance said, if any; `said` is then the sentences that took effect at this step."""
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
            taken = next((i + 1 for i, s in enumerate(self._unpolled) if s.feedback is not None), len(self._unpolled))
            now, self._unpolled = self._unpolled[:taken], self._unpolled[taken:]
            self.said = [s.text for s in now if s.text is not None]
            if now and now[-1].feedback is not None:
                self._current, self.changed_at = now[-1].feedback, now[-1].at
            return self._current


def _now(at: float | None) -> float:
    return time.perf_counter() if at is None else at


class NoFeedbackDevice(FeedbackDevice):
    """No operator at all."""
