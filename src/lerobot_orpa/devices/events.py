"""The event format that scripted files, stdin and socket clients send (one JSON object per line).

    {"step": 120, "token": "too_left", "magnitude": 0.02, "arm": "left"}   # at control step 120
    {"t": 2.5, "token": "too_high", "vector": [0, 0, 0.03, 0, 0, 0]}      # 2.5 s into the episode
    {"step": 200, "key": "a"}                                                # as if key `a` was pressed
    {"episode": 1, "step": 0, "token": "none"}                               # only in episode 1
    {"t": 4.0, "text": "a bit more to the left"}                             # a sentence the person said
A directional token without magnitude/vector means one step; `none` clears. A `text` is parsed where it is
read (lerobot_orpa.language.parse_feedback); one that is not understood is still an event: it changes nothing
and is recorded as said. Socket events apply on arrival and ignore step/t. Every event is checked where it
is read (parse_event), so a script with a bad line stops before the session starts and a bad socket line is
refused, each naming where it came from.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from lerobot_orpa.core.feedback import DATASET_FEATURES, DIRECTIONS, FEEDBACK_VECTOR, ROTATIONS, Feedback, FeedbackError
from lerobot_orpa.errors import OrpaError
from lerobot_orpa.language import ParsedFeedback, parse_feedback

from .keymap import ARM_KEYS, CLEAR_KEYS, KEYMAP, RECORDING_KEYS, SENTENCE_KEY, MagnitudeSteps, is_mapped

FIELDS = {"episode", "step", "t", "key", "token", "text", "magnitude", "vector", "arm"}
AXES = DATASET_FEATURES[FEEDBACK_VECTOR]["names"]


class EventError(OrpaError, ValueError):
    """A feedback event that cannot be used; the message starts with where it was read (file:line, peer)."""


class EventsFileError(OrpaError, FileNotFoundError):
    """--feedback.path names no file."""


@dataclass(frozen=True)
class FeedbackEvent:
    episode: int | None
    step: int | None
    t: float | None
    key: str | None
    feedback: Feedback | None
    sentence: ParsedFeedback | None = None  # a `text` event, parsed


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)  # JSON true is a Python int


def _is_finite(value: int | float) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond any float
        return False


def _number(obj: dict, name: str, where: str) -> float:
    value = obj[name]
    if not _is_number(value):
        raise EventError(f"{where}: `{name}` must be a number, got {value!r}")
    if not _is_finite(value):
        raise EventError(f"{where}: `{name}` must be a finite number, got {value!r}")
    return float(value)


def _vector(obj: dict, token: str, where: str) -> list[float]:
    """The 6 finite numbers of `vector`; for a directional word its component along the word's axis must
    point the word's way (too_left: dx < 0), since the vector is the error the word names."""
    vector = obj["vector"]
    if not isinstance(vector, list) or len(vector) != len(AXES) or not all(_is_number(v) for v in vector):
        raise EventError(f"{where}: `vector` is {vector!r}; give {len(AXES)} numbers ({', '.join(AXES)})")
    if not all(_is_finite(v) for v in vector):
        raise EventError(f"{where}: `vector` must be finite, got {vector!r}")
    if token in DIRECTIONS:
        axis = int(abs(DIRECTIONS[token]).argmax())
        sign = float(DIRECTIONS[token][axis])
        if vector[axis] * sign <= 0:
            raise EventError(
                f"{where}: `vector` {vector} does not point {token!r}: its {AXES[axis]} must be "
                f"{'positive' if sign > 0 else 'negative'}; flip its sign or use the opposite word"
            )
    return [float(v) for v in vector]


