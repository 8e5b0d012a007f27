"""act_ik: the paper's rule-based IK baseline, frozen ACT + a fixed end-effector offset per feedback."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot.configs import NormalizationMode, PreTrainedConfig

FEEDBACK_MODES = ("discrete", "continuous")


@PreTrainedConfig.register_subclass("act_ik")
@dataclass
class ActIkConfig(PreTrainedConfig):
    """Frozen ACT; feedback -> end-effector offset -> joint offset (IK at the current action) -> added.

    base_policy_path: the ACT checkpoint folder; read once, at construction. Its config is kept in
        `base_config` and its weights in this policy's checkpoint (make_checkpoint writes one).
    offset_size: metres the grip point moves per translation word (too_left -> 0.02 m to the right).
    rotation_size: radians it turns per rotation word (too_cw -> turned counter-clockwise).
    feedback_mode: `discrete` reads the token (fixed offset); `continuous` reads the vector and moves by
        minus it (a zero vector moves nothing).
    The offset is not cumulative: it is a function of the current feedback, held while the feedback
    is, so a repeated word does not move the gripper further.
    """

    base_policy_path: str | None = None
    base_config: dict[str, Any] | None = None
    offset_size: float = 0.02
    rotation_size: float = 0.1
    feedback_mode: str = "discrete"

    def __post_init__(self):
        super().__post_init__()
        if self.feedback_mode not in FEEDBACK_MODES:
            raise ValueError(f"policy.feedback_mode={self.feedback_mode!r}; use one of {list(FEEDBACK_MODES)}")
        if self.offset_size <= 0 or self.rotation_size <= 0:
            raise ValueError(
                f"policy.offset_size={self.offset_size}, policy.rotation_size={self.rotation_size}; "
                "give positive metres / radians"
            )
        if self.base_config is None:
            if self.base_policy_path is None:
                raise ValueError(
                    "policy.base_policy_path is not set; act_ik corrects a pretrained ACT: pass "
                    "--policy.base_policy_path=<ACT checkpoint folder>"
                )
            from lerobot_orpa.policies.frozen_base import read_act_config

            self.base_config = read_act_config(self.base_policy_path)

    @property
    def base_chunk_source(self) -> str:
        """Read by act_orpa's processor factory: act_ik never reads recorded perturbed chunks."""
        return "policy"

    @property
    def normalization_mapping(self) -> dict[str, NormalizationMode]:
        return {k: NormalizationMode(v) for k, v in self.base_config["normalization_mapping"].items()}

    def get_optimizer_preset(self):
        raise NotImplementedError("act_ik has nothing to train; evaluate it with lerobot-eval")

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        """The features are the base's (make_checkpoint copies them)."""

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None
