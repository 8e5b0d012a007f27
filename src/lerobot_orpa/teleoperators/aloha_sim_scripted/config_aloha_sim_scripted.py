"""Config of `aloha_sim_scripted`: a teleoperator that replays the scripted demo of the sim's episode."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig

from lerobot_orpa.core.tasks import EPISODE_STEPS, TRANSFER_CUBE, check_task
from lerobot_orpa.errors import ConfigError


@TeleoperatorConfig.register_subclass("aloha_sim_scripted")
@dataclass(kw_only=True)
class AlohaSimScriptedTeleopConfig(TeleoperatorConfig):
    """task, seed, episode_steps: must equal the `aloha_sim` robot's (the defaults do), so that episode i
    of the teleop replays the demo planned for episode i's object pose. lerobot-orpa-record copies them
    from the robot; with stock lerobot-record pass the same values to both."""

    task: str = TRANSFER_CUBE
    seed: int = 0
    episode_steps: int = EPISODE_STEPS

    def __post_init__(self):
        check_task(self.task, "teleop.task")
        if self.episode_steps < 0:
            raise ConfigError("teleop.episode_steps must be >= 0 (0 = never start the next episode on its own)")
