"""ORPA for LeRobot. Importing this registers the plugin's config types with lerobot's registries."""

from lerobot_orpa import policies  # noqa: F401
from lerobot_orpa import robots, teleoperators  # noqa: F401
from lerobot_orpa import envs  # noqa: F401
