"""`--feedback.*`: which operator-feedback device a session reads (draccus choice, lerobot style)."""

from __future__ import annotations

from dataclasses import dataclass

import draccus

from lerobot_orpa.errors import ConfigError

from .events import EventError, EventsFileError, FeedbackEvent, read_events
from .keymap import MagnitudeSteps


@dataclass
class FeedbackDeviceConfig(draccus.ChoiceRegistry):
    """translation_step / rotation_step: the error one key press of a word says (m / rad); Shift+key says
    shift_steps steps. A press again is a further correction, which the policy adds up."""

    translation_step: float = 0.01
    rotation_step: float = 0.05
    shift_steps: int = 5

    def __post_init__(self):
        _ = self.steps  # MagnitudeSteps checks the --feedback.*_step(s) flags

    @property
    def type(self) -> str:
        return self.get_choice_name(self.__class__)

    @property
    def steps(self) -> MagnitudeSteps:
        return MagnitudeSteps(self.translation_step, self.rotation_step, self.shift_steps)

    def validate(self) -> None:
        """Read and check the device's input now, so bad input stops a session before its robot and policy are
        set up; default: nothing to read ahead."""


@FeedbackDeviceConfig.register_subclass("none")
@dataclass
class NoFeedbackDeviceConfig(FeedbackDeviceConfig):
    """No operator: every frame says `none`."""


@FeedbackDeviceConfig.register_subclass("keyboard")
@dataclass
class KeyboardFeedbackDeviceConfig(FeedbackDeviceConfig):
    """Keys from this terminal (raw TTY, works over SSH) or, with a display, a global key listener."""


@FeedbackDeviceConfig.register_subclass("scripted")
@dataclass
class ScriptedFeedbackDeviceConfig(FeedbackDeviceConfig):
    """Events from a JSON-lines file (or a JSON list; `-` reads them from stdin), by step or time."""

    path: str = ""

    def __post_init__(self):
        super().__post_init__()
        if not self.path:
            raise ConfigError("--feedback.path is empty; give the events file (JSON lines) or - for stdin")
        self._script: list[FeedbackEvent] | None = None

    def validate(self) -> None:
        """Raises ConfigError, which lerobot's parser prints as the message itself."""
        try:
            self.script()
        except (EventError, EventsFileError) as e:
            raise ConfigError(str(e)) from e

    def script(self) -> list[FeedbackEvent]:
        """The events at --feedback.path, read and checked once (stdin can be read only once)."""
        if self._script is None:
            self._script = read_events(self.path, self.steps)
        return self._script


@FeedbackDeviceConfig.register_subclass("socket")
@dataclass
class SocketFeedbackDeviceConfig(FeedbackDeviceConfig):
    """JSON-lines events from other front ends over a local TCP socket, applied as they arrive."""

    host: str = "127.0.0.1"
    port: int = 5557

    def __post_init__(self):
        super().__post_init__()
        if not 0 <= self.port < 65536:
            raise ConfigError(f"--feedback.port={self.port}; use a TCP port in 0..65535 (0 = any free port)")
