"""Tiny real artefacts for tests: an ACT checkpoint saved as lerobot saves one, and LeRobotDatasets."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import torch
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot.datasets import LeRobotDataset
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors

from lerobot_orpa.core.feedback import DATASET_FEATURES, PERTURBED_ACTION, Feedback

STATE_DIM = 14
ENV_DIM = 7

# The columns of a row of the benchmark's results.json (docs/benchmark.md).
ROW_KEYS = {"task", "method", "feedback", "data_type", "condition", "magnitude", "tier", "n_episodes", "n_success",
            "success_rate", "ci95", "seeds"}  # fmt: skip


def act_stats(image_shape: tuple[int, int, int] | None = None, env_dim: int = ENV_DIM) -> dict:
    gen = torch.Generator().manual_seed(0)
    stats = {
        "observation.state": {
            "mean": torch.randn(STATE_DIM, generator=gen) * 0.1,
            "std": torch.rand(STATE_DIM, generator=gen) + 0.5,
            "min": -torch.ones(STATE_DIM),
            "max": torch.ones(STATE_DIM),
        },
        "action": {
            "mean": torch.randn(STATE_DIM, generator=gen) * 0.1,
            "std": torch.rand(STATE_DIM, generator=gen) * 0.5 + 0.25,
            "min": -torch.ones(STATE_DIM),
            "max": torch.ones(STATE_DIM),
        },
    }
    if env_dim:
        stats["observation.environment_state"] = {
            "mean": torch.zeros(env_dim),
            "std": torch.ones(env_dim),
            "min": -torch.ones(env_dim) * 0.5,
            "max": torch.ones(env_dim) * 0.5,
        }
    if image_shape:
        c = image_shape[0]
        stats["observation.images.top"] = {
            "mean": torch.full((c, 1, 1), 0.5),
            "std": torch.full((c, 1, 1), 0.25),
            "min": torch.zeros(c, 1, 1),
            "max": torch.ones(c, 1, 1),
        }
    return stats


TINY_SIZES = {"dim_model": 32, "n_heads": 2, "dim_feedforward": 64, "latent_dim": 4} | {
    f"n_{part}_layers": 1 for part in ("encoder", "decoder", "vae_encoder")
}


def make_tiny_act(
    path: Path,
    chunk_size: int = 10,
    n_action_steps: int = 5,
    image_shape: tuple[int, int, int] | None = None,
    env_dim: int = ENV_DIM,
    seed: int = 0,
    temporal_ensemble_coeff: float | None = None,
    sizes: dict | None = None,
) -> Path:
    """A small, randomly initialised ACT with its processors, saved as a lerobot-train checkpoint is; `sizes`
    (ACTConfig fields) replace TINY_SIZES' values, for a real-size ACT (tools/bench_policy.py)."""
    torch.manual_seed(seed)
    inputs = {"observation.state": PolicyFeature(FeatureType.STATE, (STATE_DIM,))}
    if env_dim:
        inputs["observation.environment_state"] = PolicyFeature(FeatureType.ENV, (env_dim,))
    if image_shape:
        inputs["observation.images.top"] = PolicyFeature(FeatureType.VISUAL, image_shape)
    config = ACTConfig(
        input_features=inputs,
        output_features={"action": PolicyFeature(FeatureType.ACTION, (STATE_DIM,))},
        chunk_size=chunk_size,
        n_action_steps=n_action_steps,
        temporal_ensemble_coeff=temporal_ensemble_coeff,
        **(TINY_SIZES | (sizes or {})),
        pretrained_backbone_weights=None,
        device="cpu",
        normalization_mapping={
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ENV": NormalizationMode.MIN_MAX,
            "ACTION": NormalizationMode.MEAN_STD,
        },
    )
    policy = ACTPolicy(config)
    pre, post = make_pre_post_processors(config, dataset_stats=act_stats(image_shape, env_dim))
    policy.save_pretrained(path)
    pre.save_pretrained(path)
    post.save_pretrained(path)
    return path


def dataset_features(perturbed: bool = False, env_dim: int = ENV_DIM, image_shape=None) -> dict:
    features = {
        "observation.state": {"dtype": "float32", "shape": (STATE_DIM,), "names": None},
        "action": {"dtype": "float32", "shape": (STATE_DIM,), "names": None},
        **DATASET_FEATURES,
    }
    if env_dim:
        features["observation.environment_state"] = {"dtype": "float32", "shape": (env_dim,), "names": None}
    if image_shape:
        features["observation.images.top"] = {
            "dtype": "image",
            "shape": (image_shape[1], image_shape[2], image_shape[0]),
            "names": ["height", "width", "channel"],
        }
    if perturbed:
        features[PERTURBED_ACTION] = {"dtype": "float32", "shape": (STATE_DIM,), "names": None}
    return features


def write_dataset(root: Path, repo_id: str, features: dict, episodes: list[list[dict]], fps: int = 50):
    """Writes episodes (lists of frame dicts) with lerobot's own writer; returns the dataset."""
    ds = LeRobotDataset.create(repo_id=repo_id, fps=fps, root=root, features=features, use_videos=False)
    for frames in episodes:
        for frame in frames:
            ds.add_frame({**frame, "task": "toy"})
        ds.save_episode()
    ds.finalize()
    return ds


def toy_offsets(words: list[str], scale: float = 0.2) -> dict[str, np.ndarray]:
    """A distinct, known joint offset per word (the residual a toy ORPA must learn)."""
    rng = np.random.default_rng(0)
    return {w: (rng.uniform(-1, 1, STATE_DIM) * scale).astype(np.float32) for w in words}


def feedback_frame(word: str, magnitude: float = 0.02, arm: int = 1) -> dict:
    if word in ("none", "good"):
        return Feedback(token=word, arm=arm).as_frame()
    return Feedback.directional(word, magnitude, arm).as_frame()


def fault_of(env):
    """An aloha_orpa env's action_offset fault (envs.ActionOffset; None under other conditions). Private state:
    no policy sees it; tests and the oracle tools (tools/_oracle.py) do."""
    return env._execute


def cancel(env, action, iterations: int = 4) -> np.ndarray:
    """The command whose execution under the env's fault, at this step, is `action`: fixed-point iterations of
    command = action - delta(command) on shallow copies of the fault's StreamShift, so its own state is left as it
    was (delta() rebinds its arrays, so a copy's are its own). Subtracting the last change alone is not enough: the
    stream re-solves at the new command, and that left a 0.2 rad turn's gripper 2 cm and 0.1 rad off after 30 steps
    (tests/test_env.py)."""
    shift = fault_of(env)._shift
    action = np.asarray(action, dtype=np.float64)
    command = action - shift.applied
    for _ in range(iterations):
        command = action - copy.copy(shift).delta(command)
    return command
