"""Operator feedback devices: the keymap, the scripted and socket sources, and failure handling."""

import io
import json
import logging
import socket
import sys
import time

import numpy as np
import pytest

from lerobot_orpa.core.feedback import DIRECTIONS, NO_FEEDBACK, VOCAB
from lerobot_orpa.devices import (
    ARM_KEYS,
    CLEAR_KEYS,
    HELP,
    KEYMAP,
    RECORDING_KEYS,
    SENTENCE_KEY,
    EventError,
    FeedbackDevice,
    KeyboardFeedbackDevice,
    KeyFeedback,
    MagnitudeSteps,
    ScriptedFeedbackDeviceConfig,
    SocketFeedbackDeviceConfig,
    make_feedback_device,
    parse_events,
)
from lerobot_orpa.devices.events import EventsFileError
from lerobot_orpa.devices.scripted import ScriptedFeedbackDevice
from lerobot_orpa.devices.socket_device import SocketFeedbackDevice
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.language import parse_feedback

STEPS = MagnitudeSteps(translation_step=0.01, rotation_step=0.05, shift_steps=3)


def test_keymap_covers_every_word_and_leaves_lerobots_keys_alone():
    assert set(KEYMAP.values()) == set(VOCAB) - {"none"}
    assert not set(KEYMAP) & set(RECORDING_KEYS)


def test_each_press_of_a_word_says_one_step_and_shift_says_shift_steps_whatever_came_before():
    keys = KeyFeedback(STEPS)
    first = keys.press("a", NO_FEEDBACK)
    np.testing.assert_allclose(first.vector, DIRECTIONS["too_left"] * 0.01)
    again = keys.press("a", first)  # the policy adds the repeat up; the press itself is one step again
    np.testing.assert_allclose(again.vector, DIRECTIONS["too_left"] * 0.01)
    np.testing.assert_allclose(keys.press("A", again).vector, DIRECTIONS["too_left"] * 0.03)  # Shift: 3 steps
    cw = keys.press("c", again)  # a rotation word: one rotation step
    assert cw.token == "too_cw"
    np.testing.assert_allclose(cw.vector, DIRECTIONS["too_cw"] * 0.05)


def test_arm_keys_say_the_word_in_force_again_for_their_arm_and_clear_says_none():
    keys = KeyFeedback(STEPS)
    assert keys.press("2", NO_FEEDBACK) is None  # nothing in force: only the arm of the next word
    high = keys.press("h", NO_FEEDBACK)
    assert (high.token, high.arm) == ("too_high", 2)
    moved = keys.press("1", high)
    assert (moved.token, moved.arm) == ("too_high", 1)
    np.testing.assert_array_equal(moved.vector, high.vector)
    good = keys.press("g", moved)
    assert (good.token, good.arm) == ("good", 1) and not good.vector.any()
    assert keys.press("space", good) is NO_FEEDBACK
    with pytest.raises(ValueError, match="'z' is not a feedback key"):
        keys.press("z", NO_FEEDBACK)


def test_every_press_of_a_word_good_or_clear_key_is_a_new_utterance_numbered_in_the_episode():
    device = KeyboardFeedbackDevice(STEPS)
    device.start_episode(0)
    assert device.poll(0).utterance == 0
    seen = []
    for step, key in enumerate(["a", None, "a", "space", "space", "1", "g", "2", "z"], 1):
        if key is not None:
            device.press(key)
        feedback = device.poll(step)
        seen.append((feedback.token, feedback.arm, feedback.utterance))
    assert seen == [
        ("too_left", 0, 1),
        ("too_left", 0, 1),  # held: the same utterance
        ("too_left", 0, 2),  # the same key again: a new utterance
        ("none", 0, 3),
        ("none", 0, 4),  # a clear key again is one too
        ("none", 0, 4),  # an arm key with nothing in force says nothing
        ("good", 1, 5),  # ... but picks the arm of the next word
        ("good", 2, 6),  # an arm key with a word in force says it again for that arm
        ("good", 2, 6),  # an unmapped key says nothing
    ]
    device.start_episode(1)
    assert device.poll(0) is NO_FEEDBACK and NO_FEEDBACK.utterance == 0
    device.press("d")
    assert (device.poll(1).token, device.poll(2).utterance) == ("too_right", 1)  # numbered from 1 again


