"""Operator feedback (and a sim's object pose) as dataset columns, beside everything lerobot writes.

lerobot's record loop (and the rollout strategies) build each frame with build_dataset_frame, which
only knows float vectors named after robot features and images, so it cannot fill the int64 feedback
features, nor a sim robot's observation.environment_state. SessionFrames is the seam: it stands in for
the LeRobotDataset those loops receive, shows them the features without our columns, and adds ours,
for that frame's control step, to every frame before the real add_frame. What the operator said at a
frame goes to lerobot's language_events column, which lerobot writes only into a finished dataset: the
rows are kept with the saved episodes and written when the dataset is finalized (session/interjections.py).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from lerobot.datasets.language import LANGUAGE_EVENTS

from lerobot_orpa.core.feedback import DATASET_FEATURES, Feedback
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.session.interjections import interjection, write_interjections


def session_features(features: dict, robot) -> dict:
    """The dataset features plus the feedback columns and, for a sim robot, its environment state."""
    ours = {**DATASET_FEATURES, **getattr(robot, "environment_features", {})}
    clash = [k for k in ours if k in features]
    if clash:
        raise ConfigError(f"the robot's features already contain {clash}; rename them (--rename_map) first")
    return {**features, **ours}


def session_columns(
    robot, feedback_at: Callable[[int], Feedback], said: Callable[[], list[str]]
) -> Callable[[int], dict]:
    """Our columns of the frame at control step `step`: the feedback in force, the sentences that took effect
    with it (`said()` after `feedback_at(step)`, as language_events rows), the observed object pose."""
    env_keys = list(getattr(robot, "environment_features", {}))

    def columns(step: int) -> dict:
        values = feedback_at(step).as_frame()
        values[LANGUAGE_EVENTS] = [interjection(text) for text in said()]
        for key in env_keys:
            values[key] = np.asarray(robot.observed_environment_state, dtype=np.float32)
        return values

    return columns


class SessionFrames:
    """A LeRobotDataset whose frames also get `columns_at(step)` (see session_columns); `step` is the frame
    index in the episode being recorded, `said[episode]` the (frame, language rows) of each saved episode."""

    def __init__(self, dataset, columns_at: Callable[[int], dict], extra_keys):
        self.dataset = dataset
        self.columns_at = columns_at
        self.features = {k: v for k, v in dataset.features.items() if k not in set(extra_keys)}
        self.said: dict[int, list[tuple[int, list[dict]]]] = {}
        self._finalized = False
        self._new_episode()

    def _new_episode(self) -> None:
        self.step = 0
        self._said: list[tuple[int, list[dict]]] = []

    def add_frame(self, frame: dict) -> None:
        columns = self.columns_at(self.step)
        rows = columns.pop(LANGUAGE_EVENTS)
        self.dataset.add_frame({**frame, **columns})
        if rows:
            self._said.append((self.step, rows))
        self.step += 1

    def save_episode(self, *args, **kwargs) -> None:
        episode = self.dataset.num_episodes  # the index of the episode being saved
        self.dataset.save_episode(*args, **kwargs)
        self.said[episode] = self._said
        self._new_episode()

    def clear_episode_buffer(self, *args, **kwargs) -> None:
        self.dataset.clear_episode_buffer(*args, **kwargs)
        self._new_episode()

    def finalize(self) -> None:
        """lerobot's finalize, then the language columns (once: lerobot's loops may finalize twice)."""
        self.dataset.finalize()
        if not self._finalized and self.dataset.num_episodes:
            write_interjections(self.dataset.root, self.said)
        self._finalized = True

    def __getattr__(self, name):  # fps, writer, meta, num_episodes, ...: the real dataset's
        return getattr(self.dataset, name)
