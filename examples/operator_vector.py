"""How far the continuous operator's vector is from the true fault, `named` against `full`, under action_offset.

    MUJOCO_GL=egl .venv/bin/python examples/operator_vector.py --policy <ACT checkpoint> [--episodes 50]

Runs the policy (before any feedback every method acts as its base) under action_offset with a continuous
operator and, at the moment it speaks, compares with the fault's true offset (word direction x size): the
whole error it sees (`full`) and the word's direction times the error along it (`named`). Distances in cm;
seeds 100000 upward, the benchmark's.
"""

from __future__ import annotations

import argparse

import numpy as np
from _policy import action, load

from lerobot_orpa.envs.aloha_orpa import AlohaOrpaGymEnv
from lerobot_orpa.envs.failure import FailureConfig
from lerobot_orpa.envs.operator import OperatorConfig
from lerobot_orpa.feedback import DIRECTIONS, Feedback


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", required=True, help="a saved act folder (or act_orpa / act_ik)")
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()

    policy, pre, post = load(args.policy)
    env = AlohaOrpaGymEnv(failure=FailureConfig(condition="action_offset"),
                          operator=OperatorConfig(mode="continuous", vector="full"), render_mode=None)
    distances = {"full": [], "named": []}
    for seed in range(100000, 100000 + args.episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        while env.operator.n_feedback == 0:
            obs, _, done, _, _ = env.step(action(policy, pre, post, env, obs))
            if done:
                break
        said, ep = env.operator.feedback, env.episode
        if said.token not in DIRECTIONS:
            print(f"seed {seed}: said {said.token}")
            continue
        true = DIRECTIONS[ep.direction] * ep.magnitude
        full = said.vector.astype(np.float64)  # `named` is what the operator makes of it (SimulatedOperator._utterance)
        named = Feedback.directional(said.token, float(full @ DIRECTIONS[said.token])).vector.astype(np.float64)
        vectors = {"full": full, "named": named}
        for name, v in vectors.items():
            distances[name].append(np.linalg.norm(v[:3] - true[:3]) * 100)
        print(f"seed {seed}: {ep.arm} {ep.direction} {ep.magnitude * 100:.1f} cm, said {said.token} at step "
              f"{env.operator.judge_step}: full {np.round(vectors['full'][:3] * 100, 1).tolist()}, named "
              f"{np.round(vectors['named'][:3] * 100, 1).tolist()}")
    for name, d in distances.items():
        print(f"{name}: {np.mean(d):.2f} cm from the fault on average (median {np.median(d):.2f}, max {np.max(d):.2f}), "
              f"{len(d)} episodes")


if __name__ == "__main__":
    main()
