"""What act_orpa, act_ik and act_olaf share: a frozen base ACT (loaded once, offline-safe, never trained, with the
statistics it was trained on), the feedback read from a batch, and the policy class they extend."""

from __future__ import annotations

import abc
import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import draccus
import numpy as np
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.processor import NormalizerProcessorStep, PolicyProcessorPipeline
from lerobot.utils.constants import ACTION, OBS_STATE, POLICY_PREPROCESSOR_DEFAULT_NAME
from safetensors import SafetensorError, safe_open
from torch import Tensor, nn

from lerobot_orpa.core.feedback import (
    ARM_ID,
    ARMS,
    FEEDBACK_ARM,
    FEEDBACK_TOKEN,
    FEEDBACK_UTTERANCE,
    FEEDBACK_VECTOR,
    NONE,
    VECTOR_DIM,
    VECTOR_LIMIT,
    VOCAB,
    FeedbackError,
)
from lerobot_orpa.core.ledger import FeedbackLedger, Request
from lerobot_orpa.core.robot import arm_off_command
from lerobot_orpa.errors import ConfigError, OrpaError


class PolicyConfigError(ConfigError):
    """A policy setting that cannot work (through lerobot-train and lerobot-eval, see ConfigError)."""


class BasePolicyError(PolicyConfigError):
    """The base checkpoint cannot serve as ORPA's frozen ACT; the message names the field and the fix."""


class CheckpointError(OrpaError, ValueError):
    """A checkpoint folder with a missing, truncated or corrupted file; the message names the file and the fix."""


class NonFiniteActionError(OrpaError, ValueError):
    """An action holding NaN or inf, which a policy refuses to return; the message names the cause and the fix."""


class BatchError(OrpaError, ValueError):
    """A batch the policy cannot read (a key missing, or of the wrong shape); the message names it and what to give."""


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


def act_config_from_dict(data: dict[str, Any]) -> ACTConfig:
    """Rebuild an ACTConfig from its config.json content, never asking torchvision for weights."""
    data = {k: v for k, v in data.items() if k != "type"}
    data["pretrained_backbone_weights"] = None
    with draccus.config_type("json"):
        return draccus.decode(ACTConfig, data)


def act_config_to_dict(config: ACTConfig) -> dict[str, Any]:
    with draccus.config_type("json"):
        return {"type": "act", **draccus.encode(config)}


CHECKPOINT_FIX = (
    "re-save or re-train the policy, or point --policy.path at a whole checkpoint folder "
    "(lerobot-train writes checkpoints/<step>/pretrained_model)"
)
BASE_FIX = (
    "point --policy.base_policy_path at a whole ACT checkpoint folder (e.g. "
    "outputs/act/checkpoints/last/pretrained_model) or a Hub id, or re-save or re-train the base ACT"
)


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


def action_affine(config: ACTConfig, stats: dict[str, dict[str, Tensor]] | None) -> tuple[Tensor, Tensor]:
    """(offset, scale) with joint action = offset + scale * normalized action, for the base's mapping; scale is
    then the joint units per normalized unit, so limits can be stated in radians. Without stats (a checkpoint
    whose tensors hold them) the identity, for the checkpoint to replace."""
    return _affine(config, stats, ACTION, FeatureType.ACTION, config.action_feature.shape[0])


def state_affine(config: ACTConfig, stats: dict[str, dict[str, Tensor]]) -> tuple[Tensor, Tensor]:
    """(offset, scale) with joints = offset + scale * normalized observation.state, for the base's mapping."""
    return _affine(config, stats, OBS_STATE, FeatureType.STATE, config.robot_state_feature.shape[0])


def _affine(config: ACTConfig, stats, key: str, kind: FeatureType, dim: int) -> tuple[Tensor, Tensor]:
    if stats is None:
        return torch.zeros(dim), torch.ones(dim)
    mode = config.normalization_mapping.get(kind.value, NormalizationMode.IDENTITY)
    s = {k: torch.as_tensor(v).float() for k, v in stats.get(key, {}).items()}
    if mode is NormalizationMode.MEAN_STD:
        return s["mean"], s["std"]
    if mode is NormalizationMode.MIN_MAX:
        return (s["max"] + s["min"]) / 2, (s["max"] - s["min"]) / 2
    return torch.zeros(dim), torch.ones(dim)


