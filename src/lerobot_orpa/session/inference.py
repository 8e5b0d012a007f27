"""Operator feedback into a policy at deployment: lerobot's sync inference engine, plus feedback.

lerobot-rollout hands each tick's observation frame (built by build_dataset_frame, which drops the
feedback keys) to an InferenceEngine. FeedbackInference wraps the sync engine: it polls the device for
this control step, adds observation.feedback.token/.vector/.arm/.utterance to the frame (and, on a sim
robot, observation.environment_state if the policy reads it), then lets lerobot run pre-processor,
select_action and post-processor as usual. act_orpa re-corrects its queued chunk at every new utterance
(the same key pressed again is one), so the action returned for the step a key press is first polled at
already reflects it.
"""

from __future__ import annotations

import logging
import time
from collections import deque

import numpy as np
import torch
from lerobot.rollout.inference import InferenceEngine
from lerobot.utils.constants import OBS_ENV_STATE

from lerobot_orpa.core.feedback import NO_FEEDBACK, Feedback
from lerobot_orpa.devices.device import FeedbackDevice
from lerobot_orpa.errors import ConfigError

logger = logging.getLogger(__name__)


class FeedbackInference(InferenceEngine):
    """inner: lerobot's SyncInferenceEngine; robot: the raw Robot (episode and environment state of a sim)."""

    def __init__(self, inner: InferenceEngine, device: FeedbackDevice, robot, policy_inputs: dict):
        self.inner = inner
        self.device = device
        self.robot = robot
        self.step = 0
        self.feedback: Feedback = NO_FEEDBACK
        self.said: list[str] = []  # the sentences that took effect with the last action
        self._action_times: deque[float] = deque(maxlen=256)  # when the last actions left, for latency
        self.latencies: list[dict] = []  # one per utterance: steps and ms until the action reflecting it
        self._episode = getattr(robot, "episode", 0)
        self._needs_env_state = OBS_ENV_STATE in policy_inputs
        if self._needs_env_state and OBS_ENV_STATE not in getattr(robot, "environment_features", {}):
            raise ConfigError(
                f"the policy reads {OBS_ENV_STATE}, which robot '{robot.name}' does not provide; "
                "use a policy trained without it (images / joint state only)"
            )

    def start(self) -> None:
        self.inner.start()

    def stop(self) -> None:
        self.inner.stop()

    def reset(self) -> None:
        """An episode starts: policy queue cleared, nobody has said anything; a sim starts its next episode."""
        self.inner.reset()
        if self.step > 0 and hasattr(self.robot, "reset_episode"):
            self.robot.reset_episode()
        self._begin_episode()

    def _begin_episode(self) -> None:
        self._episode = getattr(self.robot, "episode", 0)
        self.device.start_episode(self._episode)
        self.feedback = NO_FEEDBACK
        self.said = []
        self.step = 0

    def get_action(self, obs_frame: dict | None) -> torch.Tensor | None:
        if obs_frame is None:
            return None
        if getattr(self.robot, "episode", 0) != self._episode:  # the sim started its next episode itself
            self.inner.reset()
            self._begin_episode()
        feedback = self.device.poll(self.step)
        changed = feedback.utterance != self.feedback.utterance  # a new utterance, even of the same word
        self.feedback, self.said = feedback, self.device.said
        frame = {**obs_frame, **feedback.as_frame()}
        if self._needs_env_state:
            frame[OBS_ENV_STATE] = np.asarray(self.robot.observed_environment_state, dtype=np.float32)
        action = self.inner.get_action(frame)
        now = time.perf_counter()
        if changed and not self.device.failed and self.device.changed_at is not None:
            # Actions that left after the utterance arrived but do not reflect it: 0 = the very next one does
            # (more than 1 only for an utterance that waited for one said before it in the same step).
            missed = sum(t > self.device.changed_at for t in self._action_times)
            delay_ms = (now - self.device.changed_at) * 1000
            self.latencies.append(
                {
                    "step": self.step,
                    "token": feedback.token,
                    "utterance": feedback.utterance,
                    "missed_steps": missed,
                    "ms": delay_ms,
                }
            )
            logger.info(
                "operator feedback %s (utterance %d) acted on at step %d: %d actions missed it, %.1f ms after it "
                "arrived",
                feedback.token,
                feedback.utterance,
                self.step,
                missed,
                delay_ms,
            )
        self._action_times.append(now)
        self.step += 1
        return action

    def feedback_at(self, step: int) -> Feedback:
        """The feedback the last action was computed with (the recorded column during a rollout)."""
        return self.feedback