def test_utterances_said_within_one_step_reach_the_policy_at_successive_steps_in_order():
    device = KeyboardFeedbackDevice(STEPS)
    device.start_episode(0)
    for key in ("a", "a", "h"):
        device.press(key)
    seen = [device.poll(step) for step in range(4)]
    assert [(f.token, f.utterance) for f in seen] == [
        ("too_left", 1),
        ("too_left", 2),
        ("too_high", 3),
        ("too_high", 3),
    ]


def test_recording_keys_set_lerobots_events_not_feedback():
    events = {"exit_early": False, "rerecord_episode": False, "stop_recording": False}
    device = FeedbackDevice.__new__(FeedbackDevice)
    FeedbackDevice.__init__(device, STEPS, events)
    device.press("r")
    assert events["rerecord_episode"] and events["exit_early"]
    device.press("q")
    assert events["stop_recording"]
    assert device.poll(0) is NO_FEEDBACK


def test_scripted_events_apply_at_their_step_and_episode(tmp_path):
    path = tmp_path / "events.jsonl"
    path.write_text(
        "\n".join(
            json.dumps(e)
            for e in [
                {"step": 3, "token": "too_far", "magnitude": 0.03, "arm": "right"},
                {"step": 5, "key": "w"},  # the same word again: a new utterance of one step, same arm
                {"step": 7, "token": "none"},
                {"episode": 1, "step": 0, "token": "good"},
            ]
        )
    )
    device = make_feedback_device(ScriptedFeedbackDeviceConfig(path=str(path)))
    device.connect()
    device.start_episode(0)
    seen = [device.poll(s) for s in range(9)]
    assert [f.token for f in seen] == ["none"] * 3 + ["too_far"] * 4 + ["none"] * 2
    assert [f.utterance for f in seen] == [0] * 3 + [1] * 2 + [2] * 2 + [3] * 2
    np.testing.assert_allclose(seen[3].vector, [0, 0.03, 0, 0, 0, 0], atol=1e-7)
    np.testing.assert_allclose(seen[5].vector, [0, 0.01, 0, 0, 0, 0], atol=1e-7)
    assert seen[3].arm == seen[5].arm == 2
    device.start_episode(1)
    assert (device.poll(0).token, device.poll(1).utterance) == ("good", 1)
    device.start_episode(2)
    late = [device.poll(100) for _ in range(4)]  # the episode-less events ran again, one utterance a poll
    assert [(f.token, f.utterance) for f in late] == [("too_far", 1), ("too_far", 2), ("none", 3), ("none", 3)]


def test_a_repeated_scripted_event_is_a_new_utterance():
    events = parse_events(
        "\n".join(
            json.dumps(e)
            for e in [
                {"step": 1, "token": "too_left", "magnitude": 0.02, "arm": "left"},
                {"step": 3, "token": "too_left", "magnitude": 0.02, "arm": "left"},  # said again, word for word
                {"step": 5, "key": "a"},
                {"step": 7, "text": "too left"},
                {"step": 9, "text": "gibberish"},  # not understood: no utterance
                {"step": 10, "key": "2"},  # a word in force: said again for the right arm, as it was said
                {"step": 11, "token": "none"},
                {"step": 12, "token": "none"},
            ]
        ),
        "events.jsonl",
        STEPS,
    )
    device = ScriptedFeedbackDevice(events=events, steps=STEPS)
    device.start_episode(0)
    seen = [device.poll(step) for step in range(14)]
    assert [f.utterance for f in seen] == [0, 1, 1, 2, 2, 3, 3, 4, 4, 4, 5, 6, 7, 7]
    np.testing.assert_array_equal(seen[3].vector, seen[1].vector)
    assert seen[3].arm == seen[1].arm == 1
    np.testing.assert_allclose(seen[5].vector, DIRECTIONS["too_left"] * 0.01)  # one key step, for the left arm
    assert seen[5].arm == 1 and seen[7].token == parse_feedback("too left").token
    assert (seen[10].token, seen[10].arm) == (seen[7].token, 2)
    np.testing.assert_array_equal(seen[10].vector, seen[7].vector)
    assert [f.token for f in seen[11:]] == ["none"] * 3


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('{"step": 1, "token": "too_lefty"}', "events.jsonl:1: unknown feedback token 'too_lefty'"),
        ('{"step": 1}', "exactly one of `key`"),
        ('{"step": -2, "key": "a"}', "`step` must be a non-negative integer"),
        ('{"step": 1, "t": 2, "key": "a"}', "not both"),
        ('{"step": 1, "token": "good", "magnitude": 0.1}', "has no direction"),
        ('{"step": 1, "token": "too_low", "vector": [1, 2]}', "give 6"),
        ('{"step": 1, "token": "too_low", "arm": "middle"}', "unknown feedback arm"),
        ('{"stp": 1, "key": "a"}', "unknown event fields"),
        ("not json", "not valid JSON"),
    ],
)
def test_bad_events_name_the_line_and_the_fix(line, message):
    with pytest.raises(EventError, match=message.replace("(", r"\(").replace("[", r"\[")):
        parse_events(line, "events.jsonl", STEPS)


