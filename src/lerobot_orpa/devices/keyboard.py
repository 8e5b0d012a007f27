"""Operator feedback from the keyboard, headless-safe.

Reuses lerobot's key listener (lerobot.utils.keyboard_input.create_key_listener): a global pynput
listener where a display can be captured, else lerobot's TerminalKeyListener, which reads this terminal
in cbreak mode (works over SSH, no display). One listener serves both the feedback keys and lerobot's
recording controls, so the two never race for stdin.
"""

from __future__ import annotations

import logging

from lerobot.utils.keyboard_input import create_key_listener

from .device import FeedbackDevice, FeedbackDeviceError
from .keymap import HELP

logger = logging.getLogger(__name__)


class KeyboardFeedbackDevice(FeedbackDevice):
    def connect(self) -> None:
        self._listener = create_key_listener(self.press, controls_help=HELP)
        if self._listener is None:
            logger.warning("operator feedback: no keyboard to read (no display, stdin is not a terminal)")
        else:
            print(HELP, flush=True)

    def _update(self, step: int) -> None:
        thread = getattr(getattr(self, "_listener", None), "_thread", None)
        if thread is not None and not thread.is_alive():
            raise FeedbackDeviceError("the terminal key reader stopped")

    def disconnect(self) -> None:
        listener, self._listener = getattr(self, "_listener", None), None
        if listener is not None:
            listener.stop()
