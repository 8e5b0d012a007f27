"""Operator feedback from the keyboard, headless-safe.

Reuses lerobot's key listener (lerobot.utils.keyboard_input.create_key_listener): a global pynput
listener where a display can be captured, else lerobot's TerminalKeyListener, which reads this terminal
in cbreak mode (works over SSH, no display). One listener serves both the feedback keys and lerobot's
recording controls, so the two never race for stdin.

The sentence key opens a line: the keys that follow are its text (echoed here, since the terminal reader
turns echo off) until Enter sends it to lerobot_orpa.language.parse_feedback or Esc drops it. While a line
is open no key is a feedback or recording key, so typing "next" or "quit" stops nothing. Both backends name
keys alike, so the line works with either.
"""

from __future__ import annotations

import logging

from lerobot.utils.keyboard_input import create_key_listener

from lerobot_orpa.language import parse_feedback

from .device import FeedbackDevice, FeedbackDeviceError
from .keymap import HELP, SENTENCE_KEY, MagnitudeSteps

logger = logging.getLogger(__name__)

PROMPT = "say> "


def _echo(text: str) -> None:
    print(text, end="", flush=True)


class KeyboardFeedbackDevice(FeedbackDevice):
    def __init__(self, steps: MagnitudeSteps | None = None, events: dict | None = None):
        super().__init__(steps, events)
        self.line: str | None = None  # the sentence being typed; None when no line is open

    def connect(self) -> None:
        self._listener = create_key_listener(self.key, controls_help=HELP)
        if self._listener is None:
            logger.warning("operator feedback: no keyboard to read (no display, stdin is not a terminal)")
        else:
            print(HELP, flush=True)

    def key(self, name: str) -> None:
        """One key as lerobot's listeners name it ("a", "A", "space", "enter", "esc", ...)."""
        if self.line is None:
            if name.lower() == SENTENCE_KEY:
                self.line = ""
                _echo(PROMPT)
            else:
                self.press(name)
        elif name == "enter":
            line, self.line = self.line, None
            _echo("\n")
            if line.strip():
                try:
                    sentence = parse_feedback(line)
                except Exception:  # lerobot's key readers drop a handler's errors unseen: show this one
                    logger.exception("operator feedback: could not parse %r; the feedback stays as it was", line)
                    return
                self.hear(sentence)
        elif name == "esc":
            self.line = None
            _echo(" (cancelled)\n")
        elif name == "backspace":
            if self.line:
                self.line = self.line[:-1]
                _echo("\b \b")
        elif name == "space" or len(name) == 1:
            char = " " if name == "space" else name
            self.line += char
            _echo(char)

    def _update(self, step: int) -> None:
        thread = getattr(getattr(self, "_listener", None), "_thread", None)
        if thread is not None and not thread.is_alive():
            raise FeedbackDeviceError("the terminal key reader stopped")

    def disconnect(self) -> None:
        listener, self._listener = getattr(self, "_listener", None), None
        if listener is not None:
            listener.stop()
