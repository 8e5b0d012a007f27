"""Which arm a word that names none is about: at the operator's first word under action_offset, the arm whose
joints sit off the action sent the step before (core.robot.arm_off_command), against the faulty arm.

    MUJOCO_GL=egl .venv/bin/python tools/unnamed_arm.py --policy <ACT checkpoint> [--episodes 200]
        [--task AlohaTransferCube-v0]

Prints, over the benchmark's action_offset episodes on the base ACT, how often the rule names the faulty arm,
the other arm, or neither (then the word stays with both arms), and the spread of the two arms' gaps.
"""

from __future__ import annotations

import argparse

import numpy as np

from _policy import action, add_fault_args, fault_env, load
from lerobot_orpa.core.robot import ARM_JOINTS, arm_off_command


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", required=True)
    add_fault_args(parser, episodes=200)
    args = parser.parse_args()
    policy, pre, post = load(args.policy)
    env = fault_env(args)
    counts = {"faulty": 0, "other": 0, "neither": 0}
    faulty_gap, other_gap = [], []
    for k in range(args.episodes):
        obs, _ = env.reset(seed=args.seed + k)
        policy.reset()
        sent = None
        for _ in range(400):
            sent = action(policy, pre, post, env, obs)
            obs, _, terminated, truncated, _ = env.step(sent)
            if env.operator.n_feedback or terminated or truncated:
                break
        arm, state = env.episode.fault.arm, obs["agent_pos"]
        said = arm_off_command(state, sent)
        counts["neither" if said is None else "faulty" if said == arm else "other"] += 1
        gaps = {a: float(np.abs(state[j] - sent[j]).sum()) for a, j in ARM_JOINTS.items()}
        faulty_gap.append(gaps[arm])
        other_gap.append(gaps["left" if arm == "right" else "right"])
    n = args.episodes
    print(f"{args.task}, {n} action_offset episodes, at the operator's first word:")
    print(
        "  the rule names "
        + ", ".join(f"{key} arm {v}/{n}" if key != "neither" else f"neither {v}/{n}" for key, v in counts.items())
    )
    ratio = np.array(faulty_gap) / np.maximum(other_gap, 1e-9)
    print(
        "  faulty arm's gap over the other's: "
        + " / ".join(f"p{q} {np.percentile(ratio, q):.2f}" for q in (1, 5, 25, 50))
    )
    for name, gaps in (("faulty", faulty_gap), ("other", other_gap)):
        print(
            f"  {name} arm's summed joint gap to its last command: "
            + " / ".join(f"p{q} {np.percentile(gaps, q):.3f}" for q in (5, 50, 95))
            + " rad"
        )


if __name__ == "__main__":
    main()