@dataclass
class FrozenACTConfig(PreTrainedConfig):
    """What every policy built on a frozen ACT configures the same way (act_orpa, act_ik, act_olaf).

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


@dataclass
class FeedbackBatch:
    token: Tensor  # (B,) long
    vector: Tensor  # (B, 6) float
    arm: Tensor  # (B,) long
    utterance: Tensor | None = None  # (B,) long; None: the batch numbers no utterances

    @property
    def given(self) -> Tensor:
        return self.token != NONE


class Ledgers:
    """One core.ledger.FeedbackLedger per sample of the batch a policy is stepped with, since its last reset."""

    def __init__(self):
        self.ledgers: list[FeedbackLedger] = []

    def hear(self, feedback: FeedbackBatch, unnamed: Callable[[int], int] | None = None) -> bool:
        """This step's feedback, sample by sample; True if any sample's requests changed. A batch of another size
        than the last is a new set of channels (True too: what was derived from the old ones is stale).
        unnamed(i): the arm id sample i's word is asked of when it names none (FeedbackLedger.hear)."""
        n = feedback.token.shape[0]
        fresh = len(self.ledgers) != n
        if fresh:
            self.ledgers = [FeedbackLedger() for _ in range(n)]
        token, arm, vector = (x.cpu().numpy() for x in (feedback.token, feedback.arm, feedback.vector))
        utterance = np.zeros(n, np.int64) if feedback.utterance is None else feedback.utterance.cpu().numpy()
        changed = [
            ledger.hear(token[i], vector[i], arm[i], utterance[i], None if unnamed is None else partial(unnamed, i))
            for i, ledger in enumerate(self.ledgers)
        ]
        return fresh or any(changed)

    def requests(self) -> list[tuple[int, Request, int]]:
        """(sample, request, times said) for every request of every sample."""
        return [(i, r, n) for i, ledger in enumerate(self.ledgers) for r, n in ledger.requests.items()]

    def reset(self) -> None:
        self.ledgers = []


def _numbers(batch: dict[str, Tensor], key: str, device, what: str) -> Tensor:
    """The batch's value for key as a tensor of real numbers; a word, a bool or anything else is refused."""
    value = batch[key]
    if isinstance(value, (str, bytes)) or (isinstance(value, np.ndarray) and value.dtype.kind in "USO"):
        raise FeedbackError(f"{key}={value!r} is text; give {what}")
    try:
        tensor = torch.as_tensor(value, device=device)
    except (TypeError, ValueError, RuntimeError) as e:
        raise FeedbackError(f"{key}={value!r} is not numbers ({e}); give {what}") from e
    if tensor.dtype == torch.bool or tensor.is_complex():
        raise FeedbackError(f"{key}={value!r} is {tensor.dtype}; give {what}")
    return tensor


def _integral(batch: dict[str, Tensor], key: str, size: int, n: int, device, what: str) -> Tensor:
    """(n,) long: one index per sample, given as (n,) or (n, 1) (lerobot's batches), or a scalar for n = 1."""
    if batch.get(key) is None:
        return torch.zeros(n, dtype=torch.long, device=device)
    value = _numbers(batch, key, device, what)
    if tuple(value.shape) not in ((n,), (n, 1)) and not (n == 1 and value.dim() == 0):
        raise FeedbackError(
            f"{key} has shape {tuple(value.shape)} for a batch of {n}; give ({n}, 1): one index per sample, {what}"
        )
    value = value.reshape(n)
    if value.is_floating_point() and (not torch.isfinite(value).all() or (value != value.round()).any()):
        raise FeedbackError(f"{key}={value.tolist()} is not an integer index; give {what}")
    if (value < 0).any() or (value >= size).any():
        raise FeedbackError(f"{key}={value.tolist()} is outside 0..{size - 1}; give {what}")
    return value.long()


