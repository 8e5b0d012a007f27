from .aloha_sim_scripted_teleop import AlohaSimScriptedTeleop
from .config_aloha_sim_scripted import AlohaSimScriptedTeleopConfig

__all__ = ["AlohaSimScriptedTeleop", "AlohaSimScriptedTeleopConfig"]
