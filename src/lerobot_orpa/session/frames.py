"""Operator feedback (and a sim's object pose) as dataset columns, beside everything lerobot writes.

lerobot's record loop (and the rollout strategies) build each frame with build_dataset_frame, which
only knows float vectors named after robot features and images, so it cannot fill the int64 feedback
features, nor a sim robot's observation.environment_state. SessionFrames is the seam: it stands in for
the LeRobotDataset those loops receive, shows them the features without our columns, and adds ours,
for that frame's control step, to every frame before the real add_frame.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lerobot_orpa.core.feedback import DATASET_FEATURES, Feedback
from lerobot_orpa.errors import ConfigError


def session_features(features: dict, robot) -> dict:
    """The dataset features plus the feedback columns and, for a sim robot, its environment state."""
    ours = {**DATASET_FEATURES, **getattr(robot, "environment_features", {})}
    clash = [k for k in ours if k in features]
    if clash:
        raise ConfigError(f"the robot's features already contain {clash}; rename them (--rename_map) first")
    return {**features, **ours}


def session_columns(robot, feedback_at: Callable[[int], Feedback]) -> Callable[[int], dict]:
    """Our columns of the frame at control step `step`: the feedback in force, the observed object pose."""
    env_keys = list(getattr(robot, "environment_features", {}))

    def columns(step: int) -> dict:
        values = feedback_at(step).as_frame()
        for key in env_keys:
            values[key] = np.asarray(robot.observed_environment_state, dtype=np.float32)
        return values

    return columns


class SessionFrames:
    """A LeRobotDataset whose frames also get `columns_at(step)` (see session_columns)."""

    def __init__(self, dataset, columns_at: Callable[[int], dict], extra_keys):
        self.dataset = dataset
        self.columns_at = columns_at
        self.step = 0
        self.features = {k: v for k, v in dataset.features.items() if k not in set(extra_keys)}

    def start_episode(self) -> None:
        self.step = 0

    def add_frame(self, frame: dict) -> None:
        self.dataset.add_frame({**frame, **self.columns_at(self.step)})
        self.step += 1

    def __getattr__(self, name):  # fps, writer, meta, num_episodes, ...: the real dataset's
        return getattr(self.dataset, name)
