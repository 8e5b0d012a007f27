"""act_ik's processors are act_orpa's: the base's normalization, feedback passed through untouched."""

from __future__ import annotations

from lerobot_orpa.policies.act_orpa.processor_act_orpa import make_act_orpa_pre_post_processors


def make_act_ik_pre_post_processors(config, dataset_stats=None):
    """Normalize with the base's stats (read from config.base_policy_path); dataset_stats are unused."""
    return make_act_orpa_pre_post_processors(config, dataset_stats)
