"""The error a config raises for a value that cannot work, shaped so lerobot's command lines print it."""

from __future__ import annotations

from draccus.utils import DecodingError


class ConfigError(DecodingError):
    """A setting that cannot work; the message names the flag and the fix.

    A draccus DecodingError, not a ValueError: draccus replaces a ValueError raised while it builds a config with
    "Couldn't instantiate class ..." and drops the message, whereas lerobot's CLI parser prints a DecodingError
    as `error: <message>` and exits with 1, so lerobot-train, lerobot-eval and our own CLIs show the message.
    """

    def __init__(self, message: str):
        super().__init__((), message)
        self.args = (message,)
