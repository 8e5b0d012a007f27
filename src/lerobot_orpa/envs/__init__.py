"""The aloha_orpa env: registers `--env.type=aloha_orpa` with lerobot and its gymnasium ids.

The ids are registered on import so that AsyncVectorEnv workers, which unpickle the env config and so
import this package, can gym.make them too. The env module itself (mujoco, mink) loads on first make.
"""

from gymnasium.envs.registration import register, registry

from lerobot_orpa.core.tasks import EPISODE_STEPS, TASKS
from lerobot_orpa.envs.configuration_aloha_orpa import GYM_NAMESPACE, AlohaOrpaEnv

for _task in TASKS:
    if f"{GYM_NAMESPACE}/{_task}" not in registry:
        register(
            id=f"{GYM_NAMESPACE}/{_task}",
            entry_point="lerobot_orpa.envs.aloha_orpa:AlohaOrpaGymEnv",
            max_episode_steps=EPISODE_STEPS,
            kwargs={"task": _task},
        )

__all__ = ["AlohaOrpaEnv"]
