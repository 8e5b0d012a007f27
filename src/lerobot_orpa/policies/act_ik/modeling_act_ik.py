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
from lerobot.configs.types import FeatureType, NormalizationMode
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION
from torch import Tensor

from lerobot_orpa.feedback import ARMS, DIRECTIONS, NONE, VOCAB
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES, StreamShift
from lerobot_orpa.policies.act_ik.configuration_act_ik import ActIkConfig
from lerobot_orpa.policies.act_ik.processor_act_ik import make_act_ik_pre_post_processors  # noqa: F401  (registers its steps)
from lerobot_orpa.policies.act_orpa.modeling_act_orpa import read_feedback
from lerobot_orpa.policies.frozen_base import (
    CHECKPOINT_FIX,
    FrozenACT,
    build_act,
    check_checkpoint,
    check_finite_action,
)


def action_affine(config, stats) -> tuple[Tensor, Tensor]:
    """(offset, scale) with joint action = offset + scale * normalized action, for the base's mapping."""
    mode = config.normalization_mapping.get(FeatureType.ACTION.value, NormalizationMode.IDENTITY)
    s = {k: torch.as_tensor(v).float() for k, v in stats.get(ACTION, {}).items()}
    if mode is NormalizationMode.MEAN_STD:
        return s["mean"], s["std"]
    if mode is NormalizationMode.MIN_MAX:
        return (s["max"] + s["min"]) / 2, (s["max"] - s["min"]) / 2
    dim = config.action_feature.shape[0]
    return torch.zeros(dim), torch.ones(dim)


class ActIkPolicy(PreTrainedPolicy):
    config_class = ActIkConfig
    name = "act_ik"

    def __init__(self, config: ActIkConfig, weights_from_checkpoint: bool = False, **kwargs):
        super().__init__(config)
        self.config = config
        if weights_from_checkpoint:  # weights and action statistics come with the checkpoint
            self.base = build_act(config.base_config)
            dim = self.base.config.action_feature.shape[0]
            offset, scale = torch.zeros(dim), torch.ones(dim)
        else:
            frozen = FrozenACT.load(config.base_policy_path)
            self.base = frozen.policy
            offset, scale = action_affine(frozen.config, frozen.stats)
        self.register_buffer("action_offset", offset.float())
        self.register_buffer("action_scale", scale.float())
        self.kinematics = AlohaKinematics(*SHIFT_TOLERANCES)  # the env fault's accuracy: 3 mm
        self._resolve_rad = math.inf if config.joint_offset == "fixed" else None
        step = [config.offset_size] * 3 + [config.rotation_size] * 3
        # End-effector correction per token: the opposite of the word's direction; none/good move nothing.
        self._token_offsets = {VOCAB.index(w): -d.astype(np.float64) * step for w, d in DIRECTIONS.items()}
        self.reset()

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path, **kwargs):
        """The base's weights come from this checkpoint, so the base folder may be gone. Its files are checked
        first, so a truncated or corrupted one is named."""
        check_checkpoint(pretrained_name_or_path, CHECKPOINT_FIX)
        kwargs.setdefault("strict", True)
        return super().from_pretrained(pretrained_name_or_path, weights_from_checkpoint=True, **kwargs)

    def get_optim_params(self) -> list:
        return []

    def reset(self):
        self.base.reset()
        self._shifts: dict[tuple[int, str], StreamShift] = {}  # (sample, arm) -> its current offset's shift

    def forward(self, batch):
        raise NotImplementedError("act_ik has nothing to train: make a checkpoint with make_checkpoint")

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

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """The base's chunk, checked finite before the IK sees it, each step corrected, checked again."""
        chunk = check_finite_action(self, self.base.predict_action_chunk(batch), batch)
        corrected = torch.stack([self.correct(chunk[:, t], batch) for t in range(chunk.shape[1])], dim=1)
        return check_finite_action(self, corrected, batch)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        if self.training:  # a full eval() walk every step costs milliseconds
            self.eval()
        action = check_finite_action(self, self.base.select_action(batch), batch)
        return check_finite_action(self, self.correct(action, batch), batch)
