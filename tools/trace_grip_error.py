"""Where the faulty arm's grip point is, against the reference demo, along aloha_orpa episodes.

    MUJOCO_GL=egl .venv/bin/python tools/trace_grip_error.py --policy <checkpoint> \
        --condition action_offset --seeds 100006,100009 [--lead_steps 40] [--mode continuous]

One line per seed: the fault (arm, word, size), the step the operator judged, what it said, the episode's
max reward; then the grip error (actual - reference, cm, world frame) every 20 steps up to the reference
grasp. It shows what a success rate hides: whether the policy holds a fault at its size, amplifies it after
its next chunk, or is brought back by the feedback. Episodes run one at a time through the same processors
lerobot-eval uses.
"""

from __future__ import annotations

import argparse

import numpy as np

from _oracle import grip_error
from _policy import action, load
from lerobot_orpa.envs.aloha_orpa import AlohaOrpaGymEnv
from lerobot_orpa.envs.failure import FailureConfig
from lerobot_orpa.envs.operator import OperatorConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", required=True, help="a saved act / act_orpa / act_ik folder")
    parser.add_argument("--condition", default="action_offset")
    parser.add_argument("--seeds", default="100000,100001,100002")
    parser.add_argument("--lead_steps", type=int, default=OperatorConfig.lead_steps)
    parser.add_argument("--sight_steps", type=int, default=OperatorConfig.sight_steps)
    parser.add_argument("--until", type=int, default=300, help="last step traced (cube grasps: right 131, left 291)")
    parser.add_argument("--mode", default="discrete", choices=["discrete", "continuous"])
    parser.add_argument("--every", type=int, default=20)
    args = parser.parse_args()

    policy, pre, post = load(args.policy)
    env = AlohaOrpaGymEnv(
        failure=FailureConfig(condition=args.condition),
        operator=OperatorConfig(mode=args.mode, lead_steps=args.lead_steps, sight_steps=args.sight_steps),
        render_mode=None,
    )
    for seed in (int(s) for s in args.seeds.split(",")):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        fault = env.episode.fault
        trace, max_reward = {}, 0.0
        for t in range(1, 401):
            obs, reward, done, _, _ = env.step(action(policy, pre, post, env, obs))
            max_reward = max(max_reward, reward)
            error = grip_error(env)  # None under `none`
            if t % args.every == 0 and error is not None and t <= args.until:
                trace[t] = error[:3] * 100
            if done:
                break
        said = env.operator.feedback
        print(
            f"seed {seed}: {fault.arm} arm {fault.word} {fault.size * 100:.1f} cm; judged at step "
            f"{env.operator.judge_step}, said {said.token} {np.round(said.vector[:3] * 100, 1).tolist()} cm; "
            f"max reward {max_reward:.0f}"
        )
        print("   " + "  ".join(f"{t}: {np.round(e, 1).tolist()}" for t, e in trace.items()))


if __name__ == "__main__":
    main()
