"""How far act_ik's `fixed` joint offset drifts from the end-effector offset it was solved for.

    .venv/bin/python tools/fixed_offset_drift.py [--seeds 0 1] [--size 0.025] [--at 25]

The paper's IK baseline turns a word into one joint change, solved at the action the word arrives at, and
adds it to every later action. Along the scripted cube-transfer demo of each seed, this prints what that
joint change (solved at step --at, for --size metres along each axis, per arm) moves the grip point by at
later steps, in cm, world frame. `tracking` (re-solved as the arm moves) stays on the offset by design.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from lerobot_orpa.core.tasks import sample_object_pose
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES, StreamShift
from lerobot_orpa.sim import scripted_trajectory

TASK = "AlohaTransferCube-v0"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--size", type=float, default=0.025)
    parser.add_argument("--at", type=int, default=25)
    parser.add_argument("--steps", type=int, nargs="+", default=[60, 90, 120, 160])
    args = parser.parse_args()
    kinematics = AlohaKinematics(*SHIFT_TOLERANCES)
    print(f"grip point moved (cm, x y z) by a joint change solved at step {args.at} for {args.size * 100:g} cm")
    print("seed arm   axis " + " | ".join(f"step {t:>3}".ljust(17) for t in [args.at, *args.steps]))
    for seed in args.seeds:
        demo = scripted_trajectory(TASK, sample_object_pose(TASK, np.random.default_rng(seed)))
        for arm in ("left", "right"):
            for axis in range(3):
                offset = np.zeros(6)
                offset[axis] = args.size
                shift = StreamShift(kinematics, arm, offset, resolve_rad=math.inf)
                cells = []
                for t in [args.at, *args.steps]:
                    moved = kinematics.fk(demo[t] + shift.delta(demo[t]), arm)[0] - kinematics.fk(demo[t], arm)[0]
                    cells.append(" ".join(f"{v * 100:+.1f}" for v in moved).ljust(17))
                print(f"{seed:>4} {arm:<5} {'xyz'[axis]:>4} " + " | ".join(cells))


if __name__ == "__main__":
    main()