def read_feedback(batch: dict[str, Tensor], n: int, device: torch.device) -> FeedbackBatch:
    """The batch's feedback, validated, its vector clipped to feedback.VECTOR_LIMIT (so any finite size leaves the
    encoder and the IK finite); absent keys mean no feedback."""
    token = _integral(
        batch, FEEDBACK_TOKEN, len(VOCAB), n, device, f"an index into {list(VOCAB)} (feedback.TOKEN_ID[word])"
    )
    arm = _integral(batch, FEEDBACK_ARM, len(ARMS), n, device, "0 (both), 1 (left) or 2 (right)")
    utterance = None
    if batch.get(FEEDBACK_UTTERANCE) is not None:
        what = "the utterance's number in the episode, an int >= 0 (feedback.Feedback.utterance)"
        utterance = _integral(batch, FEEDBACK_UTTERANCE, 2**31, n, device, what)
    if batch.get(FEEDBACK_VECTOR) is None:
        vector = torch.zeros(n, VECTOR_DIM, device=device)
        return FeedbackBatch(token=token, vector=vector, arm=arm, utterance=utterance)
    what = f"({n}, {VECTOR_DIM}) numbers: dx, dy, dz [m], droll, dpitch, dyaw [rad]"
    vector = _numbers(batch, FEEDBACK_VECTOR, device, what)
    if tuple(vector.shape) != (n, VECTOR_DIM) and not (n == 1 and tuple(vector.shape) == (VECTOR_DIM,)):
        raise FeedbackError(f"{FEEDBACK_VECTOR} has shape {tuple(vector.shape)}; give {what}")
    if not vector.is_floating_point():
        vector = vector.float()
    vector = vector.reshape(n, VECTOR_DIM)
    if not torch.isfinite(vector).all():
        raise FeedbackError(f"{FEEDBACK_VECTOR} holds NaN or inf; give finite values (zeros if unknown)")
    # Clipped in the given precision: a float64 1e300 is finite there, but inf once cast to float32.
    limit = torch.tensor(VECTOR_LIMIT, dtype=vector.dtype, device=device)
    vector = vector.clamp(-limit, limit).float()
    return FeedbackBatch(token=token, vector=vector, arm=arm, utterance=utterance)


