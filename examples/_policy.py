"""What the diagnostic examples share: a saved policy with its processors, and its action for one env step
through the same preprocessing lerobot-eval uses (one env, batch of 1)."""

from __future__ import annotations

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import get_policy_class, make_pre_post_processors

import lerobot_orpa  # noqa: F401  (registers act_orpa, act_ik, aloha_orpa)


def load(path: str, n_action_steps: int | None = None):
    """(policy, preprocessor, postprocessor) of a saved folder, on CPU, in eval mode."""
    cfg = PreTrainedConfig.from_pretrained(path)
    cfg.pretrained_path, cfg.device = path, "cpu"
    if n_action_steps is not None:
        cfg.n_action_steps = n_action_steps
    policy = get_policy_class(cfg.type).from_pretrained(path, config=cfg).eval()
    return policy, *make_pre_post_processors(cfg, pretrained_path=path)


def _batched(obs: dict) -> dict:
    return {k: _batched(v) if isinstance(v, dict) else np.expand_dims(v, 0) for k, v in obs.items()}


def action(policy, pre, post, env, obs) -> np.ndarray:
    """The policy's (14,) joint action for the env's observation."""
    batch = preprocess_observation(_batched(obs))
    batch["task"] = [env.task_description]
    with torch.inference_mode():
        return post(policy.select_action(pre(batch)))[0].numpy()
