"""The package's one error family: everything it raises on purpose is an `OrpaError`.

A CLI catches `OrpaError` and prints its message; so can a user's script. Each message names the field or value
and the fix. Subpackages define their own errors under it (kinematics.KinematicsError, feedback.FeedbackError,
...), keeping the builtin they replace as a second base so `except ValueError` still catches them.
"""

from __future__ import annotations

from collections.abc import Callable

from draccus.utils import DecodingError


class OrpaError(Exception):
    """Base of every error lerobot_orpa raises on purpose."""


class ConfigError(OrpaError, DecodingError):
    """A setting that cannot work; the message names the flag and the fix.

    A draccus DecodingError, not a ValueError: draccus replaces a ValueError raised while it builds a config with
    "Couldn't instantiate class ..." and drops the message, whereas lerobot's CLI parser prints a DecodingError
    as `error: <message>` and exits with 1, so lerobot-train, lerobot-eval and our own CLIs show the message.
    """

    def __init__(self, message: str):
        DecodingError.__init__(self, (), message)
        self.args = (message,)


class OutputExistsError(OrpaError, FileExistsError):
    """An output folder is already there and the run was not told to replace it; nothing was touched."""


def run_cli(prog: str, cli: Callable[[], object]) -> None:
    """Call a `parser.wrap()`-ed CLI function; an OrpaError becomes one line `<prog>: error: <message>` and exit
    status 1, not a traceback (lerobot's parser already prints a bad flag so)."""
    try:
        cli()
    except OrpaError as e:
        raise SystemExit(f"{prog}: error: {e}") from e
