"""Step cost: stock gym-aloha (3 cameras rendered per step) vs AlohaSim fast top 480x640 vs AlohaSim no cameras.

MUJOCO_GL=egl python tools/bench_sim_step.py --steps 50
"""

import argparse
import time

import gym_aloha  # noqa: F401  (registers gym_aloha/*)
import gymnasium as gym
import numpy as np

from lerobot_orpa.core.tasks import TRANSFER_CUBE, sample_object_pose
from lerobot_orpa.sim import AlohaSim, scripted_trajectory


def per_step(step, n: int) -> float:
    step(0)  # first call builds render contexts
    start = time.perf_counter()
    for t in range(1, n + 1):
        step(t)
    return (time.perf_counter() - start) / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=50)
    n = ap.parse_args().steps
    pose = sample_object_pose(TRANSFER_CUBE, np.random.default_rng(0))
    actions = scripted_trajectory(TRANSFER_CUBE, pose)

    env = gym.make("gym_aloha/AlohaTransferCube-v0", obs_type="pixels")
    env.reset(seed=0)
    stock = per_step(lambda t: env.step(actions[t].astype(np.float32)), n)

    def sim_step(sim):
        sim.reset(pose)

        def step(t):
            sim.step(actions[t])
            sim.render()

        return step

    fast = per_step(sim_step(AlohaSim(TRANSFER_CUBE, ("top",), 480, 640, "fast")), n)
    blind = per_step(sim_step(AlohaSim(TRANSFER_CUBE)), n)
    print(f"stock gym-aloha pixels (renders top+angle+front_close 480x640): {stock * 1e3:8.2f} ms/step")
    print(
        f"AlohaSim fast, top 480x640:                                     {fast * 1e3:8.2f} ms/step "
        f"({stock / fast:.1f}x faster)"
    )
    print(
        f"AlohaSim no cameras:                                            {blind * 1e3:8.2f} ms/step "
        f"({stock / blind:.0f}x faster)"
    )


if __name__ == "__main__":
    main()