def parse_event(obj: object, where: str, steps: MagnitudeSteps) -> FeedbackEvent:
    """One event from its JSON object; `where` (file:line) goes into every error (EventError)."""
    if not isinstance(obj, dict):
        raise EventError(f"{where}: a feedback event is a JSON object, got {obj!r}")
    unknown = set(obj) - FIELDS
    if unknown:
        raise EventError(f"{where}: unknown event fields {sorted(unknown)}; use {sorted(FIELDS)}")
    if sum(name in obj for name in ("key", "token", "text")) != 1:
        raise EventError(
            f"{where}: give exactly one of `key` (a keymap key), `token` (a feedback word) or `text` (what the "
            "person said, parsed into the feedback)"
        )
    if "step" in obj and "t" in obj:
        raise EventError(f"{where}: give `step` (control step) or `t` (seconds), not both")
    for name in ("episode", "step"):
        if name in obj and (isinstance(obj[name], bool) or not isinstance(obj[name], int) or obj[name] < 0):
            raise EventError(f"{where}: `{name}` must be a non-negative integer, got {obj[name]!r}")
    if "t" in obj and _number(obj, "t", where) < 0:
        raise EventError(f"{where}: `t` must be non-negative seconds, got {obj['t']!r}")
    if "key" in obj:
        return FeedbackEvent(obj.get("episode"), obj.get("step"), obj.get("t"), _key(obj, where), None)
    if "text" in obj:
        return FeedbackEvent(obj.get("episode"), obj.get("step"), obj.get("t"), None, None, _sentence(obj, where))
    token, arm = obj["token"], obj.get("arm", 0)
    if not isinstance(token, str):
        raise EventError(f'{where}: `token` must be a feedback word such as "too_left", got {token!r}')
    if not isinstance(arm, (str, int)) or isinstance(arm, bool):
        raise EventError(f'{where}: `arm` must be "both", "left", "right" or 0, 1, 2, got {arm!r}')
    try:
        if "vector" in obj:
            if "magnitude" in obj:
                raise FeedbackError("give `magnitude` (the size along the word) or `vector`, not both")
            feedback = Feedback(token, vector=_vector(obj, token, where), arm=arm)
        elif token in DIRECTIONS:
            magnitude = steps.rotation_step if token in ROTATIONS else steps.translation_step
            if "magnitude" in obj:
                magnitude = _number(obj, "magnitude", where)
                if magnitude <= 0:
                    raise FeedbackError(
                        f"`magnitude` must be positive, got {obj['magnitude']!r}: the word carries the sign "
                        "(too_left / too_right, ...)"
                    )
            feedback = Feedback.directional(token, magnitude, arm=arm)
        elif "magnitude" in obj:
            raise FeedbackError(f"token {token!r} has no direction; drop `magnitude`")
        else:
            feedback = Feedback(token, arm=arm)
    except FeedbackError as e:
        raise EventError(f"{where}: {e}") from e
    return FeedbackEvent(obj.get("episode"), obj.get("step"), obj.get("t"), None, feedback)


def _key(obj: dict, where: str) -> str:
    key = obj["key"]
    if not isinstance(key, str) or not key:
        raise EventError(f'{where}: `key` must be a key name such as "a" or "space", got {key!r}')
    if key.lower() == SENTENCE_KEY:
        raise EventError(
            f"{where}: key {key!r} opens a sentence on the keyboard only; send the sentence as a `text` event"
        )
    if not is_mapped(key):
        raise EventError(
            f"{where}: key {key!r} is not mapped; use a feedback key ({'/'.join(KEYMAP)}, upper case = Shift), "
            f"a clear key ({'/'.join(CLEAR_KEYS)}), an arm key ({'/'.join(ARM_KEYS)}) or a recording key "
            f"({'/'.join(RECORDING_KEYS)})"
        )
    extra = sorted({"magnitude", "vector", "arm"} & set(obj))
    if extra:
        raise EventError(
            f"{where}: a `key` event is one key press and takes no {extra}; send a `token` event with them, "
            "or the arm keys 0/1/2"
        )
    return key


def _sentence(obj: dict, where: str) -> ParsedFeedback:
    text = obj["text"]
    if not isinstance(text, str) or not text.strip():
        raise EventError(f'{where}: `text` must be what the person said, such as "too left", got {text!r}')
    extra = sorted({"magnitude", "vector", "arm"} & set(obj))
    if extra:
        raise EventError(
            f"{where}: a `text` event is a sentence and takes no {extra}; say them in the sentence, or send a "
            "`token` event with them"
        )
    return parse_feedback(text)


def load_json(text: str, where: str) -> object:
    """json.loads, with errors that name `where`; NaN / Infinity parse and are refused by parse_event."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise EventError(f"{where}: not valid JSON ({e})") from e
    except RecursionError as e:
        raise EventError(f"{where}: JSON nested too deeply; send one flat event object") from e


def parse_line(line: bytes | str, where: str, steps: MagnitudeSteps) -> FeedbackEvent | None:
    """One JSON line (bytes are decoded as UTF-8); None for a blank line or a `#` comment."""
    if isinstance(line, bytes):
        try:
            line = line.decode("utf-8")
        except UnicodeDecodeError as e:
            raise EventError(f"{where}: not UTF-8 text ({e})") from e
    if not line.strip() or line.lstrip().startswith("#"):
        return None
    return parse_event(load_json(line, where), where, steps)


def parse_events(text: str | bytes, source: str, steps: MagnitudeSteps) -> list[FeedbackEvent]:
    """A JSON list of events (errors name `source[i]`), or JSON lines (`source:line`; blank lines and `#`
    comments skipped)."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as e:
            line = text[: e.start].count(b"\n") + 1
            raise EventError(f"{source}:{line}: not UTF-8 text ({e})") from e
    stripped = text.strip()
    if stripped.startswith("["):
        items = load_json(stripped, source)
        return [parse_event(o, f"{source}[{i}]", steps) for i, o in enumerate(items)]
    events = (parse_line(line, f"{source}:{n}", steps) for n, line in enumerate(text.split("\n"), 1))
    return [e for e in events if e is not None]


def read_events(path: str, steps: MagnitudeSteps) -> list[FeedbackEvent]:
    """The events of the file at `path` (`-`: all of stdin, read now), checked."""
    if path == "-":
        return parse_events(sys.stdin.buffer.read(), "<stdin>", steps)
    file = Path(path)
    if not file.is_file():
        raise EventsFileError(f"--feedback.path={path}: no such events file")
    return parse_events(file.read_bytes(), str(file), steps)
