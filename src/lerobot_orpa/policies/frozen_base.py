"""The frozen base ACT: loaded once, offline-safe, never trained, with the statistics it was trained on."""

from __future__ import annotations

import json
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
from safetensors import SafetensorError, safe_open
from torch import Tensor

from lerobot_orpa.errors import ConfigError


class PolicyConfigError(ConfigError):
    """A policy setting that cannot work (through lerobot-train and lerobot-eval, see ConfigError)."""


class BasePolicyError(PolicyConfigError):
    """The base checkpoint cannot serve as ORPA's frozen ACT; the message names the field and the fix."""


class CheckpointError(ValueError):
    """A checkpoint folder with a missing, truncated or corrupted file; the message names the file and the fix."""


class NonFiniteActionError(ValueError):
    """An action holding NaN or inf, which a policy refuses to return; the message names the cause and the fix."""


def check_checkpoint(path: str | Path, fix: str) -> None:
    """A local checkpoint folder's config.json and model.safetensors present, and every JSON and safetensors file
    in it readable, before anything loads it: a half-copied or corrupted file is then named with its path rather
    than failing deep inside json or safetensors. Hub ids (not a local folder) are left to the Hub download."""
    folder = Path(path)
    if not folder.is_dir():
        return
    missing = [name for name in ("config.json", "model.safetensors") if not (folder / name).is_file()]
    if missing:
        raise CheckpointError(f"{folder} holds no {' or '.join(missing)}, so it is no saved policy; {fix}")
    for file in sorted(folder.glob("*.json")):
        try:
            json.loads(file.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise CheckpointError(f"{file} is not readable JSON ({e}); {fix}") from e
    for file in sorted(folder.glob("*.safetensors")):
        try:
            with safe_open(file, framework="pt"):
                pass
        except (OSError, SafetensorError) as e:
            raise CheckpointError(f"{file} is truncated or not a safetensors file ({e}); {fix}") from e


def check_finite_action(policy, action: Tensor, batch: dict[str, Tensor]) -> Tensor:
    """`action` itself if all finite; else the policy is reset (its next call plans afresh from its own
    observation) and an error names where the NaN or inf came from, so none ever reaches a robot."""
    if torch.isfinite(action).all():
        return action
    policy.reset()
    samples = (~torch.isfinite(action)).reshape(action.shape[0], -1).any(1).nonzero().flatten().tolist()
    bad = sorted(
        k for k, v in batch.items() if isinstance(v, Tensor) and v.is_floating_point() and not torch.isfinite(v).all()
    )
    if bad:
        cause = (f"the observation holds NaN or inf in {bad}; fix what sends it (a robot's or env's reading, or "
                 "normalization stats with NaN or a zero range)")
    else:
        cause = ("its observation is finite, so the checkpoint's weights or normalization stats hold NaN or inf, or "
                 "the observation lies far outside what the base was trained on; re-train or re-save the checkpoint, "
                 "or check the observation's units")
    raise NonFiniteActionError(
        f"{policy.name} computed a non-finite action for sample(s) {samples} and returns none: {cause}"
    )


def act_config_from_dict(data: dict[str, Any]) -> ACTConfig:
    """Rebuild an ACTConfig from its config.json content, never asking torchvision for weights."""
    data = {k: v for k, v in data.items() if k != "type"}
    data["pretrained_backbone_weights"] = None
    with draccus.config_type("json"):
        return draccus.decode(ACTConfig, data)


def act_config_to_dict(config: ACTConfig) -> dict[str, Any]:
    with draccus.config_type("json"):
        return {"type": "act", **draccus.encode(config)}


CHECKPOINT_FIX = ("re-save or re-train the policy, or point --policy.path at a whole checkpoint folder "
                  "(lerobot-train writes checkpoints/<step>/pretrained_model)")
BASE_FIX = ("point --policy.base_policy_path at a whole ACT checkpoint folder (e.g. "
            "outputs/act/checkpoints/last/pretrained_model) or a Hub id, or re-save or re-train the base ACT")


def check_base(path: str | Path) -> None:
    """check_checkpoint for the base, its error naming the flag."""
    try:
        check_checkpoint(path, BASE_FIX)
    except CheckpointError as e:
        raise BasePolicyError(f"policy.base_policy_path={path!s}: {e}") from e


def read_act_config(path: str | Path) -> dict[str, Any]:
    """The base's config.json as a dict, with a clear error when the folder holds no whole ACT checkpoint."""
    try:
        config = PreTrainedConfig.from_pretrained(path)
    except Exception as e:  # a missing folder, a Hub id offline, corrupted JSON, or an unregistered type
        file = Path(path) / "config.json"
        if file.is_file():
            what = f": {file} is no readable lerobot policy config"
        elif Path(path).exists():
            what = " holds no lerobot policy"
        else:
            what = " is neither a folder here nor a Hub id that could be fetched"
        raise BasePolicyError(f"policy.base_policy_path={path!s}{what} ({type(e).__name__}: {e}); {BASE_FIX}") from e
    if not isinstance(config, ACTConfig):
        raise BasePolicyError(
            f"policy.base_policy_path={path!s} is a '{config.type}' checkpoint, not an ACT one; ORPA adapts a "
            "pretrained ACT: train one with `lerobot-train --policy.type=act` and point base_policy_path at it."
        )
    check_base(path)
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
    check_base(path)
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
                raise PolicyConfigError(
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
