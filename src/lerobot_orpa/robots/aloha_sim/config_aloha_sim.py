"""Config of the `aloha_sim` robot: gym-aloha's bimanual ALOHA as a lerobot Robot, no hardware needed."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.robots.config import RobotConfig

from lerobot_orpa.core.tasks import EPISODE_STEPS, FPS, TRANSFER_CUBE, check_task
from lerobot_orpa.errors import ConfigError

# The cameras of gym-aloha's scene MJCF (scene.xml, vx300s_left/right.xml).
SIM_CAMERAS = ("top", "angle", "front_close", "left_pillar", "right_pillar", "left_wrist", "right_wrist")
RENDER_QUALITIES = ("fast", "faithful")


@RobotConfig.register_subclass("aloha_sim")
@dataclass(kw_only=True)
class AlohaSimRobotConfig(RobotConfig):
    """task: which gym-aloha task (object: cube, or peg + socket).
    seed: episode i starts with the object pose sampled from seed + i, so the same seed gives the same
        episodes (the `aloha_sim_scripted` teleoperator derives its demo from the same rule).
    cameras: which scene cameras become image features (`[]` for a state-only robot); only those are
        rendered, all at camera_height x camera_width.
    episode_steps: after this many control steps the sim starts the next episode on its own (the only
        reset lerobot-record / lerobot-teleoperate can trigger, see docs/human_in_the_loop.md); 0 = never.
    """

    task: str = TRANSFER_CUBE
    seed: int = 0
    fps: int = FPS
    cameras: list[str] = field(default_factory=lambda: ["top"])
    camera_height: int = 480
    camera_width: int = 640
    render_quality: str = "fast"
    episode_steps: int = EPISODE_STEPS

    def __post_init__(self):
        # RobotConfig.__post_init__ expects real camera configs; ours are scene camera names.
        check_task(self.task, "robot.task")
        unknown = [c for c in self.cameras if c not in SIM_CAMERAS]
        if unknown:
            raise ConfigError(f"robot.cameras has unknown cameras {unknown}; use names from {list(SIM_CAMERAS)}")
        if len(set(self.cameras)) != len(self.cameras):
            raise ConfigError(f"robot.cameras={self.cameras} repeats a camera; list each once")
        if self.camera_height <= 0 or self.camera_width <= 0:
            raise ConfigError("robot.camera_height and robot.camera_width must be positive pixel counts")
        if self.render_quality not in RENDER_QUALITIES:
            raise ConfigError(f"robot.render_quality={self.render_quality!r}; use one of {list(RENDER_QUALITIES)}")
        if self.fps != FPS:
            raise ConfigError(f"robot.fps must be {FPS}: gym-aloha's control step is 20 ms")
        if self.episode_steps < 0:
            raise ConfigError("robot.episode_steps must be >= 0 (0 = never reset on its own)")
