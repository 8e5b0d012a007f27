"""act_orpa's processors: the frozen base's (frozen_processor.py), and in `dataset` mode the recorded perturbed
action normalized as the base's action."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from lerobot_orpa.core.feedback import PERTURBED_ACTION
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig
from lerobot_orpa.policies.frozen_processor import make_frozen_act_pre_post_processors


def make_act_orpa_pre_post_processors(
    config: ActOrpaConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Normalize with the base's stats (read from config.base_policy_path); `dataset_stats` (the corrective
    dataset's) are deliberately unused."""
    return make_frozen_act_pre_post_processors(
        config, (PERTURBED_ACTION,) if config.base_chunk_source == "dataset" else ()
    )
