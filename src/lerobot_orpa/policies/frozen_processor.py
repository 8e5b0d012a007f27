"""The processors of a policy on a frozen ACT (act_orpa, act_ik, act_olaf): lerobot's default steps with the base's
features and statistics, and feedback passed through untouched."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from lerobot.configs.types import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    NormalizerProcessorStep,
    ObservationProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStepRegistry,
    make_default_policy_processor_steps,
)
from lerobot.processor.factory import make_policy_processor_pipelines
from lerobot.utils.constants import ACTION

from lerobot_orpa.core.feedback import FEEDBACK_ARM, FEEDBACK_KEYS, FEEDBACK_TOKEN, FEEDBACK_UTTERANCE
from lerobot_orpa.policies.frozen_base import FrozenACTConfig, act_config_from_dict, read_base_stats


@ProcessorStepRegistry.register(name="orpa_feedback_batch_processor")
@dataclass
class FeedbackBatchStep(ObservationProcessorStep):
    """Adds the batch dimension to unbatched feedback ((B, 1) indices, (B, 6) vectors) and makes token / arm
    integer indices.

    lerobot's own batch step only knows state and image keys, and env observations arrive as float. Values
    that are not numbers (a word, a bool) pass untouched, for the policy to refuse with what to give.
    """

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        observation = dict(observation)
        for key in FEEDBACK_KEYS:
            if key not in observation or isinstance(observation[key], (str, bytes)):
                continue
            try:
                value = torch.as_tensor(observation[key])
            except (TypeError, ValueError, RuntimeError):
                continue
            if value.dtype == torch.bool or value.is_complex():
                continue
            index = key in (FEEDBACK_TOKEN, FEEDBACK_ARM, FEEDBACK_UTTERANCE)
            if value.dim() <= 1:
                # One index per sample: a frame's () or (1,) and a training batch's (B,) (lerobot collates the
                # (1,)-shaped feature so) become (B, 1); a frame's (6,) vector becomes (1, 6).
                value = value.reshape(-1, 1) if index else value.reshape(1, -1)
            if index and value.dtype != torch.long and _integral(value):
                value = value.long()  # non-integral (or huge) indices stay as they are, for the policy to reject
            observation[key] = value
        return observation

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


def _integral(value: torch.Tensor) -> bool:
    return bool(torch.isfinite(value).all() and (value == value.round()).all() and (value.abs() < 2**31).all())


def action_normalizer(base_cfg, stats, keys: list[str]) -> NormalizerProcessorStep:
    """Observation keys holding actions (the perturbed action, the training chunks), normalized exactly as the
    base's action.

    lerobot's normalizer leaves ACTION-typed keys of the observation alone, so the keys are declared as
    state-typed features whose mode and stats are the action's.
    """
    action_mode = base_cfg.normalization_mapping[FeatureType.ACTION.value]
    return NormalizerProcessorStep(
        features={key: PolicyFeature(type=FeatureType.STATE, shape=base_cfg.action_feature.shape) for key in keys},
        norm_map={FeatureType.STATE.value: action_mode},
        stats=dict.fromkeys(keys, stats[ACTION]),
    )


def make_frozen_act_pre_post_processors(
    config: FrozenACTConfig, action_keys: tuple[str, ...] = ()
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Rename -> batch -> feedback batch -> device -> normalize with the BASE's features and stats [-> the
    observation's `action_keys` normalized as the base's action]; unnormalize the action with the base's
    action stats -> cpu. The frozen base must see inputs scaled as in its own training, so the policy's
    dataset's stats are never used; the feedback keys are not normalized (the base has no such feature)."""
    base_cfg = act_config_from_dict(config.base_config)
    base_cfg.device = config.device
    stats = read_base_stats(config.base_policy_path)
    steps = make_default_policy_processor_steps(base_cfg, stats)
    extra = [action_normalizer(base_cfg, stats, list(action_keys))] if action_keys else []
    return make_policy_processor_pipelines(
        input_steps=[
            steps.rename_observations,
            steps.add_batch_dim,
            FeedbackBatchStep(),
            steps.to_device,
            steps.normalize,
            *extra,
        ],
        output_steps=[steps.unnormalize, steps.to_cpu],
    )
