"""The frozen base ACT: loaded once, offline-safe, never trained, with the statistics it was trained on."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import draccus
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.processor import NormalizerProcessorStep, PolicyProcessorPipeline
from lerobot.utils.constants import ACTION, POLICY_PREPROCESSOR_DEFAULT_NAME


class BasePolicyError(ValueError):
    """The base checkpoint cannot serve as ORPA's frozen ACT; the message names the field and the fix."""


def act_config_from_dict(data: dict[str, Any]) -> ACTConfig:
    """Rebuild an ACTConfig from its config.json content, never asking torchvision for weights."""
    data = {k: v for k, v in data.items() if k != "type"}
    data["pretrained_backbone_weights"] = None
    with draccus.config_type("json"):
        return draccus.decode(ACTConfig, data)


def act_config_to_dict(config: ACTConfig) -> dict[str, Any]:
    with draccus.config_type("json"):
        return {"type": "act", **draccus.encode(config)}


def read_act_config(path: str | Path) -> dict[str, Any]:
    """The base's config.json as a dict, with a clear error when the folder holds no ACT checkpoint."""
    try:
        config = PreTrainedConfig.from_pretrained(path)
    except Exception as e:  # a missing folder, a Hub id offline, or an unregistered type
        raise BasePolicyError(
            f"policy.base_policy_path={path!s} holds no readable lerobot policy ({e}); point it at an ACT "
            "checkpoint folder (e.g. outputs/act/checkpoints/last/pretrained_model) or a Hub id."
        ) from e
    if not isinstance(config, ACTConfig):
        raise BasePolicyError(
            f"policy.base_policy_path={path!s} is a '{config.type}' checkpoint, not an ACT one; ORPA adapts a "
            "pretrained ACT: train one with `lerobot-train --policy.type=act` and point base_policy_path at it."
        )
    return act_config_to_dict(config)


def read_base_stats(path: str | Path) -> dict[str, dict[str, torch.Tensor]]:
    """The normalization statistics saved with the base, the ones its weights expect."""
    try:
        pipeline = PolicyProcessorPipeline.from_pretrained(
            path, config_filename=f"{POLICY_PREPROCESSOR_DEFAULT_NAME}.json"
        )
    except Exception as e:
        raise BasePolicyError(
            f"policy.base_policy_path={path!s} has no readable {POLICY_PREPROCESSOR_DEFAULT_NAME}.json ({e}); "
            "save the base with its processors (lerobot-train does this in every checkpoint)."
        ) from e
    for step in pipeline.steps:
        if isinstance(step, NormalizerProcessorStep):
            return {k: {s: torch.as_tensor(v) for s, v in d.items()} for k, d in step.stats.items()}
    raise BasePolicyError(f"policy.base_policy_path={path!s}: its preprocessor has no normalizer step")


def freeze(policy: ACTPolicy) -> ACTPolicy:
    policy.eval()
    for p in policy.parameters():
        p.requires_grad_(False)
    return policy


def build_act(config_dict: dict[str, Any]) -> ACTPolicy:
    """An ACT with the base's architecture and uninitialised-but-frozen weights (a checkpoint fills them)."""
    return freeze(ACTPolicy(act_config_from_dict(config_dict)))


def load_act(path: str | Path, config_dict: dict[str, Any]) -> ACTPolicy:
    config = act_config_from_dict(config_dict)
    config.device = "cpu"
    return freeze(ACTPolicy.from_pretrained(path, config=config, strict=True))


def action_scale(config: ACTConfig, stats: dict[str, dict[str, torch.Tensor]]) -> torch.Tensor:
    """Joint units per normalized action unit, so residual limits can be stated in radians."""
    mode = config.normalization_mapping.get(FeatureType.ACTION.value, NormalizationMode.IDENTITY)
    if mode is NormalizationMode.MEAN_STD:
        return stats[ACTION]["std"].float()
    if mode is NormalizationMode.MIN_MAX:
        return (stats[ACTION]["max"].float() - stats[ACTION]["min"].float()) / 2
    return torch.ones_like(stats[ACTION]["mean"].float())


@dataclass
class FrozenACT:
    """A loaded base: the ACT policy (eval, no grad), its config as a dict, and its normalization stats."""

    policy: ACTPolicy
    config_dict: dict[str, Any]
    stats: dict[str, dict[str, torch.Tensor]]

    @property
    def config(self) -> ACTConfig:
        return self.policy.config

    @classmethod
    def load(cls, path: str | Path) -> FrozenACT:
        config_dict = read_act_config(path)
        return cls(policy=load_act(path, config_dict), config_dict=config_dict, stats=read_base_stats(path))



@dataclass
class FrozenACTConfig(PreTrainedConfig):
    """What every policy built on a frozen ACT configures the same way (act_orpa, act_ik).

    base_policy_path: the ACT checkpoint (folder or Hub id); read once, at first construction. Its config
        is then kept in `base_config` and its weights in this policy's checkpoint, so a saved checkpoint
        no longer needs the base folder.
    """

    base_policy_path: str | None = None
    base_config: dict[str, Any] | None = None

    def __post_init__(self):
        super().__post_init__()
        if self.base_config is None:
            if self.base_policy_path is None:
                raise ValueError(
                    f"policy.base_policy_path is not set; {self.type} adapts a pretrained ACT: pass "
                    "--policy.base_policy_path=<ACT checkpoint folder or Hub id>"
                )
            self.base_config = read_act_config(self.base_policy_path)

    @property
    def normalization_mapping(self) -> dict[str, NormalizationMode]:
        """The base's mapping: what the base sees is normalized as it was in the base's training."""
        return {k: NormalizationMode(v) for k, v in self.base_config["normalization_mapping"].items()}

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        """The features are the base's; the policy checks a dataset's against them."""

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None