def test_missing_events_file_names_the_flag(tmp_path):
    with pytest.raises(EventsFileError, match="--feedback.path"):
        make_feedback_device(ScriptedFeedbackDeviceConfig(path=str(tmp_path / "nope.jsonl")))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"path": ""}, "--feedback.path is empty"),
        ({"path": "events.jsonl", "translation_step": 0.0}, "--feedback.translation_step"),
        ({"path": "events.jsonl", "shift_steps": 0}, "--feedback.shift_steps=0; give the steps Shift"),
    ],
)
def test_bad_device_flags_are_refused_as_the_config_is_built(kw, match):
    with pytest.raises(ConfigError, match=match):
        ScriptedFeedbackDeviceConfig(**kw)
    with pytest.raises(ConfigError, match="--feedback.port=70000"):
        SocketFeedbackDeviceConfig(port=70000)


DEEP = "[" * 100_000 + "]" * 100_000


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('{"step": 1, "key": "z"}', "key 'z' is not mapped; use a feedback key"),
        ('{"step": 1, "key": "Space"}', "key 'Space' is not mapped"),
        ('{"step": 1, "key": "a", "magnitude": 0.05}', "a `key` event is one key press and takes no ['magnitude']"),
        ('{"step": 1, "token": "too_left", "magnitude": -0.02}', "`magnitude` must be positive, got -0.02: the word"),
        ('{"step": 1, "token": "too_cw", "magnitude": 0}', "`magnitude` must be positive, got 0"),
        ('{"step": 1, "token": "too_left", "vector": [0.02, 0, 0, 0, 0, 0]}', "its dx must be negative"),
        ('{"step": 1, "token": "too_left", "vector": [-1, 0, 0, 0, 0, 0], "magnitude": 1}', "or `vector`, not both"),
        ('{"step": 1, "token": "tilted_up", "vector": [0, 0, 0, 0, 0.1, 0]}', "its dpitch must be negative"),
        ('{"t": NaN, "key": "a"}', "`t` must be a finite number, got nan"),
        ('{"t": Infinity, "key": "a"}', "`t` must be a finite number, got inf"),
        ('{"step": NaN, "key": "a"}', "`step` must be a non-negative integer, got nan"),
        ('{"step": true, "key": "a"}', "`step` must be a non-negative integer, got True"),
        ('{"step": 1, "token": "too_far", "magnitude": NaN}', "`magnitude` must be a finite number, got nan"),
        ('{"step": 1, "token": "too_far", "magnitude": 1e999}', "`magnitude` must be a finite number, got inf"),
        ('{"step": 1, "token": "too_far", "magnitude": -Infinity}', "`magnitude` must be a finite number, got -inf"),
        ('{"step": 1, "token": "too_far", "magnitude": "big"}', "`magnitude` must be a number, got 'big'"),
        ('{"step": 1, "token": "too_far", "magnitude": true}', "`magnitude` must be a number, got True"),
        ('{"step": 1, "token": "too_far", "vector": [0, NaN, 0, 0, 0, 0]}', "`vector` must be finite"),
        ('{"step": 1, "token": "too_far", "vector": [0, "big", 0, 0, 0, 0]}', "`vector` is [0, 'big', 0, 0, 0, 0]"),
        ('{"step": 1, "token": "too_far", "vector": [[0, 1, 0], [0, 0, 0]]}', "; give 6 numbers (dx, dy, dz"),
        ('{"step": 1, "token": true}', "`token` must be a feedback word"),
        ('{"step": 1, "token": "too_far", "arm": true}', "`arm` must be"),
        (DEEP, "JSON nested too deeply"),
    ],
)
def test_a_bad_line_in_an_events_file_is_refused_when_the_file_is_read_naming_file_line_and_field(
    tmp_path, line, message
):
    path = tmp_path / "events.jsonl"
    path.write_text('{"step": 0, "key": "a"}\n' + line + "\n")
    with pytest.raises(EventError) as error:
        make_feedback_device(ScriptedFeedbackDeviceConfig(path=str(path)))
    assert str(error.value).startswith(f"{path}:2: ")
    assert message in str(error.value)


