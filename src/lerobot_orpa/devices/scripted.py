"""Feedback from a prepared script: events by control step or by time, for tests and batch sessions."""

from __future__ import annotations

import time

from .device import FeedbackDevice
from .events import FeedbackEvent, read_events
from .keymap import MagnitudeSteps


class ScriptedFeedbackDevice(FeedbackDevice):
    """Replays `events` (or those in the file at `path`, `-` = stdin) in every episode they name.

    The file is read and checked here, when the device is made, so a bad line stops a session before it
    sets up its robot and policy.

    Due events are applied in file order: `step` events when poll(step) reaches them, `t` events once
    that many seconds have passed since start_episode(), events with neither at once.
    """

    def __init__(
        self,
        path: str | None = None,
        events: list[FeedbackEvent] | None = None,
        steps: MagnitudeSteps | None = None,
        recording_events: dict | None = None,
    ):
        super().__init__(steps, recording_events)
        if (path is None) == (events is None):
            raise ValueError("ScriptedFeedbackDevice needs a path or a list of events, not both")
        self.path = path
        self.script = events if path is None else read_events(path, self.keys.steps_cfg)
        self._pending: list[FeedbackEvent] = []
        self._t0 = time.perf_counter()

    def start_episode(self, episode: int) -> None:
        super().start_episode(episode)
        self._pending = [e for e in self.script if e.episode in (None, episode)]
        self._t0 = time.perf_counter()

    def _update(self, step: int) -> None:
        elapsed = time.perf_counter() - self._t0

        def due(e: FeedbackEvent) -> bool:
            return e.step <= step if e.step is not None else (e.t or 0.0) <= elapsed

        ready = [e for e in self._pending if due(e)]
        self._pending = [e for e in self._pending if not due(e)]
        for event in ready:
            self.apply(event)
