"""Config of `aloha_sim_scripted`: a teleoperator that replays the scripted demo of the sim's episode."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig

from lerobot_orpa.robots.aloha_sim.config_aloha_sim import SIM_TASKS


@TeleoperatorConfig.register_subclass("aloha_sim_scripted")
@dataclass(kw_only=True)
class AlohaSimScriptedTeleopConfig(TeleoperatorConfig):
    """task, seed, episode_steps: must equal the `aloha_sim` robot's (the defaults do), so that episode i
    of the teleop replays the demo planned for episode i's object pose. lerobot-orpa-record copies them
    from the robot; with stock lerobot-record pass the same values to both."""

    task: str = "AlohaTransferCube-v0"
    seed: int = 0
    episode_steps: int = 400

    def __post_init__(self):
        if self.task not in SIM_TASKS:
            raise ValueError(f"teleop.task={self.task!r}; use one of {list(SIM_TASKS)}")
        if self.episode_steps < 0:
            raise ValueError("teleop.episode_steps must be >= 0 (0 = never start the next episode on its own)")
