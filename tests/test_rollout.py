"""lerobot-orpa-rollout on aloha_sim: feedback changes the very next action, and only by the clamped
residual; no feedback and a failed device leave plain ACT."""

import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import draccus
import numpy as np
import pytest
import torch
from lerobot.configs.parser import filter_path_args
from lerobot.datasets import LeRobotDataset
from lerobot.datasets.language import LANGUAGE_EVENTS
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors

from factories import make_tiny_act
from lerobot_orpa.core.feedback import FEEDBACK_ARM, FEEDBACK_TOKEN, FEEDBACK_UTTERANCE, FEEDBACK_VECTOR, TOKEN_ID
from lerobot_orpa.devices import MagnitudeSteps, parse_events
from lerobot_orpa.devices.scripted import ScriptedFeedbackDevice
from lerobot_orpa.language import parse_feedback
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig
from lerobot_orpa.policies.act_orpa.modeling_act_orpa import ActOrpaPolicy
from lerobot_orpa.policies.act_orpa.processor_act_orpa import make_act_orpa_pre_post_processors
from lerobot_orpa.policies.frozen_base import act_config_from_dict
from lerobot_orpa.session.rollout import OrpaRolloutConfig, rollout

pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
ENV = {  # on top of os.environ as it is when the test runs (conftest's TMPDIR)
    "HF_HUB_OFFLINE": "1",
    "MUJOCO_GL": "egl",
    "DISPLAY": "",
}
CLAMP = 0.05
FEEDBACK_STEP = 10


STEP_RESIDUAL = 0.01  # rad a joint, what the constant-residual act_orpa adds for each utterance


def save_orpa(base: Path, out: Path, head: str) -> Path:
    """An act_orpa on `base`; an untrained updater outputs zero, so its head is set to make the residual visible:
    `random` gives large residuals (clamped), `constant` exactly STEP_RESIDUAL on every joint and step, whatever
    the feedback (the head's bias alone, in joint units), so repeated utterances add up far below the clamp."""
    units = "joint" if head == "constant" else "normalized"
    cfg = ActOrpaConfig(base_policy_path=str(base), device="cpu", residual_clamp=[CLAMP], residual_units=units)
    base_cfg = act_config_from_dict(cfg.base_config)
    cfg.input_features, cfg.output_features = dict(base_cfg.input_features), dict(base_cfg.output_features)
    policy = ActOrpaPolicy(cfg)
    weight, bias = policy.updater.head.weight, policy.updater.head.bias
    gen = torch.Generator().manual_seed(1)
    with torch.no_grad():
        if head == "random":
            weight.copy_(torch.randn(weight.shape, generator=gen))
            bias.copy_(torch.randn(bias.shape, generator=gen))
        else:
            bias.fill_(STEP_RESIDUAL)
    pre, post = make_act_orpa_pre_post_processors(cfg)
    for part in (policy, pre, post):
        part.save_pretrained(out)
    return out


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    """A tiny base ACT (state + object pose) and an act_orpa on it whose updater gives large residuals."""
    root = tmp_path_factory.mktemp("ckpt")
    base = make_tiny_act(root / "act", env_dim=7)
    return base, save_orpa(base, root / "orpa", "random")


def rollout_args(orpa: Path, root: Path, seconds: int = 2) -> list[str]:
    """One episode of `seconds` wall-clock seconds: lerobot's episodic loop runs by time, not by steps."""
    return [
        f"--policy.path={orpa}",
        "--robot.type=aloha_sim",
        "--robot.cameras=[]",
        "--robot.seed=2",
        "--strategy.type=episodic",
        "--dataset.repo_id=local/rollout_orpa",
        f"--dataset.root={root}",
        "--dataset.fps=50",
        "--dataset.num_episodes=1",
        f"--dataset.episode_time_s={seconds}",
        "--dataset.video=false",
        "--dataset.push_to_hub=false",
        "--dataset.single_task=transfer",
        "--fps=50",
        "--device=cpu",
        "--play_sounds=false",
        "--return_to_initial_position=false",
    ]


def base_actions(base: Path, ds: LeRobotDataset) -> np.ndarray:
    """Plain ACT on the observations the rollout saw, frame by frame, as a rollout would run it."""
    policy = ACTPolicy.from_pretrained(base).eval()
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(base))
    out = []
    with torch.inference_mode():
        for i in range(len(ds)):
            frame = ds[i]
            obs = {k: frame[k].unsqueeze(0) for k in ("observation.state", "observation.environment_state")}
            out.append(post(policy.select_action(pre(obs)))[0].numpy())
    return np.stack(out)


