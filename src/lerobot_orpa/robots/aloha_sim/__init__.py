from .aloha_sim_robot import AlohaSimRobot
from .config_aloha_sim import AlohaSimRobotConfig
from .episodes import ACTION_KEYS, MOTORS, episode_object_pose

__all__ = ["ACTION_KEYS", "MOTORS", "AlohaSimRobot", "AlohaSimRobotConfig", "episode_object_pose"]
