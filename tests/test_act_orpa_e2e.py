"""act_orpa through lerobot's own CLIs, in subprocess: lerobot-train on toy corrective data, lerobot-eval on aloha."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors
from safetensors.torch import load_file

from factories import ENV_DIM, STATE_DIM, dataset_features, feedback_frame, make_tiny_act, toy_offsets, write_dataset
from lerobot_orpa.core.feedback import PERTURBED_ACTION
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig
from lerobot_orpa.policies.act_orpa.modeling_act_orpa import ActOrpaPolicy
from lerobot_orpa.policies.act_orpa.processor_act_orpa import make_act_orpa_pre_post_processors
from lerobot_orpa.policies.frozen_base import act_config_from_dict

pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
WORDS = ["too_left", "too_right", "too_high", "too_far", "good"]
CHUNK = 10
FRAMES = 30


def cli(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl", "WANDB_MODE": "disabled"}
    proc = subprocess.run([str(BIN / name), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{name} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    return proc


def train(base: Path, root: Path, out: Path, *extra: str) -> Path:
    cli(
        "lerobot-train",
        "--policy.type=act_orpa",
        f"--policy.base_policy_path={base}",
        "--dataset.repo_id=toy/orpa",
        f"--dataset.root={root}",
        "--policy.push_to_hub=false",
        f"--output_dir={out}",
        "--policy.device=cpu",
        "--batch_size=16",
        "--num_workers=0",
        "--log_freq=100",
        "--policy.optimizer_lr=2e-3",
        "--policy.dropout=0.0",
        "--policy.residual_clamp=[1.0]",
        *extra,
        cwd=out.parent,
    )
    return out / "checkpoints" / "last" / "pretrained_model"


def load_trained(ckpt: Path):
    policy = ActOrpaPolicy.from_pretrained(ckpt)
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(ckpt))
    return policy, pre, post


def chunk_for(policy, pre, post, obs: dict, word: str) -> np.ndarray:
    """The unnormalized corrected chunk for one observation and one word, said first in an episode."""
    policy.reset()
    batch = pre({**obs, **{k: torch.from_numpy(v) for k, v in feedback_frame(word).items()}})
    chunk = policy.predict_action_chunk(batch)
    return torch.stack([post(chunk[:, i]) for i in range(chunk.shape[1])], 1)[0].numpy()


def random_obs(rng) -> dict:
    return {
        "observation.state": rng.normal(size=STATE_DIM).astype(np.float32),
        "observation.environment_state": (rng.normal(size=ENV_DIM) * 0.1).astype(np.float32),
    }


def assert_base_weights_identical(ckpt: Path, base: Path) -> None:
    orpa = load_file(ckpt / "model.safetensors")
    act = load_file(base / "model.safetensors")
    assert {f"base.{k}" for k in act} == {k for k in orpa if k.startswith("base.")}
    for k, v in act.items():
        w = orpa[f"base.{k}"]
        assert w.dtype == v.dtype and w.numpy().tobytes() == v.numpy().tobytes(), k


@pytest.mark.parametrize("mode", ["policy", "dataset"])
def test_training_learns_each_tokens_offset_and_keeps_the_base_intact(tmp_path, mode):
    """Each episode holds one observation o_e for CHUNK frames, so the base's chunk B_e is constant over it; the
    reference is B_e[0] + offset(word) at every frame. `policy` mode runs the base to get B_e, `dataset` mode cuts
    it from observation.perturbed_action, which holds B_e[t] at frame t (the window of frame 0 is B_e). Either
    way the residual must turn B_e into B_e[0] + offset(word)."""
    base = make_tiny_act(tmp_path / "act", chunk_size=CHUNK)
    act = ACTPolicy.from_pretrained(base)
    act_pre, act_post = make_pre_post_processors(act.config, pretrained_path=str(base))
    rng = np.random.default_rng(1)
    offsets = toy_offsets(WORDS)
    offsets["good"][:] = 0
    scenes = []
    for _ in range(3):
        obs_np = random_obs(rng)
        b = act.predict_action_chunk(act_pre({k: torch.from_numpy(v) for k, v in obs_np.items()}))
        scenes.append((obs_np, torch.stack([act_post(b[:, i]) for i in range(CHUNK)], 1)[0].numpy()))
    episodes = [
        [
            {**obs_np, "action": chunk[0] + offsets[w], PERTURBED_ACTION: chunk[t], **feedback_frame(w)}
            for t in range(CHUNK)
        ]
        for obs_np, chunk in scenes
        for w in WORDS
    ]
    write_dataset(tmp_path / "ds", "toy/orpa", dataset_features(perturbed=True), episodes)
    ckpt = train(base, tmp_path / "ds", tmp_path / "out", "--steps=300", f"--policy.base_chunk_source={mode}")

    assert_base_weights_identical(ckpt, base)
    policy, pre, post = load_trained(ckpt)
    errors = []
    for obs_np, chunk in scenes:
        obs = {k: torch.from_numpy(v) for k, v in obs_np.items()}
        assert np.array_equal(chunk_for(policy, pre, post, obs, "none"), chunk)
        # `good` asks for nothing at deployment (it holds what was asked; here nothing was): the base's chunk.
        assert np.array_equal(chunk_for(policy, pre, post, obs, "good"), chunk)
        for w in (w for w in WORDS if w != "good"):
            errors.append(np.abs(chunk_for(policy, pre, post, obs, w) - (chunk[0] + offsets[w])).mean())
    # offsets are uniform in ±0.2 rad (mean |offset| 0.1): recovered to a fifth of that on average
    assert np.mean(errors) < 0.02, errors


def test_lerobot_eval_runs_an_orpa_checkpoint_on_the_stock_aloha_env_like_its_base(tmp_path):
    """Vision tier, stock gym-aloha (no feedback in its observations): ORPA must act exactly as its base."""
    base = make_tiny_act(tmp_path / "act", chunk_size=CHUNK, image_shape=(3, 480, 640), env_dim=0)
    cfg = ActOrpaConfig(base_policy_path=str(base), device="cpu")
    base_cfg = act_config_from_dict(cfg.base_config)
    cfg.input_features, cfg.output_features = dict(base_cfg.input_features), dict(base_cfg.output_features)
    policy = ActOrpaPolicy(cfg)
    ckpt = tmp_path / "orpa"
    policy.save_pretrained(ckpt)
    for p in make_act_orpa_pre_post_processors(cfg):
        p.save_pretrained(ckpt)

    def evaluate(path: Path, out: Path, in_process: bool = False) -> dict:
        args = [
            f"--policy.path={path}",
            "--env.type=aloha",
            "--env.task=AlohaTransferCube-v0",
            "--env.episode_length=12",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--policy.device=cpu",
            f"--output_dir={out}",
            "--seed=3",
        ]
        if in_process:  # lerobot-eval's own entry point and parser, as the command runs them
            from lerobot.scripts.lerobot_eval import main

            with pytest.MonkeyPatch.context() as mp:
                mp.setattr(sys, "argv", ["lerobot-eval", *args])
                mp.chdir(tmp_path)
                main()
        else:
            cli("lerobot-eval", *args, cwd=tmp_path)
        return json.loads((out / "eval_info.json").read_text())

    def outcome(info: dict) -> list:
        return [[t["metrics"][k] for k in ("sum_rewards", "max_rewards", "successes")] for t in info["per_task"]]

    orpa_info = evaluate(ckpt, tmp_path / "eval_orpa")  # the command, on the ORPA checkpoint
    act_info = evaluate(base, tmp_path / "eval_act", in_process=True)  # the reference it must equal
    assert orpa_info["overall"]["n_episodes"] == act_info["overall"]["n_episodes"] == 1
    assert outcome(orpa_info) == outcome(act_info)
    assert [Path(p).suffix for p in orpa_info["overall"]["video_paths"]] == [".mp4"]


def test_two_process_accelerate_training_saves_the_frozen_base_once(tmp_path):
    """lerobot-train's own multi-process path (gloo on CPU): the base is not synced, saved once, unchanged."""
    base = make_tiny_act(tmp_path / "act", chunk_size=CHUNK)
    rng = np.random.default_rng(2)
    episodes = [
        [
            {
                **random_obs(rng),
                "action": np.zeros(STATE_DIM, np.float32),
                PERTURBED_ACTION: np.zeros(STATE_DIM, np.float32),
                **feedback_frame(w),
            }
            for _ in range(FRAMES)
        ]
        for w in WORDS[:2]
    ]
    write_dataset(tmp_path / "ds", "toy/orpa", dataset_features(perturbed=True), episodes)
    out = tmp_path / "ddp"
    proc = cli(
        "accelerate",
        "launch",
        "--multi_gpu",
        "--num_processes=2",
        "--num_machines=1",
        "--mixed_precision=no",
        "--dynamo_backend=no",
        str(BIN / "lerobot-train"),
        "--policy.type=act_orpa",
        f"--policy.base_policy_path={base}",
        "--dataset.repo_id=toy/orpa",
        f"--dataset.root={tmp_path / 'ds'}",
        "--policy.push_to_hub=false",
        f"--output_dir={out}",
        "--steps=4",
        "--batch_size=4",
        "--num_workers=0",
        "--policy.base_chunk_source=dataset",
        "--policy.device=cpu",
        cwd=tmp_path,
    )
    assert "Effective batch size: 4 x 2 = 8" in proc.stdout + proc.stderr
    ckpts = {p.resolve() for p in (out / "checkpoints").glob("*/pretrained_model/model.safetensors")}
    assert len(ckpts) == 1, ckpts  # `last` links to the one checkpoint written
    ckpts = sorted(ckpts)
    assert_base_weights_identical(ckpts[0].parent, base)
