"""Latency from a spoken correction to the corrected action, per method, in one run (read the ratios).

    MUJOCO_GL=egl .venv/bin/python tools/bench_utterance.py --orpa=<act_orpa checkpoint> \
        --olaf=<act_olaf checkpoint> [--ik=<act_ik checkpoint>] [--repeats 200]

Each step hears a new phrase, the worst case: lerobot_orpa.language reads it, the feedback joins the observation
of a cube-transfer scene, and lerobot's pre-processor, the policy's select_action and the post-processor give
the action, as a rollout's inference engine does (session/inference.py). Prints p50 / p99 milliseconds a step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.factory import get_policy_class, make_pre_post_processors
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE

import lerobot_policy_act_orpa  # noqa: F401  (registers the policies)
from lerobot_orpa.core.tasks import TRANSFER_CUBE, sample_object_pose
from lerobot_orpa.language import parse_feedback
from lerobot_orpa.sim import AlohaSim

PHRASES = ("move left a bit", "you're too high", "right gripper 2 cm closer to me", "perfect", "go up slightly")


def load(path: str):
    config = PreTrainedConfig.from_pretrained(path)
    config.device = "cpu"
    policy = get_policy_class(config.type).from_pretrained(path, config=config).eval()
    pre, post = make_pre_post_processors(config, pretrained_path=path)
    return policy, pre, post


def step_ms(path: str, repeats: int, observation: dict) -> np.ndarray:
    policy, pre, post = load(path)
    policy.reset()
    times = []
    for i in range(repeats):
        start = time.perf_counter()
        feedback = parse_feedback(PHRASES[i % len(PHRASES)])
        frame = {**observation, **{k: torch.as_tensor(v) for k, v in feedback.as_frame().items()}}
        with torch.inference_mode():
            post(policy.select_action(pre(frame)))
        times.append(time.perf_counter() - start)
    return 1e3 * np.asarray(times[5:])  # the first steps build caches


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--orpa", required=True)
    parser.add_argument("--olaf", required=True)
    parser.add_argument("--ik")
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    torch.set_num_threads(1)
    sim = AlohaSim(TRANSFER_CUBE)
    sim.reset(sample_object_pose(TRANSFER_CUBE, np.random.default_rng(0)))
    observation = {
        OBS_STATE: torch.as_tensor(sim.qpos(), dtype=torch.float32),
        OBS_ENV_STATE: torch.as_tensor(sim.env_state(), dtype=torch.float32),
    }
    parse = []
    for i in range(2000):
        start = time.perf_counter()
        parse_feedback(PHRASES[i % len(PHRASES)])
        parse.append(time.perf_counter() - start)
    print(f"parse only: p50 {1e3 * np.percentile(parse, 50):.3f} ms, p99 {1e3 * np.percentile(parse, 99):.3f} ms")
    methods = {"ACT+ORPA": args.orpa, "ACT+OLAF": args.olaf, **({"ACT+IK": args.ik} if args.ik else {})}
    for name, path in methods.items():
        ms = step_ms(path, args.repeats, observation)
        print(f"{name}: utterance -> action p50 {np.percentile(ms, 50):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms")


if __name__ == "__main__":
    main()
