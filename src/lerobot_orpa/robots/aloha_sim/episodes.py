"""Which object pose episode i of a seed has: one rule shared by the sim robot and its scripted teleop."""

from __future__ import annotations

import numpy as np

# ALOHA's 7 joints per arm in gym-aloha's qpos order, named as lerobot's aloha datasets name them.
ARM_JOINTS = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate", "gripper")
MOTORS = tuple(f"{arm}_{joint}" for arm in ("left", "right") for joint in ARM_JOINTS)
ACTION_KEYS = tuple(f"{m}.pos" for m in MOTORS)


def episode_object_pose(task: str, seed: int, episode: int) -> np.ndarray:
    """The object pose episode `episode` starts from: seeded by (seed, episode), independent of history."""
    from lerobot_orpa.sim import sample_object_pose  # the sim (mujoco) loads only when used

    return sample_object_pose(task, np.random.default_rng([seed, episode]))
