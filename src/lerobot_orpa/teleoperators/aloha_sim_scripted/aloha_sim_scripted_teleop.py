"""`aloha_sim_scripted`: lerobot_orpa.sim.scripted_trajectory as a teleoperator, one action per call.

It plays the operator of a sim recording session: lerobot's loops call get_action once per control step,
and it answers with step t of the joint-space demo planned for the current episode's object pose (the
same seeded pose the `aloha_sim` robot resets to), holding the last action once the demo is over.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from lerobot.lerobot_types import RobotAction
from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from lerobot_orpa.robots.aloha_sim.episodes import ACTION_KEYS, episode_object_pose

from .config_aloha_sim_scripted import AlohaSimScriptedTeleopConfig

logger = logging.getLogger(__name__)


class AlohaSimScriptedTeleop(Teleoperator):
    config_class = AlohaSimScriptedTeleopConfig
    name = "aloha_sim_scripted"

    def __init__(self, config: AlohaSimScriptedTeleopConfig):
        super().__init__(config)
        self.config = config
        self._trajectory: np.ndarray | None = None
        self.episode = 0
        self.step_index = 0

    @property
    def action_features(self) -> dict:
        return dict.fromkeys(ACTION_KEYS, float)

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._trajectory is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """A script has nothing to calibrate."""

    def configure(self) -> None:
        """Nothing to configure."""

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        self.reset_episode(0)

    def reset_episode(self, episode: int | None = None) -> None:
        """Plan the demo of episode `episode` (default: the next one) and rewind to its first step."""
        from lerobot_orpa.sim import scripted_trajectory  # MuJoCo loads when a demo is planned, not at registration

        self.episode = self.episode + 1 if episode is None else int(episode)
        pose = episode_object_pose(self.config.task, self.config.seed, self.episode)
        self._trajectory = np.asarray(scripted_trajectory(self.config.task, pose), dtype=np.float64)
        self.step_index = 0

    @check_if_not_connected
    def get_action(self) -> RobotAction:
        action = self._trajectory[min(self.step_index, len(self._trajectory) - 1)]
        self.step_index += 1
        if self.config.episode_steps and self.step_index >= self.config.episode_steps:
            self.reset_episode()
        return {k: float(v) for k, v in zip(ACTION_KEYS, action, strict=True)}

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """No haptics on a script (lerobot's robot->teleop feedback, unrelated to operator feedback)."""

    @check_if_not_connected
    def disconnect(self) -> None:
        self._trajectory = None
