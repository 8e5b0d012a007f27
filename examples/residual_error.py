"""How far act_orpa's corrected command is from the exact "undo the fault", step by step, under action_offset.

    MUJOCO_GL=egl .venv/bin/python examples/residual_error.py --policy <act_orpa checkpoint> [--task <gym-aloha id>] \
        [--episodes 12] [--sight_steps 25] [--steps 300] [--rotations]

For every step once the simulated operator has spoken: the grip point of the command the policy sent,
minus the grip point of the exact correction (the base's own action shifted by minus the true fault,
through the fault's IK), in cm, world frame. A residual that undoes the fault exactly scores 0; one that
ignores the word scores the fault. The mean error per axis tells which words it under- or over-corrects
(for a `too_left` fault of dx = -2 cm, a mean dx of +1 cm is 1 cm too far back to the right). Seeds 100000
upward, the benchmark's. The base's action is ActOrpaPolicy.base_action(). `--rotations` draws the faults of
the benchmark's T+R cell and also prints the angle between the two grip orientations, in radians.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from _policy import action, load

from lerobot_orpa.benchmark.config import METHODS, BenchmarkConfig
from lerobot_orpa.benchmark.run import failure_config
from lerobot_orpa.envs.aloha_orpa import AlohaOrpaGymEnv
from lerobot_orpa.envs.failure import FailureConfig
from lerobot_orpa.envs.operator import OperatorConfig
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES, StreamShift
from lerobot_orpa.sim import TASKS, TRANSFER_CUBE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", required=True, help="a saved act_orpa folder")
    parser.add_argument("--task", default=TRANSFER_CUBE, choices=TASKS)
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--seed", type=int, default=100_000)
    parser.add_argument("--sight_steps", type=int, default=OperatorConfig.sight_steps)
    parser.add_argument("--steps", type=int, default=300, help="steps per episode looked at")
    parser.add_argument("--rotations", action="store_true", help="the T+R cell's faults (rotation words too)")
    args = parser.parse_args()

    policy, pre, post = load(args.policy)
    if policy.config.type != "act_orpa":
        raise SystemExit(f"--policy is a {policy.config.type!r} checkpoint; give an act_orpa one")
    failure = (failure_config(BenchmarkConfig(), "action_offset", METHODS["orpa_rot_discrete"]) if args.rotations
               else FailureConfig(condition="action_offset"))
    env = AlohaOrpaGymEnv(task=args.task, failure=failure,
                          operator=OperatorConfig(sight_steps=args.sight_steps), render_mode=None)
    kinematics = AlohaKinematics(*SHIFT_TOLERANCES)  # FK is exact; the tolerances are the fault's IK
    norms, angles = [], []
    for seed in range(args.seed, args.seed + args.episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        ep = env.episode
        exact = StreamShift(kinematics, ep.arm, -ep.offset)
        errors, turns = [], []
        for _ in range(args.steps):
            a = action(policy, pre, post, env, obs)
            with torch.inference_mode():
                base = post(policy.base_action())[0].numpy()
            if env.operator.n_feedback:
                ideal = base + exact.delta(base)
                (sent, q_sent), (want, q_want) = kinematics.fk(a, ep.arm), kinematics.fk(ideal, ep.arm)
                errors.append(sent - want)
                turns.append(2 * np.arccos(min(1.0, abs(float(q_sent @ q_want)))))
            obs, _, success, _, _ = env.step(a)
            if success:
                break
        errors = np.asarray(errors).reshape(-1, 3) * 100
        norms.append(np.linalg.norm(errors, axis=1))
        angles.append(np.asarray(turns))
        size = f"{ep.magnitude:.3f} rad" if any(ep.offset[3:]) else f"{ep.magnitude * 100:.1f} cm"
        fault = np.round(ep.offset[:3] * 100, 1).tolist()
        turn = f", mean angle {angles[-1].mean():.3f} rad" if args.rotations and turns else ""
        print(f"{seed} {ep.arm} {ep.direction} {size} (fault {fault} cm):"
              f" mean error {np.round(errors.mean(0), 2).tolist()} cm, mean |error| {norms[-1].mean():.2f} cm"
              f"{turn}")
    print(f"mean |error| over {args.episodes} episodes: {np.concatenate(norms).mean():.2f} cm"
          + (f", mean angle {np.concatenate(angles).mean():.3f} rad" if args.rotations else ""))


if __name__ == "__main__":
    main()
