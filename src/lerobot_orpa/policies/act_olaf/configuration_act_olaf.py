"""act_olaf: Table II's ACT + OLAF baseline, frozen ACT + OLAF's fixed candidate end-effector step per word."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from lerobot_orpa.policies.ee_correction import EndEffectorCorrectionConfig
from lerobot_orpa.policies.frozen_base import PolicyConfigError

# OLAF's candidate actions are +-0.2 of robosuite's OSC_POSE unit delta action along x, y, z or yaw; that unit is
# 0.05 m / 0.5 rad (robosuite's controllers/config/osc_pose.json, output_max), so a candidate moves 1 cm or turns
# 0.1 rad. docs/policy.md ("act_olaf") says where OLAF defines them.
TRANSLATION_STEP = 0.01  # 0.2 x 0.05 m
YAW_STEP = 0.1  # 0.2 x 0.5 rad


@PreTrainedConfig.register_subclass("act_olaf")
@dataclass
class ActOlafConfig(EndEffectorCorrectionConfig):
    """Frozen ACT; word -> OLAF's candidate end-effector step -> joints by IK at every action -> added.

    base_policy_path / base_config: the frozen ACT (see FrozenACTConfig; make_checkpoint writes one).
    translation_step: metres the grip point moves for a translation word (too_right -> translation_step to the
        left), OLAF's 1 cm candidate by default; OLAF's keyword ablation scales its step by --llm_hardcode_scale.
    yaw_step: radians it turns for too_cw / too_ccw (too_cw -> turned counter-clockwise), OLAF's 0.1 rad yaw.
    The feedback vector is not read (OLAF's candidates have fixed sizes), and tilted_up / tilted_down move
    nothing: OLAF has no pitch candidate. The step is an offset on the base's end-effector target at every
    action while the word holds, not accumulated over steps, re-solved as the arm moves (kinematics.StreamShift).
    """

    translation_step: float = TRANSLATION_STEP
    yaw_step: float = YAW_STEP

    def __post_init__(self):
        super().__post_init__()
        if self.translation_step <= 0 or self.yaw_step <= 0:
            raise PolicyConfigError(
                f"policy.translation_step={self.translation_step}, policy.yaw_step={self.yaw_step}; "
                "give positive metres / radians"
            )
