"""The event format that scripted files, stdin and socket clients send (one JSON object per line).

    {"step": 120, "token": "too_left", "magnitude": 0.02, "arm": "left"}   # at control step 120
    {"t": 2.5, "token": "too_high", "vector": [0, 0, 0.03, 0, 0, 0]}      # 2.5 s into the episode
    {"step": 200, "key": "a"}                                                # as if key `a` was pressed
    {"episode": 1, "step": 0, "token": "none"}                               # only in episode 1
A directional token without magnitude/vector means one step; `none` clears. Socket events apply on
arrival and ignore step/t.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

from lerobot_orpa.feedback import DIRECTIONS, ROTATIONS, Feedback, FeedbackError

from .keymap import MagnitudeSteps

FIELDS = {"episode", "step", "t", "key", "token", "magnitude", "vector", "arm"}


@dataclass(frozen=True)
class FeedbackEvent:
    episode: int | None
    step: int | None
    t: float | None
    key: str | None
    feedback: Feedback | None


def parse_event(obj: object, where: str, steps: MagnitudeSteps) -> FeedbackEvent:
    """One event from its JSON object; `where` (file:line) goes into every error."""
    if not isinstance(obj, dict):
        raise ValueError(f"{where}: a feedback event is a JSON object, got {obj!r}")
    unknown = set(obj) - FIELDS
    if unknown:
        raise ValueError(f"{where}: unknown event fields {sorted(unknown)}; use {sorted(FIELDS)}")
    if ("key" in obj) == ("token" in obj):
        raise ValueError(f"{where}: give exactly one of `key` (a keymap key) or `token` (a feedback word)")
    if "step" in obj and "t" in obj:
        raise ValueError(f"{where}: give `step` (control step) or `t` (seconds), not both")
    for name in ("episode", "step"):
        if name in obj and (not isinstance(obj[name], int) or obj[name] < 0):
            raise ValueError(f"{where}: `{name}` must be a non-negative integer, got {obj[name]!r}")
    if "t" in obj and (not isinstance(obj["t"], (int, float)) or obj["t"] < 0):
        raise ValueError(f"{where}: `t` must be non-negative seconds, got {obj['t']!r}")
    feedback = None
    if "token" in obj:
        try:
            token, arm = obj["token"], obj.get("arm", 0)
            if "vector" in obj:
                feedback = Feedback(token, vector=obj["vector"], arm=arm)
            elif token in DIRECTIONS:
                default = steps.rotation_step if token in ROTATIONS else steps.translation_step
                feedback = Feedback.directional(token, float(obj.get("magnitude", default)), arm=arm)
            elif "magnitude" in obj:
                raise FeedbackError(f"token {token!r} has no direction; drop `magnitude`")
            else:
                feedback = Feedback(token, arm=arm)
        except (FeedbackError, TypeError) as e:
            raise ValueError(f"{where}: {e}") from e
    elif not isinstance(obj["key"], str) or not obj["key"]:
        raise ValueError(f"{where}: `key` must be a key name such as \"a\" or \"space\"")
    return FeedbackEvent(obj.get("episode"), obj.get("step"), obj.get("t"), obj.get("key"), feedback)


def parse_events(text: str, source: str, steps: MagnitudeSteps) -> list[FeedbackEvent]:
    """A JSON list of events, or JSON lines (blank lines and `#` comments skipped)."""
    stripped = text.strip()
    if stripped.startswith("["):
        try:
            items = json.loads(stripped)
        except json.JSONDecodeError as e:
            raise ValueError(f"{source}: not valid JSON ({e})") from e
        return [parse_event(o, f"{source}[{i}]", steps) for i, o in enumerate(items)]
    events = []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"{source}:{n}: not valid JSON ({e})") from e
        events.append(parse_event(obj, f"{source}:{n}", steps))
    return events
