"""lerobot-orpa-record end to end: scripted teleop + scripted feedback on aloha_sim, in subprocess."""

import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets import LeRobotDataset
from lerobot.datasets.language import LANGUAGE_EVENTS, LANGUAGE_PERSISTENT, column_for_style

from factories import make_tiny_act
from lerobot_orpa.core.feedback import FEEDBACK_ARM, FEEDBACK_TOKEN, FEEDBACK_UTTERANCE, FEEDBACK_VECTOR, TOKEN_ID
from lerobot_orpa.language import parse_feedback
from lerobot_orpa.robots.aloha_sim import ACTION_KEYS, episode_object_pose

pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
ENV = {  # on top of os.environ as it is when the test runs (conftest's TMPDIR)
    "HF_HUB_OFFLINE": "1",
    "MUJOCO_GL": "egl",
    "WANDB_MODE": "disabled",
    "DISPLAY": "",
}
EVENTS = [
    {"episode": 0, "step": 5, "token": "too_left", "magnitude": 0.02, "arm": "left"},
    {"episode": 0, "step": 12, "key": "a"},  # the same word again: a new utterance of one 1 cm step
    {"episode": 0, "step": 20, "key": "2"},  # the word in force again, now about the right arm
    {"episode": 0, "step": 24, "key": "n"},  # lerobot's "next episode" key ends episode 0 after this frame
    {"episode": 0, "step": 15, "text": "gibberish"},  # not understood: the feedback stays, the sentence is kept
    {"episode": 1, "step": 3, "token": "good"},
    {"episode": 1, "step": 5, "text": "good"},  # understood: good again, as the token said
    {"episode": 1, "step": 8, "key": "space"},
]
SAID = {(0, 15): "gibberish", (1, 5): "good"}  # (episode, frame) -> the sentence said there


def expected(episode: int, frame: int) -> tuple[str, list[float], int, int]:
    """(token, vector, arm, utterance) in force at a frame."""
    if episode == 0:
        if frame < 5:
            return "none", [0.0] * 6, 0, 0
        dx = -0.02 if frame < 12 else -0.01
        return "too_left", [dx, 0, 0, 0, 0, 0], 1 if frame < 20 else 2, 1 if frame < 12 else 2 if frame < 20 else 3
    if frame < 3:
        return "none", [0.0] * 6, 0, 0
    if frame < 8:
        return "good", [0.0] * 6, 0, 1 if frame < 5 else 2
    return "none", [0.0] * 6, 0, 3


def record_args(tmp_path: Path, *extra: str) -> list[str]:
    events = tmp_path / "events.jsonl"
    events.write_text("\n".join(json.dumps(e) for e in EVENTS))
    return [
        "--robot.type=aloha_sim",
        "--robot.cameras=[top]",
        "--robot.camera_height=24",
        "--robot.camera_width=32",
        "--robot.seed=7",
        "--teleop.type=aloha_sim_scripted",
        "--feedback.type=scripted",
        f"--feedback.path={events}",
        "--dataset.repo_id=local/orpa_feedback",
        f"--dataset.root={tmp_path / 'ds'}",
        "--dataset.fps=50",
        "--dataset.num_episodes=2",
        "--dataset.episode_time_s=2",
        "--dataset.reset_time_s=0",
        "--dataset.video=false",
        "--dataset.push_to_hub=false",
        "--dataset.single_task=transfer the cube",
        "--play_sounds=false",
        "--display_data=false",
        *extra,
    ]


def record(tmp_path: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "lerobot-orpa-record"), *record_args(tmp_path, *extra)],
        env={**os.environ, **ENV},
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )


def refused_in_process(tmp_path: Path, monkeypatch, capsys, *extra: str) -> str:
    """lerobot-orpa-record's own entry point and parser in this process (the command itself runs in the
    `recorded` fixture): a session refused before it records exits non-zero; returns what it printed."""
    from lerobot_orpa.scripts.record import main

    monkeypatch.setattr(sys, "argv", ["lerobot-orpa-record", *record_args(tmp_path, *extra)])
    monkeypatch.setattr(logging.getLogger(), "handlers", [])  # as in a new process: none left by earlier tests
    for key, value in ENV.items():
        monkeypatch.setenv(key, value)
    with pytest.raises(SystemExit) as stop:
        main()
    assert stop.value.code not in (0, None)
    return capsys.readouterr().err


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("record")
    proc = record(tmp)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return tmp / "ds"


