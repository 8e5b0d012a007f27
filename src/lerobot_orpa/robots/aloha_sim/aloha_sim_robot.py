"""`aloha_sim`: gym-aloha's bimanual ALOHA (lerobot_orpa.sim.AlohaSim) behind lerobot's Robot interface.

So lerobot-record / lerobot-teleoperate / lerobot-rollout and ours drive the simulator exactly as they
drive a real arm: joint-position motors named `<motor>.pos`, scene cameras as image features, 50 Hz.
One send_action is one 20 ms sim step, so a run is deterministic whatever the loop's real rate.
"""

from __future__ import annotations

import logging

import numpy as np
from lerobot.lerobot_types import RobotAction, RobotObservation
from lerobot.robots.robot import Robot
from lerobot.utils.constants import OBS_ENV_STATE
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from lerobot_orpa.core.tasks import ENV_STATE_DIM
from lerobot_orpa.errors import OrpaError

from .config_aloha_sim import AlohaSimRobotConfig
from .episodes import ACTION_KEYS, episode_object_pose

logger = logging.getLogger(__name__)


class RobotActionError(OrpaError, ValueError):
    """An action the sim robot cannot execute; the message names the joints and the fix."""


class AlohaSimRobot(Robot):
    config_class = AlohaSimRobotConfig
    name = "aloha_sim"

    def __init__(self, config: AlohaSimRobotConfig):
        super().__init__(config)
        self.config = config
        self._sim = None
        self.episode = 0
        self.step_index = 0
        self.observed_environment_state: np.ndarray | None = None

    @property
    def cameras(self) -> dict[str, tuple[int, int, int]]:
        return dict.fromkeys(self.config.cameras, (self.config.camera_height, self.config.camera_width, 3))

    @property
    def observation_features(self) -> dict:
        return {**dict.fromkeys(ACTION_KEYS, float), **self.cameras}

    @property
    def action_features(self) -> dict:
        return dict.fromkeys(ACTION_KEYS, float)

    @property
    def is_connected(self) -> bool:
        return self._sim is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """A simulator has nothing to calibrate."""

    def configure(self) -> None:
        """Nothing to configure: the sim is built in connect()."""

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        from lerobot_orpa.sim import AlohaSim  # MuJoCo loads when a robot connects, not when lerobot registers it

        cfg = self.config
        self._sim = AlohaSim(
            cfg.task,
            cameras=tuple(cfg.cameras),
            height=cfg.camera_height,
            width=cfg.camera_width,
            render_quality=cfg.render_quality,
        )
        self.reset_episode(0)
        logger.info("%s connected (task %s, seed %d, cameras %s)", self, cfg.task, cfg.seed, cfg.cameras)

    @check_if_not_connected
    def reset_episode(self, episode: int | None = None) -> None:
        """Start episode `episode` (default: the next one): object at its seeded pose, arms at rest."""
        self.episode = self.episode + 1 if episode is None else int(episode)
        self.object_pose = episode_object_pose(self.config.task, self.config.seed, self.episode)
        self._sim.reset(self.object_pose)
        self.step_index = 0

    @check_if_not_connected
    def get_observation(self) -> RobotObservation:
        qpos = self._sim.qpos()
        obs = {key: float(v) for key, v in zip(ACTION_KEYS, qpos, strict=True)}
        self.observed_environment_state = np.asarray(self._sim.env_state(), dtype=np.float32)
        obs.update(self._sim.render())
        return obs

    @check_if_not_connected
    def send_action(self, action: RobotAction) -> RobotAction:
        missing = [k for k in ACTION_KEYS if k not in action]
        if missing:
            raise RobotActionError(
                f"aloha_sim action is missing {missing}; send all 14 joint targets {list(ACTION_KEYS)}"
            )
        target = np.array([float(action[k]) for k in ACTION_KEYS])
        if not np.isfinite(target).all():
            raise RobotActionError(f"aloha_sim action has non-finite joint targets: {target.tolist()}")
        self._sim.step(target)
        self.step_index += 1
        if self.config.episode_steps and self.step_index >= self.config.episode_steps:
            logger.info("aloha_sim: episode %d ended after %d steps; next episode", self.episode, self.step_index)
            self.reset_episode()
        return {k: float(v) for k, v in zip(ACTION_KEYS, target, strict=True)}

    @property
    def environment_features(self) -> dict:
        """observation.environment_state: the true object pose(s) at each get_observation, what a
        state-tier policy perceives. Not a lerobot robot feature (those are motors and cameras), so our
        record / rollout scripts add it to datasets and policy inputs themselves."""
        return {OBS_ENV_STATE: {"dtype": "float32", "shape": (ENV_STATE_DIM[self.config.task],), "names": None}}

    @check_if_not_connected
    def reward(self) -> int:
        return int(self._sim.reward())

    @check_if_not_connected
    def is_success(self) -> bool:
        return bool(self._sim.is_success())

    @check_if_not_connected
    def disconnect(self) -> None:
        close = getattr(self._sim, "close", None)
        if callable(close):
            close()
        self._sim = None
