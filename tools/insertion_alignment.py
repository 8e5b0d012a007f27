"""Where a base ACT loses the insertion: in the grasp (the object sits elsewhere in the hand) or in the arms'
placement afterwards (the hands meet elsewhere), against the scripted demo of the same seed.

    MUJOCO_GL=egl .venv/bin/python tools/insertion_alignment.py --policy <ACT checkpoint> [--episodes 30]

Each seed (100000 upward, the benchmark's) runs the policy under `none` and the scripted demo for the same
peg and socket, and compares them at the step the demo starts to insert (270): the peg in the right hand and
the socket in the left (object minus grip point, the grasp's error) and the peg against the socket (what the
insertion needs). Errors are policy minus demo, in mm, world frame (x: the insertion axis). Per seed it
also prints the right grip point against the peg once descended (step 140, the demo's fingers start to
close) and the step each right gripper has closed on the peg (its joint below 0.6 after step 100).
"""

from __future__ import annotations

import argparse

import numpy as np

from _policy import action, load
from lerobot_orpa.core.tasks import INSERTION
from lerobot_orpa.envs.aloha_orpa import AlohaOrpaGymEnv
from lerobot_orpa.envs.failure import FailureConfig
from lerobot_orpa.sim import AlohaSim, scripted_trajectory


def _geometry(sim: AlohaSim) -> dict[str, np.ndarray]:
    state = sim.env_state()
    peg, socket = state[:3], state[7:10]
    return {
        "peg in hand": peg - sim.gripper_pose("right")[0],
        "socket in hand": socket - sim.gripper_pose("left")[0],
        "peg - socket": peg - socket,
    }


def _closed(sim: AlohaSim) -> bool:
    return sim.qpos()[13] < 0.6  # the right gripper's joint: open ~0.97, on the peg ~0.35


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", required=True, help="a saved act folder")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--step", type=int, default=270, help="compared at this step (insertion: insert 270)")
    args = parser.parse_args()

    policy, pre, post = load(args.policy)
    env = AlohaOrpaGymEnv(task=INSERTION, failure=FailureConfig(condition="none"), render_mode=None)
    demo = AlohaSim(INSERTION)
    rows = []
    for seed in range(100000, 100000 + args.episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        demo.reset(env.episode.object_pose)
        scripted = scripted_trajectory(INSERTION, env.episode.object_pose)
        best, at_step, closed, descended = 0.0, None, {"policy": None, "demo": None}, None
        for t in range(1, 401):
            obs, reward, done, _, _ = env.step(action(policy, pre, post, env, obs))
            if t <= args.step:
                demo.step(scripted[t - 1])
            for name, sim in (("policy", env._sim), ("demo", demo)):
                if closed[name] is None and 100 < t <= args.step and _closed(sim):  # after the descent
                    closed[name] = t
            if t == 140:
                descended = {
                    name: (sim.gripper_pose("right")[0] - sim.env_state()[:3]) * 1000
                    for name, sim in (("policy", env._sim), ("demo", demo))
                }
            if t == args.step:
                mine, ref = _geometry(env._sim), _geometry(demo)
                at_step = {k: (mine[k] - ref[k]) * 1000 for k in mine}
            best = max(best, reward)
            if done:
                break
        rows.append((seed, best, at_step, descended, closed))
        print(
            f"seed {seed}: max reward {best:.0f}; right grip - peg at step 140 "
            f"{np.round(descended['policy'], 0).tolist()} "
            f"(demo {np.round(descended['demo'], 0).tolist()}); "
            f"right gripper closed at step {closed['policy']} (demo {closed['demo']}); "
            + "; ".join(f"{k} {np.round(v, 1).tolist()}" for k, v in at_step.items()),
            flush=True,
        )
    for label, keep in (("inserted (4)", lambda r: r == 4), ("not inserted", lambda r: r < 4)):
        group = [r[2] for r in rows if keep(r[1])]
        if not group:
            continue
        print(f"{label}, {len(group)} episodes, median |error| per axis (mm):")
        for k in group[0]:
            print(f"   {k}: {np.round(np.median([np.abs(g[k]) for g in group], axis=0), 1).tolist()}")
    late = [r[4]["policy"] - r[4]["demo"] for r in rows if r[4]["policy"] and r[4]["demo"]]
    across = [abs(r[3]["policy"][1] - r[3]["demo"][1]) for r in rows]
    print(
        f"right gripper closes {np.mean(late):.1f} steps after the demo's on average ({len(late)} episodes); "
        f"its grip point is {np.mean(across):.1f} mm off the demo's across the peg (y) at step 140"
    )


if __name__ == "__main__":
    main()