def test_an_events_file_that_is_not_utf8_names_the_line(tmp_path):
    path = tmp_path / "events.jsonl"
    path.write_bytes(b'{"step": 0, "key": "a"}\n{"step": 1, "key": "\xff"}\n')
    with pytest.raises(EventError, match=f"^{path}:2: not UTF-8 text"):
        make_feedback_device(ScriptedFeedbackDeviceConfig(path=str(path)))


def test_a_bad_event_in_a_json_list_names_its_index(tmp_path):
    path = tmp_path / "events.json"
    path.write_text('[{"step": 0, "key": "a"},\n {"t": NaN, "key": "a"}]')
    with pytest.raises(EventError, match=rf"^{path}\[1\]: `t` must be a finite number, got nan"):
        make_feedback_device(ScriptedFeedbackDeviceConfig(path=str(path)))


def test_good_events_pass_the_checks(tmp_path):
    events = parse_events(
        "\n".join(
            [
                '{"step": 0, "key": "A"}',  # Shift+a
                '{"step": 1, "key": "n"}',  # lerobot's next-episode key
                '{"step": 2, "key": "backspace"}',
                '{"step": 3, "key": "2"}',
                '{"t": 0.5, "token": "too_left", "vector": [-0.01, 0.02, 0, 0, 0, 0.1]}',  # left is its dx
                '{"step": 4, "token": "tilted_up", "magnitude": 0.1, "arm": 1}',
                '{"step": 5, "token": "good", "vector": [0.001, 0, 0, 0, 0, 0]}',
            ]
        ),
        "events.jsonl",
        STEPS,
    )
    assert [e.key for e in events[:4]] == ["A", "n", "backspace", "2"]
    np.testing.assert_allclose(events[4].feedback.vector, [-0.01, 0.02, 0, 0, 0, 0.1], atol=1e-7)
    np.testing.assert_allclose(events[5].feedback.vector, DIRECTIONS["tilted_up"] * 0.1, atol=1e-7)


def test_events_from_stdin_are_read_and_checked_when_the_device_is_made(monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b'{"step": 2, "token": "too_high"}\n')))
    cfg = ScriptedFeedbackDeviceConfig(path="-")
    cfg.validate()
    assert sys.stdin.read() == ""  # all of it was read up front
    device = make_feedback_device(cfg)  # from what validate() read
    device.start_episode(0)
    assert [device.poll(s).token for s in range(4)] == ["none", "none", "too_high", "too_high"]

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b'{"step": 2, "key": "x"}\n')))
    with pytest.raises(ConfigError, match="^<stdin>:1: key 'x' is not mapped"):
        ScriptedFeedbackDeviceConfig(path="-").validate()


