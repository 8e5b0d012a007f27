"""act_ik: the rule-based IK baseline of the paper (frozen ACT + a fixed end-effector offset per feedback).

Each step: ACT's next action (its own chunk queue, untouched) -> the feedback's end-effector offset
(opposite of the word's direction times offset_size/rotation_size, or minus the continuous vector) ->
the joint offset that moves the arm's grip point by it, solved by IK at the first action it applies to
-> added. `joint_offset=fixed` (the paper's) holds that joint change; `tracking` re-solves it once the arm
has moved, as the env's fault does (both are kinematics.StreamShift's).
The feedback reaches the action of the step it is observed in, so a word changes the next executed
action. Without feedback (token none), or with `good`, the action is ACT's own tensor, bit-identical.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from lerobot_orpa.core.feedback import ARMS, DIRECTIONS, NONE, VOCAB
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES, StreamShift
from lerobot_orpa.policies.act_ik.configuration_act_ik import NOTHING_TO_TRAIN, ActIkConfig
from lerobot_orpa.policies.frozen_base import FrozenACTPolicy, PolicyConfigError, action_affine, read_feedback


class ActIkPolicy(FrozenACTPolicy):
    config_class = ActIkConfig
    name = "act_ik"

    def __init__(self, config: ActIkConfig, weights_from_checkpoint: bool = False, **kwargs):
        super().__init__(config, weights_from_checkpoint)
        self.register_buffer("action_offset", action_affine(self.base.config, self.base_stats)[0])
        self.kinematics = AlohaKinematics(*SHIFT_TOLERANCES)  # the env fault's accuracy: 3 mm
        self._resolve_rad = math.inf if config.joint_offset == "fixed" else None
        step = [config.offset_size] * 3 + [config.rotation_size] * 3
        # End-effector correction per token: the opposite of the word's direction; none/good move nothing.
        self._token_offsets = {VOCAB.index(w): -d.astype(np.float64) * step for w, d in DIRECTIONS.items()}
        self.reset()

    def reset(self):
        super().reset()
        self._shifts: dict[tuple[int, str], StreamShift] = {}  # (sample, arm) -> its current offset's shift

    def forward(self, batch):
        raise PolicyConfigError(NOTHING_TO_TRAIN)

    def ee_offset(self, token: int, vector: np.ndarray) -> np.ndarray | None:
        """The 6-d end-effector correction for one sample's feedback, None if it asks for none (token none: no
        feedback, whatever the vector holds)."""
        if self.config.feedback_mode == "continuous":
            return -vector.astype(np.float64) if token != NONE and np.any(vector) else None
        return self._token_offsets.get(token)

    def _joint_delta(self, i: int, q: np.ndarray, arm: str, offset: np.ndarray) -> np.ndarray:
        """The joint change moving that arm's grip point by offset at q; a new offset starts a new stream."""
        shift = self._shifts.get((i, arm))
        if shift is None or not np.array_equal(shift.offset, offset):
            shift = self._shifts[i, arm] = StreamShift(self.kinematics, arm, offset, self._resolve_rad)
        return shift.delta(q)

    def correct(self, actions: Tensor, batch: dict[str, Tensor]) -> Tensor:
        """(B, A) normalized actions + the batch's feedback -> corrected; the same tensor if none applies."""
        feedback = read_feedback(batch, actions.shape[0], actions.device)
        tokens, vectors, arms = (x.cpu().numpy() for x in (feedback.token, feedback.vector, feedback.arm))
        offsets = [self.ee_offset(int(tokens[i]), vectors[i]) for i in range(actions.shape[0])]
        if all(o is None for o in offsets):
            return actions
        joints = (self.action_offset + self.action_scale * actions).double().cpu().numpy()
        delta = np.zeros_like(joints)
        for i, offset in enumerate(offsets):
            if offset is None:
                continue
            for arm in ("left", "right") if arms[i] == 0 else (ARMS[arms[i]],):
                delta[i] += self._joint_delta(i, joints[i], arm, offset)
        step = torch.as_tensor(delta, dtype=actions.dtype, device=actions.device) / self.action_scale
        return actions + step

    def _predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """The base's chunk, checked finite before the IK sees it, each step corrected, checked again."""
        chunk = self._finite(self.base.predict_action_chunk(batch), batch)
        corrected = torch.stack([self.correct(chunk[:, t], batch) for t in range(chunk.shape[1])], dim=1)
        return self._finite(corrected, batch)

    def _select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """ACT's own chunk queue, each action corrected, checked finite before and after the IK."""
        action = self._finite(self.base.select_action(batch), batch)
        return self._finite(self.correct(action, batch), batch)
