"""How far the continuous operator's vector is from the true fault, `named` against `full`, under action_offset.

    MUJOCO_GL=egl .venv/bin/python tools/operator_vector.py --policy <ACT checkpoint> [--episodes 50]
        [--task AlohaInsertion-v0] [--rotations]

Runs the policy (before any feedback every method acts as its base) on the benchmark's action_offset faults
with a continuous operator and, at the moment it speaks, compares with the fault's true offset (word
direction x size): the whole error it sees (`full`) and the word's direction times the error along it
(`named`). Translations in cm (x, y, z), turns in rad (roll, pitch, yaw); seeds 100000 upward.
"""

from __future__ import annotations

import numpy as np

from _policy import fault_run, until_spoken
from lerobot_orpa.core.feedback import DIRECTIONS, ROTATIONS, Feedback


def main() -> None:
    args, policy, pre, post, env = fault_run(
        __doc__, 50, "a saved act folder (or act_orpa / act_ik)", mode="continuous", vector="full"
    )
    distances = {(kind, name): [] for kind in ("shift", "turn") for name in ("full", "named")}
    for seed in range(args.seed, args.seed + args.episodes):
        said, ep = until_spoken(policy, pre, post, env, seed), env.episode
        if said.token not in DIRECTIONS:
            print(f"seed {seed}: said {said.token}")
            continue
        true = DIRECTIONS[ep.fault.word] * ep.fault.size
        full = said.vector.astype(np.float64)  # `named` is what the operator makes of it (SimulatedOperator._utterance)
        named = Feedback.directional(said.token, float(full @ DIRECTIONS[said.token])).vector.astype(np.float64)
        kind, part, unit = ("turn", slice(3, 6), 1.0) if ep.fault.word in ROTATIONS else ("shift", slice(0, 3), 100.0)
        for name, v in (("full", full), ("named", named)):
            distances[(kind, name)].append(np.linalg.norm(v[part] - true[part]) * unit)
        print(
            f"seed {seed}: {ep.fault.arm} {ep.fault.word} {ep.fault.size * unit:.3f}, said {said.token} at step "
            f"{env.operator.judge_step}: full {np.round(full[part] * unit, 3).tolist()}, named "
            f"{np.round(named[part] * unit, 3).tolist()}"
        )
    for (kind, name), d in distances.items():
        if d:
            print(
                f"{kind}s, {name}: {np.mean(d):.3f} {'cm' if kind == 'shift' else 'rad'} from the fault on average "
                f"(median {np.median(d):.3f}, max {np.max(d):.3f}), {len(d)} episodes"
            )


if __name__ == "__main__":
    main()
