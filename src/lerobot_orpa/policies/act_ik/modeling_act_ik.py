"""act_ik: the rule-based IK baseline of the paper (frozen ACT + a fixed end-effector offset per feedback).

Each step: ACT's next action (its own chunk queue, untouched) -> the feedback's end-effector offset
(opposite of the word's direction times offset_size/rotation_size, or minus the continuous vector) ->
the joint offset that moves the arm's grip point by it, solved by IK at the first action it applies to
-> added (policies/ee_correction.py). `joint_offset=fixed` (the paper's) holds that joint change; `tracking`
re-solves it once the arm has moved, as the env's fault does (both are kinematics.StreamShift's).
The feedback reaches the action of the step it is observed in, so a word changes the next executed
action. Without feedback (token none), or with `good`, the action is ACT's own tensor, bit-identical.
"""

from __future__ import annotations

import math

import numpy as np

from lerobot_orpa.core.feedback import DIRECTIONS, NONE, VOCAB
from lerobot_orpa.policies.act_ik.configuration_act_ik import ActIkConfig
from lerobot_orpa.policies.ee_correction import EndEffectorCorrectionPolicy


class ActIkPolicy(EndEffectorCorrectionPolicy):
    config_class = ActIkConfig
    name = "act_ik"

    def __init__(self, config: ActIkConfig, weights_from_checkpoint: bool = False, **kwargs):
        super().__init__(
            config, weights_from_checkpoint, resolve_rad=math.inf if config.joint_offset == "fixed" else None
        )
        step = [config.offset_size] * 3 + [config.rotation_size] * 3
        # End-effector correction per token: the opposite of the word's direction; none/good move nothing.
        self._token_offsets = {VOCAB.index(w): -d.astype(np.float64) * step for w, d in DIRECTIONS.items()}

    def ee_offset(self, token: int, vector: np.ndarray) -> np.ndarray | None:
        """The 6-d end-effector correction for one sample's feedback, None if it asks for none (token none: no
        feedback, whatever the vector holds)."""
        if self.config.feedback_mode == "continuous":
            return -vector.astype(np.float64) if token != NONE and np.any(vector) else None
        return self._token_offsets.get(token)