def test_every_frame_carries_the_feedback_in_force_at_its_step(recorded):
    ds = LeRobotDataset("local/orpa_feedback", root=recorded)
    assert ds.num_episodes == 2
    for key, dtype in (
        (FEEDBACK_TOKEN, "int64"),
        (FEEDBACK_VECTOR, "float32"),
        (FEEDBACK_ARM, "int64"),
        (FEEDBACK_UTTERANCE, "int64"),
    ):
        assert ds.features[key]["dtype"] == dtype
    episodes = np.asarray(ds.hf_dataset["episode_index"])
    frames = np.asarray(ds.hf_dataset["frame_index"])
    tokens = np.asarray(ds.hf_dataset[FEEDBACK_TOKEN]).reshape(-1)
    vectors = np.asarray(ds.hf_dataset[FEEDBACK_VECTOR])
    arms = np.asarray(ds.hf_dataset[FEEDBACK_ARM]).reshape(-1)
    utterances = np.asarray(ds.hf_dataset[FEEDBACK_UTTERANCE]).reshape(-1)
    assert (episodes == 0).sum() == 25  # the scripted `n` key at step 24 ended it
    assert (episodes == 1).sum() >= 10
    for i in range(len(tokens)):
        token, vector, arm, utterance = expected(int(episodes[i]), int(frames[i]))
        assert tokens[i] == TOKEN_ID[token], (episodes[i], frames[i])
        np.testing.assert_allclose(vectors[i], vector, atol=1e-6)
        assert arms[i] == arm
        assert utterances[i] == utterance, (episodes[i], frames[i])


def test_sentences_are_kept_as_said_in_lerobots_language_events_column(recorded):
    assert not parse_feedback("gibberish").understood and parse_feedback("good").token == "good"
    ds = LeRobotDataset("local/orpa_feedback", root=recorded)
    assert ds.meta.has_language_columns and ds.features[LANGUAGE_EVENTS]["dtype"] == "language"
    for i in range(len(ds)):
        frame = ds[i]
        where = (int(frame["episode_index"]), int(frame["frame_index"]))
        said = [SAID[where]] if where in SAID else []  # token and key events say nothing
        rows = [
            {"role": "user", "content": s, "style": "interjection", "camera": None, "tool_calls": None} for s in said
        ]
        assert frame[LANGUAGE_EVENTS] == rows, where
        assert frame[LANGUAGE_PERSISTENT] == []
    assert column_for_style("interjection") == LANGUAGE_EVENTS


def test_everything_lerobot_record_writes_is_there_and_episodes_follow_the_seed(recorded):
    ds = LeRobotDataset("local/orpa_feedback", root=recorded)
    assert ds.features["action"]["names"] == list(ACTION_KEYS)
    assert ds.features["observation.state"]["shape"] == (14,)
    assert ds.features["observation.images.top"]["shape"] == (24, 32, 3)
    assert ds.meta.robot_type == "aloha_sim"
    for episode in (0, 1):
        first = ds[int(ds.meta.episodes["dataset_from_index"][episode])]
        np.testing.assert_allclose(
            first["observation.environment_state"].numpy(),
            episode_object_pose("AlohaTransferCube-v0", 7, episode),
            atol=1e-5,
        )
        assert first["task"] == "transfer the cube"
    assert sorted(p.name for p in recorded.parent.iterdir()) == ["ds", "events.jsonl"]  # no staging folder, no lock


def test_a_failed_session_leaves_no_dataset(tmp_path, monkeypatch, capsys):
    assert "--feedback.path" in refused_in_process(
        tmp_path, monkeypatch, capsys, f"--feedback.path={tmp_path / 'missing.jsonl'}"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["events.jsonl"]


def test_an_unmapped_key_in_the_events_file_stops_the_session_before_it_records(tmp_path, monkeypatch, capsys):
    events = tmp_path / "bad.jsonl"
    events.write_text('{"step": 3, "key": "a"}\n\n{"step": 5, "key": "x"}\n')
    err = refused_in_process(tmp_path, monkeypatch, capsys, f"--feedback.path={events}")
    assert f"error: {events}:3: key 'x' is not mapped" in err, err[-4000:]
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.jsonl", "events.jsonl"]


def test_the_recorded_dataset_trains_act_orpa(recorded, tmp_path, monkeypatch):
    """lerobot-train's own entry point, in this process (test_act_orpa_e2e runs the command itself)."""
    from lerobot.scripts.lerobot_train import main

    base = make_tiny_act(tmp_path / "act", image_shape=(3, 24, 32), env_dim=7)
    out = tmp_path / "train"
    monkeypatch.setattr(
        sys,
        "argv",
        [
            "lerobot-train",
            "--policy.type=act_orpa",
            f"--policy.base_policy_path={base}",
            "--dataset.repo_id=local/orpa_feedback",
            f"--dataset.root={recorded}",
            "--policy.push_to_hub=false",
            f"--output_dir={out}",
            "--policy.device=cpu",
            "--steps=2",
            "--batch_size=2",
            "--num_workers=0",
            "--save_freq=2",
            "--log_freq=1",
        ],
    )
    monkeypatch.chdir(tmp_path)
    main()
    assert (out / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").is_file()
