"""How far act_orpa's corrected command is from the exact "undo the fault", step by step, under action_offset.

    MUJOCO_GL=egl .venv/bin/python tools/residual_error.py --policy <act_orpa checkpoint> [--task <gym-aloha id>] \
        [--episodes 12] [--sight_steps 25] [--steps 300] [--rotations]

For every step once the simulated operator has spoken: the grip point of the command the policy sent,
minus the grip point of the exact correction (the base's own action shifted by minus the true fault,
through the fault's IK), in cm, world frame. A residual that undoes the fault exactly scores 0; one that
ignores the word scores the fault. The mean error per axis tells which words it under- or over-corrects
(for a `too_left` fault of dx = -2 cm, a mean dx of +1 cm is 1 cm too far back to the right). Seeds 100000
upward, the benchmark's. The base's action is read from act_orpa's kept chunk (_oracle.base_action).
`--rotations` draws the faults of the benchmark's T+R cell and also prints the angle between the two grip
orientations, in radians.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from _oracle import base_action
from _policy import action, add_fault_args, fault_env, load
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES, StreamShift


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", required=True, help="a saved act_orpa folder")
    add_fault_args(parser, episodes=12)
    parser.add_argument("--steps", type=int, default=300, help="steps per episode looked at")
    args = parser.parse_args()

    policy, pre, post = load(args.policy)
    if policy.config.type != "act_orpa":
        raise SystemExit(f"--policy is a {policy.config.type!r} checkpoint; give an act_orpa one")
    env = fault_env(args)
    kinematics = AlohaKinematics(*SHIFT_TOLERANCES)  # FK is exact; the tolerances are the fault's IK
    norms, angles = [], []
    for seed in range(args.seed, args.seed + args.episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        ep, fault = env.episode, env.episode.fault
        exact = StreamShift(kinematics, fault.arm, -ep.offset)
        errors, turns = [], []
        for _ in range(args.steps):
            a = action(policy, pre, post, env, obs)
            with torch.inference_mode():
                base = post(base_action(policy))[0].numpy()
            if env.operator.n_feedback:
                ideal = base + exact.delta(base)
                (sent, q_sent), (want, q_want) = kinematics.fk(a, fault.arm), kinematics.fk(ideal, fault.arm)
                errors.append(sent - want)
                turns.append(2 * np.arccos(min(1.0, abs(float(q_sent @ q_want)))))
            obs, _, success, _, _ = env.step(a)
            if success:
                break
        errors = np.asarray(errors).reshape(-1, 3) * 100
        norms.append(np.linalg.norm(errors, axis=1))
        angles.append(np.asarray(turns))
        size = f"{fault.size:.3f} rad" if any(ep.offset[3:]) else f"{fault.size * 100:.1f} cm"
        shift = np.round(ep.offset[:3] * 100, 1).tolist()
        turn = f", mean angle {angles[-1].mean():.3f} rad" if args.rotations and turns else ""
        print(
            f"{seed} {fault.arm} {fault.word} {size} (fault {shift} cm):"
            f" mean error {np.round(errors.mean(0), 2).tolist()} cm, mean |error| {norms[-1].mean():.2f} cm"
            f"{turn}"
        )
    print(
        f"mean |error| over {args.episodes} episodes: {np.concatenate(norms).mean():.2f} cm"
        + (f", mean angle {np.concatenate(angles).mean():.3f} rad" if args.rotations else "")
    )


if __name__ == "__main__":
    main()