def _wait_for(device, token, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        feedback = device.poll(0)
        if feedback.token == token:
            return feedback
        time.sleep(0.01)
    raise AssertionError(f"no {token} within {timeout} s")


def test_socket_clients_send_events_and_bad_lines_are_skipped(caplog):
    device = make_feedback_device(SocketFeedbackDeviceConfig(port=0))
    assert isinstance(device, SocketFeedbackDevice)
    device.connect()
    try:
        with socket.create_connection(("127.0.0.1", device.port)) as client:
            client.sendall(b"garbage\n" + json.dumps({"token": "tilted_up", "arm": 1}).encode() + b"\n")
            feedback = _wait_for(device, "tilted_up")
            np.testing.assert_allclose(feedback.vector, DIRECTIONS["tilted_up"] * 0.05)
            client.sendall(b'{"key": "space"}\n')
            _wait_for(device, "none")
        assert "skipped a bad socket event" in caplog.text
        assert not device.failed
    finally:
        device.disconnect()


def test_the_socket_reader_survives_any_bytes_and_names_the_peer_and_line(caplog):
    device = make_feedback_device(SocketFeedbackDeviceConfig(port=0))
    device.connect()
    try:
        with socket.create_connection(("127.0.0.1", device.port)) as client:
            peer = "{}:{}".format(*client.getsockname())
            client.sendall(
                b'{"key": "\xff\xfe"}\n'
                + DEEP.encode()
                + b"\n"
                + b'{"key": "z"}\n'
                + b'{"token": "too_far", "magnitude": NaN}\n'
                + json.dumps({"token": "too_high", "magnitude": 0.03}).encode()
                + b"\n"
            )
            feedback = _wait_for(device, "too_high")
            np.testing.assert_allclose(feedback.vector, DIRECTIONS["too_high"] * 0.03, atol=1e-7)
            client.sendall(b'{"key": "space"}\n')
            _wait_for(device, "none")
        assert not device.failed
        warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
        assert f"{peer} line 1: not UTF-8 text" in warnings[0]
        assert f"{peer} line 2: JSON nested too deeply" in warnings[1]
        assert f"{peer} line 3: key 'z' is not mapped" in warnings[2]
        assert f"{peer} line 4: `magnitude` must be a finite number" in warnings[3]
    finally:
        device.disconnect()


def _wait_for_utterance(device, utterance, timeout=5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        feedback = device.poll(0)
        if feedback.utterance >= utterance:
            return feedback
        time.sleep(0.01)
    raise AssertionError(f"no utterance {utterance} within {timeout} s")


def test_a_repeated_socket_message_is_a_new_utterance():
    device = make_feedback_device(SocketFeedbackDeviceConfig(port=0))
    device.connect()
    device.start_episode(0)
    line = json.dumps({"token": "too_close", "magnitude": 0.02}).encode() + b"\n"
    try:
        with socket.create_connection(("127.0.0.1", device.port)) as client:
            client.sendall(line)
            first = _wait_for_utterance(device, 1)
            client.sendall(line + line)  # the same message twice, at once: two more utterances
            second = _wait_for_utterance(device, 2)
            third = _wait_for_utterance(device, 3)
        assert [f.utterance for f in (first, second, third)] == [1, 2, 3]
        for feedback in (first, second, third):
            assert feedback.token == "too_close"
            np.testing.assert_allclose(feedback.vector, DIRECTIONS["too_close"] * 0.02, atol=1e-7)
    finally:
        device.disconnect()


class BrokenDevice(ScriptedFeedbackDevice):
    """A source that dies at step 4 (as a lost terminal or a crashed front end would)."""

    def _update(self, step):
        if step >= 4:
            raise OSError("input/output error")
        super()._update(step)


def test_a_failing_device_logs_once_and_answers_none_from_then_on(caplog):
    device = BrokenDevice(events=parse_events('{"step": 1, "token": "too_low"}', "x", STEPS))
    device.connect()
    device.start_episode(0)
    with caplog.at_level(logging.ERROR):
        tokens = [device.poll(s).token for s in range(8)]
    assert tokens == ["none", "too_low", "too_low", "too_low"] + ["none"] * 4
    assert device.failed
    assert caplog.text.count("operator feedback device failed (OSError: input/output error)") == 1


# Sentences: the tests hold for any grammar behind lerobot_orpa.language.parse_feedback, as long as it reads the
# vocabulary's own words ("too left", "good") and not "gibberish".


NAMED_KEYS = {"enter", "esc", "backspace", "space", "right"}


def type_keys(device: KeyboardFeedbackDevice, *keys: str) -> None:
    """Feed keys as lerobot's listeners name them: a named key as it is, other strings character by character."""
    for key in keys:
        for name in [key] if key in NAMED_KEYS else key:
            device.key("space" if name == " " else name)


def test_the_sentence_key_is_free_and_in_the_help():
    assert SENTENCE_KEY not in KEYMAP and SENTENCE_KEY not in RECORDING_KEYS
    assert SENTENCE_KEY not in CLEAR_KEYS and SENTENCE_KEY not in ARM_KEYS
    assert f"{SENTENCE_KEY} type a sentence (Enter sends it, Esc cancels)" in HELP


def test_a_typed_sentence_takes_effect_at_the_next_poll_and_is_said_once(capsys):
    events = {"exit_early": False, "rerecord_episode": False, "stop_recording": False}
    device = KeyboardFeedbackDevice(STEPS, events)
    device.start_episode(0)
    assert device.poll(0) is NO_FEEDBACK
    type_keys(device, "t", "too", "space", "lefx", "backspace", "t")
    assert device.line == "too left"
    assert device.poll(1) is NO_FEEDBACK and device.said == []  # not sent yet
    type_keys(device, "enter")
    feedback = device.poll(2)
    assert feedback.token == parse_feedback("too left").token == "too_left"
    assert device.said == ["too left"]
    assert device.poll(3) is feedback and device.said == []  # in force, but said at step 2 only
    assert device.line is None
    assert capsys.readouterr().out == "say> too lefx\b \bt\n"  # echoed, as the terminal reader does not
    assert not any(events.values())  # the t, o, e, l of the sentence are not lerobot's keys


def test_keys_inside_a_sentence_are_text_and_esc_cancels_it():
    events = {"exit_early": False, "rerecord_episode": False, "stop_recording": False}
    device = KeyboardFeedbackDevice(STEPS, events)
    device.start_episode(0)
    type_keys(device, "a")  # too_left, one step
    type_keys(device, "T", "next quit", "right", "esc")  # Shift+t opens a line too; arrows are not text
    assert not any(events.values())
    assert device.line is None
    feedback = device.poll(0)
    assert feedback.token == "too_left" and device.said == []
    np.testing.assert_allclose(feedback.vector, DIRECTIONS["too_left"] * 0.01)
    type_keys(device, "t", "enter")  # an empty line says nothing
    assert device.poll(1) is feedback and device.said == []
    type_keys(device, "q")  # the line is closed: q is lerobot's stop key again
    assert events["stop_recording"]


def test_a_sentence_not_understood_changes_nothing_is_said_and_logged_with_its_reason(caplog):
    parsed = parse_feedback("gibberish")
    assert not parsed.understood
    device = KeyboardFeedbackDevice(STEPS)
    device.start_episode(0)
    type_keys(device, "h")
    before = device.poll(0)
    with caplog.at_level(logging.WARNING):
        type_keys(device, "t", "gibberish", "enter")
    assert device.poll(1) is before and device.said == ["gibberish"]
    assert f"did not understand 'gibberish' ({parsed.reason})" in caplog.text
    type_keys(device, "h")  # the key state went on untouched: the next press is the second utterance
    again = device.poll(2)
    assert (again.token, again.arm, again.utterance) == ("too_high", 0, 2)
    np.testing.assert_allclose(again.vector, DIRECTIONS["too_high"] * 0.01)


def test_scripted_text_events_are_parsed_when_read_and_recorded_as_said():
    events = parse_events(
        "\n".join(
            [
                '{"step": 2, "text": "gibberish"}',
                '{"step": 4, "text": "good"}',
                '{"episode": 1, "t": 0, "text": "too left"}',
            ]
        ),
        "events.jsonl",
        STEPS,
    )
    assert [e.sentence.text for e in events] == ["gibberish", "good", "too left"]
    assert events[0].sentence.understood is False and events[1].sentence.token == parse_feedback("good").token
    device = ScriptedFeedbackDevice(events=events, steps=STEPS)
    device.start_episode(0)
    seen = []
    for step in range(6):
        seen.append((device.poll(step).token, device.said))
    assert seen == [
        ("none", []),
        ("none", []),
        ("none", ["gibberish"]),  # not understood: nothing changed, still said
        ("none", []),
        ("good", ["good"]),
        ("good", []),
    ]
    device.start_episode(1)
    assert (device.poll(0).token, device.said) == (parse_feedback("too left").token, ["too left"])


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('{"step": 1, "text": "good", "token": "good"}', "give exactly one of `key`"),
        ('{"step": 1, "text": "good", "key": "g"}', "give exactly one of `key`"),
        ('{"step": 1, "text": "too left", "magnitude": 0.02}', "a `text` event is a sentence and takes no"),
        ('{"step": 1, "text": "too left", "arm": "left"}', "takes no ['arm']"),
        ('{"step": 1, "text": 3}', "`text` must be what the person said"),
        ('{"step": 1, "text": "  "}', "`text` must be what the person said"),
        ('{"step": 1, "key": "t"}', "key 't' opens a sentence on the keyboard only; send the sentence as a `text`"),
    ],
)
def test_bad_text_events_name_the_line_and_the_fix(line, message):
    with pytest.raises(EventError) as error:
        parse_events(line, "events.jsonl", STEPS)
    assert str(error.value).startswith("events.jsonl:1: ") and message in str(error.value)


def test_socket_clients_send_sentences():
    device = make_feedback_device(SocketFeedbackDeviceConfig(port=0))
    device.connect()
    try:
        with socket.create_connection(("127.0.0.1", device.port)) as client:
            client.sendall(b'{"text": "gibberish"}\n{"text": "good"}\n')
            said = []
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline and device.poll(0).token != "good":
                said += device.said
                time.sleep(0.01)
            said += device.said
        assert said == ["gibberish", "good"]  # each said once, in order, at the poll it took effect at
        assert not device.failed
    finally:
        device.disconnect()
