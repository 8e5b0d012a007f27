"""Teleoperators for the sim robot; importing this registers `aloha_sim_scripted` with TeleoperatorConfig."""

from .aloha_sim_scripted.config_aloha_sim_scripted import AlohaSimScriptedTeleopConfig

__all__ = ["AlohaSimScriptedTeleopConfig"]
