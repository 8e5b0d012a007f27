"""Operator feedback devices: what the person says about the robot's error, as lerobot_orpa.core.feedback.Feedback."""

from .configs import (
    FeedbackDeviceConfig,
    KeyboardFeedbackDeviceConfig,
    NoFeedbackDeviceConfig,
    ScriptedFeedbackDeviceConfig,
    SocketFeedbackDeviceConfig,
)
from .device import FeedbackDevice, FeedbackDeviceError, NoFeedbackDevice
from .events import EventError, FeedbackEvent, parse_events
from .keyboard import KeyboardFeedbackDevice
from .keymap import ARM_KEYS, CLEAR_KEYS, HELP, KEYMAP, RECORDING_KEYS, SENTENCE_KEY, KeyFeedback, MagnitudeSteps
from .scripted import ScriptedFeedbackDevice
from .socket_device import SocketFeedbackDevice


def make_feedback_device(cfg: FeedbackDeviceConfig, events: dict | None = None) -> FeedbackDevice:
    """The device `cfg` names; `events` are lerobot's recording-control flags its keys may set. A script is
    read and checked here (or earlier, by cfg.validate())."""
    steps = cfg.steps
    if isinstance(cfg, KeyboardFeedbackDeviceConfig):
        return KeyboardFeedbackDevice(steps, events)
    if isinstance(cfg, ScriptedFeedbackDeviceConfig):
        return ScriptedFeedbackDevice(events=cfg.script(), steps=steps, recording_events=events)
    if isinstance(cfg, SocketFeedbackDeviceConfig):
        return SocketFeedbackDevice(cfg.host, cfg.port, steps=steps, events=events)
    return NoFeedbackDevice(steps, events)


__all__ = [
    "ARM_KEYS",
    "CLEAR_KEYS",
    "EventError",
    "HELP",
    "KEYMAP",
    "RECORDING_KEYS",
    "SENTENCE_KEY",
    "FeedbackDevice",
    "FeedbackDeviceConfig",
    "FeedbackDeviceError",
    "FeedbackEvent",
    "KeyFeedback",
    "KeyboardFeedbackDevice",
    "KeyboardFeedbackDeviceConfig",
    "MagnitudeSteps",
    "NoFeedbackDevice",
    "NoFeedbackDeviceConfig",
    "ScriptedFeedbackDeviceConfig",
    "SocketFeedbackDeviceConfig",
    "make_feedback_device",
    "parse_events",
]
