"""Does a correction by the opposite turn undo a turn fault? No policy needed: scripted cube demos.

    MUJOCO_GL=egl .venv/bin/python tools/turn_cancellation.py [--seeds 100009 100035 100124 100014 100036]

For each benchmark seed of the T+R cell (its fault drawn as the benchmark does), every action of the
episode's scripted demo is shifted by a correction `StreamShift(-offset)` and then by the fault
`StreamShift(+offset)`, as the env executes a corrected action. Prints how far the executed grip point ends
from the demo's (max over the episode, mm and rad). Then a 0.3 rad yaw alone on seed 100000's demo (right
arm): how far the fault's grip point ends from the demo's turned by exactly that yaw.
"""

from __future__ import annotations

import argparse

import numpy as np

from lerobot_orpa.benchmark.config import METHODS, BenchmarkConfig
from lerobot_orpa.benchmark.run import failure_config
from lerobot_orpa.core.tasks import sample_object_pose
from lerobot_orpa.envs.failure import draw_episode
from lerobot_orpa.envs.operator import pose_error
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES, StreamShift
from lerobot_orpa.sim import scripted_trajectory

TASK = "AlohaTransferCube-v0"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[100009, 100035, 100124, 100014, 100036])
    args = parser.parse_args()
    kin = AlohaKinematics(*SHIFT_TOLERANCES)
    failure = failure_config(BenchmarkConfig(), "action_offset", METHODS["orpa_rot_discrete"])
    for seed in args.seeds:
        ep = draw_episode(failure, TASK, seed)
        fault, correction = StreamShift(kin, ep.fault.arm, ep.offset), StreamShift(kin, ep.fault.arm, -ep.offset)
        misses = []
        for action in scripted_trajectory(TASK, ep.object_pose):
            corrected = action + correction.delta(action)
            miss = pose_error(*kin.fk(corrected + fault.delta(corrected), ep.fault.arm), *kin.fk(action, ep.fault.arm))
            misses.append((np.linalg.norm(miss[:3]), np.linalg.norm(miss[3:])))
        pos, rot = np.max(misses, axis=0)
        print(
            f"{seed} {ep.fault.word} {ep.fault.size:.3f} rad {ep.fault.arm}: correction + fault miss the demo by "
            f"up to {pos * 1000:.1f} mm, {rot:.3f} rad"
        )

    yaw = np.array([0, 0, 0, 0, 0, 0.3])
    shift = StreamShift(kin, "right", yaw)
    worst = 0.0
    for action in scripted_trajectory(TASK, sample_object_pose(TASK, np.random.default_rng(100000))):
        pos = kin.fk(action + shift.delta(action), "right")[0]
        worst = max(worst, float(np.linalg.norm(pos - kin.fk(action, "right")[0])))
    print(f"0.3 rad yaw, seed 100000, right arm: grip point within {worst * 1000:.1f} mm of the demo's")


if __name__ == "__main__":
    main()
