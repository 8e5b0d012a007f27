"""Which object pose episode i of a seed has: one rule shared by the sim robot and its scripted teleop."""

from __future__ import annotations

import numpy as np

from lerobot_orpa.core.robot import MOTORS
from lerobot_orpa.core.tasks import sample_object_pose

ACTION_KEYS = tuple(f"{m}.pos" for m in MOTORS)  # lerobot's motor feature names


def episode_object_pose(task: str, seed: int, episode: int) -> np.ndarray:
    """The object pose episode `episode` starts from: seeded by (seed, episode), independent of history."""
    return sample_object_pose(task, np.random.default_rng([seed, episode]))