class FrozenACTPolicy(PreTrainedPolicy):
    """A frozen ACT (`self.base`) whose actions a subclass corrects from the operator's feedback.

    The base is read once: from `base_policy_path` when the policy is made, or, when it is loaded, from this
    policy's own checkpoint (its `base.*` tensors and buffers), so the base folder may be gone by then. It has
    no gradients and stays in eval mode whatever mode lerobot's loops set, so ACT's dropout and VAE branch never
    switch on. `action_scale` holds the joint units per normalized action unit. Subclasses implement
    `_select_action` and `_predict_action_chunk`; the public calls wrap them once here.
    """

    config_class = FrozenACTConfig
    name = "frozen_act"

    def __init__(self, config: FrozenACTConfig, weights_from_checkpoint: bool = False, **kwargs):
        super().__init__(config)
        self.config = config
        if weights_from_checkpoint:
            self.base = build_act(config.base_config)
            self.base_stats = None  # the checkpoint's tensors hold what the policy needs of them
        else:
            self.base = load_act(config.base_policy_path, config.base_config)
            self.base_stats = read_base_stats(config.base_policy_path)
        self._check_features()
        self.register_buffer("action_scale", action_affine(self.base.config, self.base_stats)[1])
        # Joint units of the last action sent and of the state, to tell which arm a word naming none is about.
        self._joints = None if self.base_stats is None else self._joint_units(self.base_stats)
        self._state = self._sent = None

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path, **kwargs):
        """The base's weights come from this checkpoint. Its files are checked first, so a truncated or corrupted
        one is named."""
        check_checkpoint(pretrained_name_or_path, CHECKPOINT_FIX)
        kwargs.setdefault("strict", True)
        policy = super().from_pretrained(pretrained_name_or_path, weights_from_checkpoint=True, **kwargs)
        policy._joints = policy._joint_units(read_base_stats(pretrained_name_or_path))  # its preprocessor's stats
        return policy

    def _joint_units(self, stats) -> tuple[np.ndarray, ...] | None:
        """(action offset, action scale, state offset, state scale): joints = offset + scale * normalized; None
        for a base with no joint state or without their stats (its unnamed words then stay with both arms)."""
        if self.base.config.robot_state_feature is None or not {ACTION, OBS_STATE} <= set(stats):
            return None
        return tuple(
            x.double().numpy()
            for x in (*action_affine(self.base.config, stats), *state_affine(self.base.config, stats))
        )

    def _unnamed_arm(self, i: int) -> int:
        """Sample i's word that names no arm is about the arm whose joints sit off the action sent the step before
        (core.robot.arm_off_command): an execution error shows there. 0 (both) when it cannot tell, or before the
        first action."""
        if self._joints is None or self._state is None or self._sent is None or self._sent.shape[0] <= i:
            return 0
        a0, a1, s0, s1 = self._joints
        state = s0 + s1 * self._state[i].double().cpu().numpy()
        sent = a0 + a1 * self._sent[i].double().cpu().numpy()
        arm = arm_off_command(state, sent)
        return 0 if arm is None else ARM_ID[arm]

    def _check_features(self) -> None:
        """The dataset (or env) must be the robot the base was trained on."""
        cfg, base_cfg = self.config, self.base.config
        mine = {**(cfg.input_features or {}), **(cfg.output_features or {})}
        for key, feature in {**base_cfg.input_features, **base_cfg.output_features}.items():
            if key in mine and tuple(mine[key].shape) != tuple(feature.shape):
                raise PolicyConfigError(
                    f"feature '{key}' has shape {tuple(mine[key].shape)} here but {tuple(feature.shape)} in the "
                    f"base ACT ({cfg.base_policy_path}); use a dataset of the robot and cameras the base was "
                    "trained on, or a base trained on this dataset"
                )

    def train(self, mode: bool = True):
        super().train(mode)
        self.base.eval()
        return self

    def trainable_named_parameters(self) -> Iterator[tuple[str, nn.Parameter]]:
        return ((n, p) for n, p in self.named_parameters() if not n.startswith("base."))

    def get_optim_params(self) -> list[nn.Parameter]:
        return [p for _, p in self.trainable_named_parameters()]

    def reset(self):
        self.base.reset()
        self._state = self._sent = None

    def _ensure_eval(self) -> None:
        """lerobot's loops may leave the policy in train mode; a full eval() walk per step costs ms."""
        if self.training:
            self.eval()

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        self._ensure_eval()
        self._state = batch.get(OBS_STATE)
        self._sent = self._select_action(batch)
        return self._sent

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        self._ensure_eval()
        return self._predict_action_chunk(batch)

    @abc.abstractmethod
    def _select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """The next action (B, A), normalized, checked finite."""

    @abc.abstractmethod
    def _predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """The chunk (B, k, A), normalized, checked finite."""

    def _finite(self, action: Tensor, batch: dict[str, Tensor]) -> Tensor:
        """`action` itself if all finite; else the policy is reset (its next call plans afresh from its own
        observation) and an error names where the NaN or inf came from, so none ever reaches a robot."""
        if torch.isfinite(action).all():
            return action
        self.reset()
        samples = (~torch.isfinite(action)).reshape(action.shape[0], -1).any(1).nonzero().flatten().tolist()
        bad = sorted(
            k
            for k, v in batch.items()
            if isinstance(v, Tensor) and v.is_floating_point() and not torch.isfinite(v).all()
        )
        if bad:
            cause = (
                f"the observation holds NaN or inf in {bad}; fix what sends it (a robot's or env's reading, or "
                "normalization stats with NaN or a zero range)"
            )
        else:
            cause = (
                "its observation is finite, so the checkpoint's weights or normalization stats hold NaN or inf, "
                "or the observation lies far outside what the base was trained on; re-train or re-save the "
                "checkpoint, or check the observation's units"
            )
        raise NonFiniteActionError(
            f"{self.name} computed a non-finite action for sample(s) {samples} and returns none: {cause}"
        )
