"""act_ik: the paper's rule-based IK baseline, frozen ACT + a fixed end-effector offset per feedback."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from lerobot_orpa.policies.ee_correction import EndEffectorCorrectionConfig
from lerobot_orpa.policies.frozen_base import PolicyConfigError

FEEDBACK_MODES = ("discrete", "continuous")
JOINT_OFFSETS = ("fixed", "tracking")


@PreTrainedConfig.register_subclass("act_ik")
@dataclass
class ActIkConfig(EndEffectorCorrectionConfig):
    """Frozen ACT; feedback -> end-effector offset -> joint offset (IK at the current action) -> added.

    base_policy_path / base_config: the frozen ACT (see FrozenACTConfig; make_checkpoint writes one).
    offset_size: metres the grip point moves per translation word (too_left -> 0.02 m to the right).
    rotation_size: radians it turns per rotation word (too_cw -> turned counter-clockwise).
    feedback_mode: `discrete` reads the token (fixed offset); `continuous` reads the vector and moves by
        minus it (a zero vector moves nothing).
    joint_offset: `fixed` (the paper's baseline) solves the IK once, at the first action the feedback
        applies to, and adds that joint change to every later action: as the arm moves on, the same joint
        change moves the grip point by a different amount (docs/env.md measures how much).
        `tracking` re-solves it as the arm moves (kinematics.StreamShift), so the grip point keeps moving by
        exactly the offset: the exact inverse of the env's action_offset fault, stronger than the paper's.
    The offset is not cumulative: it is a function of the current feedback, held while the feedback
    is, so a repeated word does not move the gripper further.
    """

    offset_size: float = 0.02
    rotation_size: float = 0.1
    feedback_mode: str = "discrete"
    joint_offset: str = "fixed"

    def __post_init__(self):
        super().__post_init__()
        if self.feedback_mode not in FEEDBACK_MODES:
            raise PolicyConfigError(f"policy.feedback_mode={self.feedback_mode!r}; use one of {list(FEEDBACK_MODES)}")
        if self.joint_offset not in JOINT_OFFSETS:
            raise PolicyConfigError(f"policy.joint_offset={self.joint_offset!r}; use one of {list(JOINT_OFFSETS)}")
        if self.offset_size <= 0 or self.rotation_size <= 0:
            raise PolicyConfigError(
                f"policy.offset_size={self.offset_size}, policy.rotation_size={self.rotation_size}; "
                "give positive metres / radians"
            )