def load(root: Path) -> tuple[LeRobotDataset, np.ndarray, np.ndarray]:
    ds = LeRobotDataset("local/rollout_orpa", root=root)
    return ds, np.asarray(ds.hf_dataset["action"]), np.asarray(ds.hf_dataset[FEEDBACK_TOKEN]).reshape(-1)


def scripted_rollout(orpa, tmp_path, events: str, seconds: int = 2) -> subprocess.CompletedProcess:
    """lerobot-orpa-rollout of `orpa` into tmp_path/ds with a scripted device reading `events` (JSON lines)."""
    path = tmp_path / "events.jsonl"
    path.write_text(events)
    proc = subprocess.run(
        [
            str(BIN / "lerobot-orpa-rollout"),
            *rollout_args(orpa, tmp_path / "ds", seconds),
            "--feedback.type=scripted",
            f"--feedback.path={path}",
        ],
        env={**os.environ, **ENV},
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    return proc


def test_too_left_changes_the_next_action_by_the_clamped_residual(checkpoints, tmp_path):
    base, orpa = checkpoints
    event = {"step": FEEDBACK_STEP, "token": "too_left", "magnitude": 0.02, "arm": "left"}
    proc = scripted_rollout(orpa, tmp_path, json.dumps(event))
    assert "acted on at step 10: 0 actions missed it" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds", "events.jsonl"]  # no staging folder, no lock
    ds, actions, tokens = load(tmp_path / "ds")
    assert len(ds) > FEEDBACK_STEP + 5
    assert (tokens[:FEEDBACK_STEP] == TOKEN_ID["none"]).all() and (tokens[FEEDBACK_STEP:] == TOKEN_ID["too_left"]).all()
    plain = base_actions(base, ds)
    np.testing.assert_array_equal(actions[:FEEDBACK_STEP], plain[:FEEDBACK_STEP])
    diff = np.abs(actions[FEEDBACK_STEP:] - plain[FEEDBACK_STEP:])
    assert (diff.max(axis=1) > 1e-4).all(), "every action from the feedback step on carries a residual"
    assert diff.max() <= CLAMP + 1e-5 and diff.max() > CLAMP - 1e-4, "the residual is clamped, and the clamp binds"


def test_a_bad_events_file_stops_the_rollout_before_the_policy_is_loaded(tmp_path, monkeypatch, capsys):
    """lerobot-orpa-rollout's own entry point and parser, in this process (the command itself is the test above)."""
    from lerobot_orpa.scripts.rollout import main

    events = tmp_path / "events.jsonl"
    events.write_text('{"step": 1, "token": "too_left"}\n{"step": 9, "token": "too_left", "magnitude": -0.02}\n')
    # the policy does not exist: loading it would fail first
    argv = rollout_args(tmp_path / "no_such_policy", tmp_path / "ds")
    monkeypatch.setattr(
        sys, "argv", ["lerobot-orpa-rollout", *argv, "--feedback.type=scripted", f"--feedback.path={events}"]
    )
    monkeypatch.setattr(logging.getLogger(), "handlers", [])  # as in a new process: none left by earlier tests
    with pytest.raises(SystemExit) as stop:
        main()
    err = capsys.readouterr().err
    assert stop.value.code not in (0, None)
    assert f"error: {events}:2: `magnitude` must be positive, got -0.02" in err, err[-4000:]
    assert "Traceback" not in err
    assert not (tmp_path / "ds").exists()


class BrokenDevice(ScriptedFeedbackDevice):
    """Says too_left at step 5, then breaks at step 15 (a lost terminal, a crashed front end)."""

    def _update(self, step):
        if step >= 15:
            raise OSError("input/output error")
        super()._update(step)


def test_a_device_failure_mid_run_falls_back_to_plain_act_and_is_logged(checkpoints, tmp_path, monkeypatch, caplog):
    base, orpa = checkpoints
    argv = rollout_args(orpa, tmp_path / "ds", seconds=8)  # > 20 steps also on a loaded machine (~6 steps/s seen)
    monkeypatch.setattr(sys, "argv", ["lerobot-orpa-rollout", *argv])
    cfg = draccus.parse(OrpaRolloutConfig, args=filter_path_args(["policy"], argv))
    device = BrokenDevice(events=parse_events('{"step": 5, "token": "too_left"}', "test", MagnitudeSteps()))
    with caplog.at_level(logging.INFO):
        engine = rollout(cfg, device=device)
    assert device.failed and engine.step > 20
    assert "operator feedback device failed (OSError: input/output error)" in caplog.text
    ds, actions, tokens = load(tmp_path / "ds")
    assert [int(t) for t in tokens[:20]] == [0] * 5 + [TOKEN_ID["too_left"]] * 10 + [0] * 5
    plain = base_actions(base, ds)
    np.testing.assert_array_equal(actions[:5], plain[:5])
    assert np.abs(actions[5:15] - plain[5:15]).max() > 1e-4
    np.testing.assert_array_equal(actions[15:], plain[15:])


def test_a_sentence_reaches_the_policy_and_the_dataset_and_one_not_understood_changes_nothing(
    checkpoints, tmp_path, monkeypatch
):
    """What parse_feedback makes of "too left" is what the policy reads and the dataset records, whatever the
    grammar; "gibberish" changes no action and is still recorded as said."""
    base, orpa = checkpoints
    sentence, noise = parse_feedback("too left"), parse_feedback("gibberish")
    assert sentence.understood and sentence.token != "none" and not noise.understood
    events = tmp_path / "events.jsonl"
    events.write_text('{"step": 4, "text": "gibberish"}\n{"step": 8, "text": "too left"}\n')
    argv = [*rollout_args(orpa, tmp_path / "ds", seconds=4), "--feedback.type=scripted", f"--feedback.path={events}"]
    monkeypatch.setattr(sys, "argv", ["lerobot-orpa-rollout", *argv])  # lerobot reads --policy.path from there
    rollout(draccus.parse(OrpaRolloutConfig, args=filter_path_args(["policy"], argv)))
    ds, actions, tokens = load(tmp_path / "ds")
    assert len(ds) > 10
    assert (tokens[:8] == TOKEN_ID["none"]).all() and (tokens[8:] == TOKEN_ID[sentence.token]).all()
    vectors, arms = np.asarray(ds.hf_dataset[FEEDBACK_VECTOR]), np.asarray(ds.hf_dataset[FEEDBACK_ARM]).reshape(-1)
    np.testing.assert_allclose(vectors[8:], np.broadcast_to(sentence.vector, vectors[8:].shape), atol=1e-7)
    assert (arms[8:] == sentence.arm).all()
    np.testing.assert_array_equal(actions[:8], base_actions(base, ds)[:8])  # plain ACT through the gibberish
    said = {4: "gibberish", 8: "too left"}
    for i in range(len(ds)):
        rows = ds[i][LANGUAGE_EVENTS]
        expected = [said[i]] if i in said else []
        assert [(r["role"], r["content"], r["style"]) for r in rows] == [("user", s, "interjection") for s in expected]


def test_rollout_with_a_repeated_key_press_changes_the_action_twice(checkpoints, tmp_path):
    """The same key pressed at two steps is two utterances: act_orpa adds the word's residual at the first press
    and once more at the second, so the action moves off plain ACT, then moves again by as much."""
    base, _ = checkpoints
    orpa = save_orpa(base, tmp_path / "orpa", "constant")
    first, second = 4, 8
    proc = scripted_rollout(orpa, tmp_path, f'{{"step": {first}, "key": "a"}}\n{{"step": {second}, "key": "a"}}\n', 4)
    assert f"too_left (utterance 1) acted on at step {first}: 0 actions missed it" in proc.stderr
    assert f"too_left (utterance 2) acted on at step {second}: 0 actions missed it" in proc.stderr
    ds, actions, tokens = load(tmp_path / "ds")
    assert len(ds) > second + 2
    utterances = np.asarray(ds.hf_dataset[FEEDBACK_UTTERANCE]).reshape(-1)
    expected = np.repeat([0, 1, 2], [first, second - first, len(ds) - second])
    np.testing.assert_array_equal(utterances, expected)
    assert (tokens[:first] == TOKEN_ID["none"]).all() and (tokens[first:] == TOKEN_ID["too_left"]).all()
    vectors = np.asarray(ds.hf_dataset[FEEDBACK_VECTOR])
    np.testing.assert_allclose(vectors[first:], np.broadcast_to([-0.01, 0, 0, 0, 0, 0], vectors[first:].shape))
    offset = actions - base_actions(base, ds)
    np.testing.assert_array_equal(offset[:first], 0)
    np.testing.assert_allclose(offset[first:second], STEP_RESIDUAL, atol=1e-5)  # one press: one residual
    np.testing.assert_allclose(offset[second:], 2 * STEP_RESIDUAL, atol=1e-5)  # the same press again: twice
