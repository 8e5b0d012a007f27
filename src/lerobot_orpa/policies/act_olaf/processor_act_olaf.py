"""act_olaf's processors: the frozen base's (frozen_processor.py), feedback passed through untouched."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from lerobot_orpa.policies.act_olaf.configuration_act_olaf import ActOlafConfig
from lerobot_orpa.policies.frozen_processor import make_frozen_act_pre_post_processors


def make_act_olaf_pre_post_processors(
    config: ActOlafConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Normalize with the base's stats (read from config.base_policy_path); `dataset_stats` are unused."""
    return make_frozen_act_pre_post_processors(config)
