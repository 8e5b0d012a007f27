"""Robots lerobot's CLIs can drive; importing this registers `aloha_sim` with RobotConfig."""

from .aloha_sim.config_aloha_sim import AlohaSimRobotConfig

__all__ = ["AlohaSimRobotConfig"]
