"""What the diagnostic examples share: a saved policy with its processors, its action for one env step
through the same preprocessing lerobot-eval uses (one env, batch of 1), and a benchmark failure cell
(action_offset unless --condition says otherwise) as one env with its flags."""

from __future__ import annotations

import argparse

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import get_policy_class, make_pre_post_processors

import lerobot_policy_act_orpa  # noqa: F401  (registers act_orpa, act_ik, aloha_orpa)
from lerobot_orpa.benchmark.config import FAILURE_CONDITIONS, METHODS, BenchmarkConfig
from lerobot_orpa.benchmark.run import failure_config
from lerobot_orpa.core.tasks import TASKS, TRANSFER_CUBE
from lerobot_orpa.envs.aloha_orpa import AlohaOrpaGymEnv
from lerobot_orpa.envs.operator import OperatorConfig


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


def until_spoken(policy, pre, post, env, seed: int):
    """Resets env and policy to `seed` and runs the policy until the operator first speaks, the episode ends
    (a physics blow-up) or 400 steps; the operator's feedback then (NO_FEEDBACK if it never spoke)."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    for _ in range(400):  # the operator speaks by the reference grasp at the latest
        obs, _, terminated, truncated, _ = env.step(action(policy, pre, post, env, obs))
        if env.operator.n_feedback or terminated or truncated:
            break
    return env.operator.feedback


def add_fault_args(parser, episodes: int) -> None:
    """--task, --condition, --episodes, --seed (the benchmark's 100000 upward), the operator's moment and
    --rotations."""
    parser.add_argument("--task", default=TRANSFER_CUBE, choices=TASKS)
    parser.add_argument("--condition", default="action_offset", choices=FAILURE_CONDITIONS)
    parser.add_argument("--episodes", type=int, default=episodes)
    parser.add_argument("--seed", type=int, default=100_000)
    parser.add_argument("--lead_steps", type=int, default=OperatorConfig.lead_steps)
    parser.add_argument("--sight_steps", type=int, default=OperatorConfig.sight_steps)
    parser.add_argument("--rotations", action="store_true", help="the T+R cell's faults (rotation words too)")


def fault_env(args, **operator) -> AlohaOrpaGymEnv:
    """The benchmark's draws of --condition (its T+R cell's with --rotations) on --task; a discrete operator
    unless `operator` (OperatorConfig fields) says otherwise."""
    method = METHODS["orpa_rot_discrete" if args.rotations else "orpa_discrete"]
    operator = OperatorConfig(lead_steps=args.lead_steps, sight_steps=args.sight_steps, **operator)
    return AlohaOrpaGymEnv(
        task=args.task,
        failure=failure_config(BenchmarkConfig(), args.condition, method),
        operator=operator,
        render_mode=None,
    )


def fault_run(description: str, episodes: int, policy_help: str = "a saved act folder", **operator):
    """A diagnostic's common start: --policy and the fault flags parsed, the policy loaded, its env made; returns
    (args, policy, pre, post, env)."""
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", required=True, help=policy_help)
    add_fault_args(parser, episodes=episodes)
    args = parser.parse_args()
    return (args, *load(args.policy), fault_env(args, **operator))
