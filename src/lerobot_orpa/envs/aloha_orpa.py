"""The aloha_orpa gymnasium env: gym-aloha's joint task (lerobot_orpa.sim) + a failure condition + an operator.

Observations: `agent_pos` (14), `environment_state` (object pose(s), state tier only), `pixels/top`
(vision tier only) and the operator's latched feedback as `feedback.token` / `feedback.vector` /
`feedback.arm` / `feedback.utterance` (its number in the episode, 0 before the first), which lerobot's
preprocess_observation turns into observation.feedback.*. info["utterances"] holds the (step, word) of each
utterance so far, info["n_feedback"] their count. With `--env.operator.mode=language` that feedback is
lerobot_orpa.language's reading of the operator's phrase, and info holds the phrase (`feedback_text`) and the
reading (`feedback_parse`).
Success is gym-aloha's reward == 4 (the episode terminates there, as in gym-aloha); note that check is
loose on cube transfer: one left finger touching a cube that is off the table counts, even while the
right gripper still holds it (info["cube_held_by_left"] gives the strict check on that task).
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
from dm_control.rl.control import PhysicsError
from gymnasium import spaces

from lerobot_orpa.core.feedback import (
    ARMS,
    ENV_KEYS,
    FEEDBACK_ARM,
    FEEDBACK_TOKEN,
    FEEDBACK_UTTERANCE,
    FEEDBACK_VECTOR,
    TOKEN_ID,
    VECTOR_DIM,
    VOCAB,
)
from lerobot_orpa.core.robot import JOINT_DIM
from lerobot_orpa.core.tasks import ENV_STATE_DIM, FPS, TRANSFER_CUBE
from lerobot_orpa.envs.configuration_aloha_orpa import check_observation
from lerobot_orpa.envs.failure import ActionOffset, FailureConfig, draw_episode
from lerobot_orpa.envs.operator import OperatorConfig, SimulatedOperator, grasp_step
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES
from lerobot_orpa.sim import AlohaSim, scripted_trajectory

# Reference grip poses per (task, true object pose, arm), shared by every env of the process: a benchmark
# evaluates many methods and conditions on the same seeds, and each plan costs ~1-2 s.
_REFERENCES: dict[tuple, tuple[np.ndarray, int]] = {}
_MAX_REFERENCES = 4096


def _as_config(cls, value):
    return value if isinstance(value, cls) else cls(**(value or {}))


class AlohaOrpaGymEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": FPS}

    def __init__(
        self,
        task: str = TRANSFER_CUBE,
        obs_type: str = "state",
        failure: FailureConfig | dict | None = None,
        operator: OperatorConfig | dict | None = None,
        observation_height: int = 480,
        observation_width: int = 640,
        render_quality: str = "fast",
        render_mode: str | None = "rgb_array",
        reference_cache_dir: str | None = None,
    ):
        super().__init__()
        self.task, self.obs_type, self.render_mode = task, obs_type, render_mode
        self.failure = _as_config(FailureConfig, failure)
        check_observation(obs_type, self.failure.condition)
        self.operator = SimulatedOperator(_as_config(OperatorConfig, operator))
        # Only the top camera, and only if observed or rendered into videos.
        cameras = ("top",) if (obs_type != "state" or render_mode == "rgb_array") else ()
        self._sim = AlohaSim(task, cameras, observation_height, observation_width, render_quality)
        self._shadow: AlohaSim | None = None  # replays the reference for the operator
        self._kinematics = None
        self._cache_dir = Path(reference_cache_dir) if reference_cache_dir else None

        obs = {
            "agent_pos": spaces.Box(-1000.0, 1000.0, (JOINT_DIM,), np.float64),
            ENV_KEYS[FEEDBACK_TOKEN]: spaces.Box(0, len(VOCAB) - 1, (1,), np.int64),
            ENV_KEYS[FEEDBACK_VECTOR]: spaces.Box(-np.inf, np.inf, (VECTOR_DIM,), np.float32),
            ENV_KEYS[FEEDBACK_ARM]: spaces.Box(0, len(ARMS) - 1, (1,), np.int64),
            # Unbounded in principle; int32's bound keeps the space sampleable (an int64-wide range is not).
            ENV_KEYS[FEEDBACK_UTTERANCE]: spaces.Box(0, np.iinfo(np.int32).max, (1,), np.int64),
        }
        if obs_type == "state":
            obs["environment_state"] = spaces.Box(-1000.0, 1000.0, (ENV_STATE_DIM[task],), np.float64)
        else:
            shape = (observation_height, observation_width, 3)
            obs["pixels"] = spaces.Dict({"top": spaces.Box(0, 255, shape, np.uint8)})
        self.observation_space = spaces.Dict(obs)
        self.action_space = spaces.Box(-1.0, 1.0, (JOINT_DIM,), np.float32)  # gym-aloha's (joint targets exceed it)
        self.episode = None
        self._frame = None
        self._obs = None  # the last observation, returned again if the physics blows up
        self._execute: ActionOffset | None = None

    @property
    def task_description(self) -> str:
        return (
            "Transfer the cube to the left gripper."
            if self.task == TRANSFER_CUBE
            else "Insert the peg into the socket."
        )

    def _reference(self, episode) -> tuple[np.ndarray, int]:
        """The arm's grip pose per step of the scripted demo for the true object pose, up to its grasp.

        Planned once per (task, pose, arm) per process, and once per reference_cache_dir if one is given.
        """
        key = (self.task, episode.object_pose.tobytes(), episode.fault.arm)
        if key in _REFERENCES:
            return _REFERENCES[key]
        path = None
        if self._cache_dir is not None:
            path = self._cache_dir / f"{hashlib.sha1(repr(key).encode()).hexdigest()}.npz"
        if path is not None and path.exists():
            with np.load(path) as f:
                value = (f["poses"], int(f["grasp"]))
        else:
            value = self._plan_reference(episode)
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(suffix=".npz", dir=path.parent)
                with os.fdopen(fd, "wb") as f:
                    np.savez(f, poses=value[0], grasp=value[1])
                os.replace(tmp, path)  # atomic: a concurrent reader never sees half a file
        if len(_REFERENCES) >= _MAX_REFERENCES:
            _REFERENCES.pop(next(iter(_REFERENCES)))
        _REFERENCES[key] = value
        return value

    def _plan_reference(self, episode) -> tuple[np.ndarray, int]:
        actions = scripted_trajectory(self.task, episode.object_pose)
        arm = episode.fault.arm
        grasp = grasp_step(actions, arm)
        if self._shadow is None:
            self._shadow = AlohaSim(self.task)
        self._shadow.reset(episode.object_pose)
        poses = [np.concatenate(self._shadow.gripper_pose(arm))]
        for a in actions[: grasp + 1]:
            self._shadow.step(a)
            poses.append(np.concatenate(self._shadow.gripper_pose(arm)))
        return np.asarray(poses), grasp

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(2**31 - 1))
        self.episode = ep = draw_episode(self.failure, self.task, episode_seed)
        self._sim.reset(ep.object_pose)
        self._t = 0
        self._execute = None
        if ep.condition == "action_offset":
            if self._kinematics is None:
                self._kinematics = AlohaKinematics(*SHIFT_TOLERANCES)
            self._execute = ActionOffset(self._kinematics, ep.fault.arm, ep.offset)
        reference, grasp = self._reference(ep) if ep.condition != "none" else (None, 0)
        self.operator.reset(ep.fault.arm, reference, grasp, np.random.default_rng([self.failure.seed, episode_seed, 1]))
        self._seed = episode_seed
        return self._observation(), self._info()

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(JOINT_DIM)
        executed = self._execute(action) if self._execute is not None else action
        try:
            self._sim.step(executed)
        except PhysicsError as err:
            # One lost episode, not a lost benchmark: it ends as a failure on its last valid observation.
            logging.warning("aloha_orpa seed %d step %d: %s; the episode ends as a failure", self._seed, self._t, err)
            return self._obs, 0.0, True, False, self._info(physics_error=True)
        self._t += 1
        self.operator.observe(self._t, *self._sim.gripper_pose(self.episode.fault.arm))
        reward = self._sim.reward()
        success = reward == 4
        return self._observation(), float(reward), success, False, self._info(success)

    def _observation(self) -> dict:
        frame = self.operator.feedback.as_frame()
        obs = {"agent_pos": self._sim.qpos(), **{ENV_KEYS[k]: v for k, v in frame.items()}}
        if self.obs_type == "state":
            state = self._sim.env_state()
            if self.episode.condition == "perception_offset":
                state = self.episode.fault.displace(state, self.task)
            obs["environment_state"] = state
            self._frame = None
        else:
            self._frame = self._sim.render()["top"]
            obs["pixels"] = {"top": self._frame}
        self._obs = obs
        return obs

    def _info(self, success: bool = False, physics_error: bool = False) -> dict:
        info = {
            "is_success": bool(success),
            "physics_error": physics_error,
            "feedback_token": TOKEN_ID[self.operator.feedback.token],
            "n_feedback": self.operator.n_feedback,
            "utterances": tuple(self.operator.utterances),
            "failure_direction": self.episode.fault.word,
            "failure_magnitude": self.episode.fault.size,
            "failure_arm": self.episode.fault.arm,
        }
        if self.operator.config.mode == "language":
            phrase = self.operator.phrase
            info["feedback_text"] = phrase.text if phrase is not None else ""
            info["feedback_parse"] = self.operator.feedback.as_json() if phrase is not None else {}
        if self.task == TRANSFER_CUBE:
            # Holding it needs both left fingers on a cube off the table, which gym-aloha scores 4: the
            # contact scan (as costly as a physics step) only runs then.
            info["cube_held_by_left"] = bool(success and self._sim.cube_held_by_left())
        return info

    def render(self) -> np.ndarray | None:
        """The top camera with the feedback given so far written on it (videos of lerobot-eval)."""
        if self.render_mode is None:
            return None
        frame = self._frame if self._frame is not None else self._sim.render()["top"]
        frame = np.ascontiguousarray(frame).copy()
        fb = self.operator.feedback
        lines = [
            "feedback: none" if fb.token == "none" else f"feedback {fb.utterance}: {fb.token} ({ARMS[fb.arm]} arm)"
        ]
        if self.operator.phrase is not None:
            lines.insert(0, f'said: "{self.operator.phrase.text}"')
        scale = max(frame.shape[0] / 480, 0.3)
        for i, text in enumerate(lines):
            cv2.putText(
                frame,
                text,
                (8, int(24 * scale) * (i + 1) + 4),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.7 * scale,
                (255, 255, 0),
                max(1, int(2 * scale)),
                cv2.LINE_AA,
            )
        return frame
