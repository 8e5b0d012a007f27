"""`--env.type=aloha_orpa`: lerobot's EnvConfig for the ORPA sim benchmark env (see docs/env.md)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from functools import partial

import gymnasium as gym
from gymnasium.vector import AutoresetMode
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.envs.utils import freeze_after_episode_end
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from lerobot_orpa.core.feedback import ENV_KEYS, FEEDBACK_VECTOR, VECTOR_DIM
from lerobot_orpa.core.robot import JOINT_DIM
from lerobot_orpa.core.tasks import ENV_STATE_DIM, EPISODE_STEPS, FPS, TRANSFER_CUBE, check_task
from lerobot_orpa.envs.failure import FailureConfig
from lerobot_orpa.envs.operator import OperatorConfig
from lerobot_orpa.errors import ConfigError

GYM_NAMESPACE = "gym_aloha_orpa"
OBS_TYPES = ("state", "pixels_agent_pos")


def check_observation(obs_type: str, condition: str) -> None:
    """What the env observes must be able to carry its failure condition."""
    if obs_type not in OBS_TYPES:
        raise ConfigError(f"env.obs_type={obs_type!r}; use one of {list(OBS_TYPES)}")
    if condition == "perception_offset" and obs_type != "state":
        raise ConfigError(
            "env.failure.condition=perception_offset needs --env.obs_type=state (it displaces the object "
            "in observation.environment_state; the vision tier has no equivalent, see docs/env.md)"
        )


def _make_one(gym_id: str, **kwargs):
    """gym.make by a module-level function: an AsyncVectorEnv worker unpickling it imports this package,
    which registers the gym ids."""
    return gym.make(gym_id, **kwargs)


@EnvConfig.register_subclass("aloha_orpa")
@dataclass
class AlohaOrpaEnv(EnvConfig):
    """gym-aloha + a failure condition + a simulated operator.

    obs_type: `state` (agent_pos + environment_state, renders nothing for the policy) or
        `pixels_agent_pos` (agent_pos + the top camera at observation_height x observation_width).
    observation_height/width also size the videos lerobot-eval renders; render_quality `fast` turns off
    shadows and MSAA, `faithful` keeps gym-aloha's looks.
    reference_cache_dir: a folder keeping the operator's reference plans across processes (one small .npz
    per task, object pose and arm); they are always kept in memory for the process.
    """

    task: str | None = TRANSFER_CUBE
    fps: int = FPS
    episode_length: int = EPISODE_STEPS
    obs_type: str = "state"
    observation_height: int = 480
    observation_width: int = 640
    render_quality: str = "fast"
    render_mode: str = "rgb_array"
    reference_cache_dir: str | None = None
    failure: FailureConfig = field(default_factory=FailureConfig)
    operator: OperatorConfig = field(default_factory=OperatorConfig)
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(JOINT_DIM,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(JOINT_DIM,)),
        }
    )
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "environment_state": OBS_ENV_STATE,
            "pixels/top": f"{OBS_IMAGES}.top",
            **{key: feature for feature, key in ENV_KEYS.items()},
        }
    )

    def __post_init__(self):
        check_task(self.task, "env.task")
        check_observation(self.obs_type, self.failure.condition)
        if self.episode_length <= 0:
            raise ConfigError(f"env.episode_length={self.episode_length}; give a positive number of steps")
        if self.observation_height <= 0 or self.observation_width <= 0:
            raise ConfigError("env.observation_height and env.observation_width must be positive")
        if self.obs_type == "state":
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(ENV_STATE_DIM[self.task],))
        else:
            self.features["pixels/top"] = PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.observation_height, self.observation_width, 3)
            )
        # Declared so --eval.recording keeps them; policies never normalize them (docs/CONVENTIONS.md).
        for feature, key in ENV_KEYS.items():
            shape = (VECTOR_DIM,) if feature == FEEDBACK_VECTOR else (1,)
            self.features[key] = PolicyFeature(type=FeatureType.STATE, shape=shape)

    def create_envs(self, n_envs: int, use_async_envs: bool = False):
        """lerobot's default vector env, with each sub-env frozen once its episode ends.

        lerobot-eval steps a batch until its slowest episode ends; frozen sub-envs replay their last step
        for free, and gymnasium's argument-less autoreset then cannot start (and plan a reference for) a
        random episode nobody evaluates.
        """
        make_one = freeze_after_episode_end(
            partial(_make_one, self.gym_id, disable_env_checker=self.disable_env_checker, **self.gym_kwargs)
        )
        if use_async_envs and n_envs > 1:
            vec = gym.vector.AsyncVectorEnv(
                [make_one] * n_envs, autoreset_mode=AutoresetMode.SAME_STEP, context="forkserver"
            )
        else:
            vec = gym.vector.SyncVectorEnv([make_one] * n_envs, autoreset_mode=AutoresetMode.SAME_STEP)
        return {self.type: {0: vec}}

    @property
    def package_name(self) -> str:
        """Imported by lerobot if the gym id is unknown; importing it registers the ids."""
        return "lerobot_orpa.envs"

    @property
    def gym_id(self) -> str:
        return f"{GYM_NAMESPACE}/{self.task}"

    @property
    def gym_kwargs(self) -> dict:
        return {
            "obs_type": self.obs_type,
            "failure": asdict(self.failure),
            "operator": asdict(self.operator),
            "observation_height": self.observation_height,
            "observation_width": self.observation_width,
            "render_quality": self.render_quality,
            "render_mode": self.render_mode,
            "reference_cache_dir": self.reference_cache_dir,
            "max_episode_steps": self.episode_length,
        }
