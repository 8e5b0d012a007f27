"""act_orpa: a frozen ACT whose action chunk gets a feedback-conditioned joint-space residual."""

from __future__ import annotations

from dataclasses import replace

import torch
from lerobot.processor import TransitionKey, create_transition
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from torch import Tensor

from lerobot_orpa.core.feedback import PERTURBED_ACTION
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig
from lerobot_orpa.policies.act_orpa.encoder import FeedbackEncoder
from lerobot_orpa.policies.act_orpa.episode_chunks import EpisodeChunks
from lerobot_orpa.policies.act_orpa.frame_cache import FrameCache, checksum
from lerobot_orpa.policies.act_orpa.updater import PolicyUpdater
from lerobot_orpa.policies.frozen_base import (
    BatchError,
    FeedbackBatch,
    FrozenACTPolicy,
    Ledgers,
    PolicyConfigError,
    read_base_stats,
    read_feedback,
)
from lerobot_orpa.policies.frozen_processor import action_normalizer

BACKBONE_FEATURE_DIM = {"resnet18": 512, "resnet34": 512}
# loss_weighting=relative: a sample's perturbation counts as at least this (rad a joint), so the zero targets
# of `good` samples do not get an unbounded weight.
RELATIVE_FLOOR_RAD = 0.01


class ActOrpaPolicy(FrozenACTPolicy):
    """ORPA: a_final = a_base + clamp(sum over requests r of n_r * g(f(r), obs, a_base)), and exactly a_base while
    nothing is asked.

    The requests are what the operator asked for since they last cleared (core.ledger): each new utterance of a
    word adds one, so "too left" said again asks for that correction again on top; `good` holds them; `none`
    drops them. The clamp bounds the total."""

    config_class = ActOrpaConfig
    name = "act_orpa"

    def __init__(
        self,
        config: ActOrpaConfig,
        weights_from_checkpoint: bool = False,
        dataset_meta=None,
        stats_path: str | None = None,
        **kwargs,
    ):
        """dataset_meta (lerobot-train passes the training dataset's): where training cuts its chunks from.
        stats_path: the checkpoint whose preprocessor holds the base's stats, when the base folder may be gone."""
        super().__init__(config, weights_from_checkpoint)
        base_cfg = self.base.config
        features = {**(config.input_features or {}), **(config.output_features or {})}
        if features and ACTION not in features:
            raise PolicyConfigError("the dataset has no 'action' feature; ORPA trains on reference actions")
        action_dim = base_cfg.action_feature.shape[0]
        # Stated in joint units; the residual lives in the base's normalized action space (action_scale converts).
        clamp = torch.tensor(config.residual_clamp, dtype=torch.float32).expand(action_dim).clone()
        self.register_buffer("residual_clamp", clamp)

        self.encoder = FeedbackEncoder(
            mode=config.feedback_mode,
            use_arm=config.use_arm,
            embedding_dim=config.feedback_embedding_dim,
            hidden_dim=config.feedback_hidden_dim,
            output_dim=config.feedback_output_dim,
            vector_scale=config.feedback_vector_scale,
        )
        self.image_keys = list(base_cfg.image_features)
        self.updater = PolicyUpdater(
            feedback_dim=config.feedback_output_dim,
            state_dim=base_cfg.robot_state_feature.shape[0] if base_cfg.robot_state_feature else None,
            env_state_dim=base_cfg.env_state_feature.shape[0] if base_cfg.env_state_feature else None,
            n_cameras=len(self.image_keys),
            image_feature_dim=BACKBONE_FEATURE_DIM.get(base_cfg.vision_backbone, 2048),
            chunk_size=base_cfg.chunk_size,
            steps_per_token=config.chunk_steps_per_token,
            action_dim=action_dim,
            dim=config.updater_dim,
            n_layers=config.updater_layers,
            n_heads=config.n_heads,
            feedforward_dim=config.updater_feedforward_dim,
            dropout=config.dropout,
        )
        self._image_features: list[Tensor] = []
        if self.image_keys:
            self.base.model.backbone.register_forward_hook(self._keep_backbone_features)
        self._chunks = None
        if dataset_meta is not None:  # loaded from a checkpoint, its preprocessor holds the base's stats
            stats = self.base_stats
            if stats is None:
                stats = read_base_stats(stats_path or config.base_policy_path)
            self._chunks = self._episode_chunks(dataset_meta, stats)
        self._cache = None if self._chunks is None else FrameCache(len(self._chunks))
        self.reset()

    def _episode_chunks(self, meta, stats) -> EpisodeChunks:
        """The dataset's actions (and perturbed actions, in `dataset` mode) per frame, normalized as the base's
        action is, for forward to cut its training chunks from."""
        keys = [ACTION]
        if self.config.base_chunk_source == "dataset":
            feature = meta.features.get(PERTURBED_ACTION)
            if feature is None:
                raise PolicyConfigError(
                    f"policy.base_chunk_source=dataset needs '{PERTURBED_ACTION}' in the dataset {meta.root}; make "
                    "the dataset with lerobot-orpa-perturb, or use --policy.base_chunk_source=policy"
                )
            if len(feature["shape"]) != 1:
                raise PolicyConfigError(
                    f"'{PERTURBED_ACTION}' in {meta.root} has shape {tuple(feature['shape'])}: a chunk a frame, as "
                    "lerobot-orpa-perturb wrote them before it wrote one perturbed action a frame; regenerate the "
                    "dataset with lerobot-orpa-perturb (the same flags, without --chunk_size)"
                )
            keys.append(PERTURBED_ACTION)
        chunks = EpisodeChunks(meta, keys, self.base.config.chunk_size)
        normalize = action_normalizer(self.base.config, stats, keys)
        chunks.columns = normalize(create_transition(observation=chunks.columns))[TransitionKey.OBSERVATION]
        return chunks

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path, **kwargs):
        """Training resumed from a checkpoint (dataset_meta given) reads the base's stats from its preprocessor."""
        if kwargs.get("dataset_meta") is not None:
            kwargs.setdefault("stats_path", str(pretrained_name_or_path))
        return super().from_pretrained(pretrained_name_or_path, **kwargs)

    def reset(self):
        super().reset()
        self._chunk: Tensor | None = None  # (B, n_action_steps, A) the base's actions, normalized; (B, 1, A) ensembled
        self._context: dict[str, Tensor | list[Tensor] | None] = {}
        self._final: Tensor | None = None
        self._ledgers = Ledgers()  # what each env's operator asked for since they last cleared
        self._step = 0

    def _keep_backbone_features(self, module, inputs, output) -> None:
        self._image_features.append(output["feature_map"])

    def _context_of(self, batch: dict[str, Tensor], pooled: list[Tensor]) -> dict:
        return {"state": batch.get(OBS_STATE), "env_state": batch.get(OBS_ENV_STATE), "image_features": pooled or None}

    def _base_chunk(self, batch: dict[str, Tensor]) -> tuple[Tensor, list[Tensor]]:
        """The base's normalized chunk, and each camera's backbone features it computed on the way, pooled."""
        self._image_features = []
        chunk = self.base.predict_action_chunk(batch)
        maps, self._image_features = self._image_features, []
        return chunk, [m.mean(dim=(2, 3)) for m in maps]

    def _raw_residual(self, feedback: FeedbackBatch, base_chunk: Tensor, context: dict) -> Tensor:
        """The updater's residual for each sample's feedback, unclamped, in the base's normalized action units."""
        latent = self.encoder(feedback.token, feedback.vector, feedback.arm)
        residual = self.updater(latent, base_chunk, **context)
        return residual / self.action_scale if self.config.residual_units == "joint" else residual

    def _clamped(self, residual: Tensor) -> Tensor:
        limit = self.residual_clamp / self.action_scale
        return residual.clamp(-limit, limit)

    def _residual(self, feedback: FeedbackBatch, base_chunk: Tensor, context: dict) -> Tensor:
        """The clamped residual for one utterance a sample (training), whatever policy.residual_units is."""
        return self._clamped(self._raw_residual(feedback, base_chunk, context))

    def _requested(self, base_chunk: Tensor, context: dict) -> tuple[Tensor, Tensor] | None:
        """(residual, asked): the sum of every request's residual, each as many times as it was said, clamped in
        total, and which samples asked for anything; None if none did. Each request is read on the same chunk
        and observation, so its size comes from what they show now."""
        rows = self._ledgers.requests()
        if not rows:
            return None
        device = base_chunk.device
        index = torch.tensor([i for i, _, _ in rows], device=device)
        feedback = FeedbackBatch(
            token=torch.tensor([r.token for _, r, _ in rows], device=device),
            vector=torch.tensor([r.vector for _, r, _ in rows], dtype=torch.float32, device=device),
            arm=torch.tensor([r.arm for _, r, _ in rows], device=device),
        )
        times = torch.tensor([n for _, _, n in rows], dtype=base_chunk.dtype, device=device)
        rows_context = {
            key: None if value is None else [v[index] for v in value] if isinstance(value, list) else value[index]
            for key, value in context.items()
        }
        each = self._raw_residual(feedback, base_chunk[index], rows_context) * times[:, None, None]
        total = torch.zeros_like(base_chunk).index_add(0, index, each)
        asked = torch.zeros(base_chunk.shape[0], dtype=torch.bool, device=device)
        asked[index] = True
        return self._clamped(total), asked

    def _corrected(self, base_chunk: Tensor, context: dict) -> Tensor:
        """base + the requests' residual where a sample asked for a correction; the base itself, untouched, where
        it did not (or cleared what it asked)."""
        requested = self._requested(base_chunk, context)
        if requested is None:
            return base_chunk
        residual, asked = requested
        return torch.where(asked[:, None, None], base_chunk + residual, base_chunk)

    def _predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        chunk, pooled = self._base_chunk(batch)
        self._ledgers.hear(read_feedback(batch, chunk.shape[0], chunk.device), self._unnamed_arm)
        return self._finite(self._corrected(chunk, self._context_of(batch, pooled)), batch)

    def _select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """ACT's chunk queue; a new utterance mid-chunk re-corrects the rest of the chunk at once, from the
        chunk's own context, without re-running the base."""
        if self.base.config.temporal_ensemble_coeff is not None:
            return self._ensembled_action(batch)
        if self._chunk is None or self._step >= self.config.n_action_steps:
            chunk, pooled = self._base_chunk(batch)
            self._chunk = chunk
            self._context = self._context_of(batch, pooled)
            self._final = None
            self._step = 0
        changed = self._ledgers.hear(read_feedback(batch, self._chunk.shape[0], self._chunk.device), self._unnamed_arm)
        if changed or self._final is None:
            final = self._corrected(self._chunk, self._context)[:, : self.config.n_action_steps]
            self._final = self._finite(final, batch)  # once per chunk or utterance, not once per step
        action = self._final[:, self._step]
        self._step += 1
        return action

    def _ensembled_action(self, batch: dict[str, Tensor]) -> Tensor:
        """A base that ensembles its chunks (ACT's temporal_ensemble_coeff) re-plans every step: its own
        ensembled action, plus the first step of the requests' residual predicted on this step's chunk. The
        residual is not ensembled, so a correction acts in full from the step its utterance arrives."""
        chunk, pooled = self._base_chunk(batch)
        action = self.base.temporal_ensembler.update(chunk)
        self._chunk, self._step = action[:, None], 1
        self._ledgers.hear(read_feedback(batch, chunk.shape[0], chunk.device), self._unnamed_arm)
        requested = self._requested(chunk, self._context_of(batch, pooled))
        if requested is not None:
            residual, asked = requested
            action = torch.where(asked[:, None], action + residual[:, 0], action)
        return self._finite(action, batch)

    def _said_with_noise(self, feedback: FeedbackBatch) -> FeedbackBatch:
        """In train mode only: policy.feedback_size_noise on each given component of the vector (a discrete
        encoder reads no vector, so it draws none)."""
        if not self.training or self.config.feedback_mode == "discrete" or not any(self.config.feedback_size_noise):
            return feedback
        m, rad = self.config.feedback_size_noise
        std = torch.tensor([m, m, m, rad, rad, rad], device=feedback.vector.device)
        noise = torch.randn_like(feedback.vector) * std * (feedback.vector != 0)
        return replace(feedback, vector=feedback.vector + noise)

    def _training_chunks(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor | None]:
        """(target chunk, its is_pad, the recorded perturbed chunk in `dataset` mode), normalized.

        Cut from the dataset's columns at the batch's frame indices (lerobot-train gives frame t only), or
        windows the caller cut already: `action` (B, chunk_size, A) with `action_is_pad`, and
        `observation.perturbed_action` (B, chunk_size, A) in `dataset` mode.
        """
        k = self.base.config.chunk_size
        dataset_mode = self.config.base_chunk_source == "dataset"
        if batch[ACTION].dim() == 3:
            perturbed = batch.get(PERTURBED_ACTION) if dataset_mode else None
            if dataset_mode and (perturbed is None or perturbed.dim() != 3 or perturbed.shape[1] < k):
                raise BatchError(
                    f"policy.base_chunk_source=dataset with a batch of (B, chunk, A) windows needs "
                    f"'{PERTURBED_ACTION}' as (B, {k}, A) windows too (the base's chunk_size), got "
                    f"{None if perturbed is None else tuple(perturbed.shape)}; window it as `action` is, or use "
                    "--policy.base_chunk_source=policy"
                )
            return batch[ACTION][:, :k], batch["action_is_pad"][:, :k], None if perturbed is None else perturbed[:, :k]
        if self._chunks is None or "index" not in batch:
            raise BatchError(
                "act_orpa trains on chunks of the dataset's actions: build it with dataset_meta=<the training "
                "dataset's LeRobotDatasetMetadata> (lerobot-train does) and give batches with their frame `index`, "
                f"or give `action` as (B, {k}, A) windows with `action_is_pad`"
            )
        columns, is_pad = self._chunks.window(batch["index"])
        device = batch[ACTION].device
        perturbed = columns[PERTURBED_ACTION].to(device) if dataset_mode else None
        return columns[ACTION].to(device), is_pad.to(device), perturbed

    @torch.no_grad()
    def _frozen_outputs(self, batch: dict[str, Tensor], chunk: bool) -> tuple[Tensor | None, list[Tensor]]:
        """The base's chunk (when `chunk`) and the pooled camera features, once per frame (frame_cache.py)."""
        if not chunk and not self.image_keys:
            return None, []

        def compute() -> dict[str, Tensor]:
            if chunk:
                base_chunk, pooled = self._base_chunk(batch)
            else:
                base_chunk = None
                backbone = self.base.model.backbone
                pooled = [backbone(batch[key])["feature_map"].mean(dim=(2, 3)) for key in self.image_keys]
            out = {"pooled": torch.stack(pooled, 1)} if pooled else {}
            return {**out, "chunk": base_chunk} if chunk else out

        if self._cache is None or "index" not in batch:
            values = compute()
        else:
            keys = list(self.base.config.input_features) if chunk else self.image_keys
            index, sums = batch["index"].reshape(-1), checksum(batch, keys)
            if self._cache.hits(index, sums).all():
                values = {k: v.to(batch[ACTION].device) for k, v in self._cache.get(index).items()}
            else:
                values = compute()
                self._cache.put(index, sums, values)
        pooled = list(values["pooled"].unbind(1)) if "pooled" in values else []
        return values.get("chunk"), pooled

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """policy.loss (MSE or L1) of base chunk + residual against the reference chunk, in joint units, over
        valid steps of samples with feedback."""
        target, is_pad, perturbed = self._training_chunks(batch)
        dataset_mode = self.config.base_chunk_source == "dataset"
        base_chunk, pooled = self._frozen_outputs(batch, chunk=not dataset_mode)
        if dataset_mode:
            base_chunk = perturbed
        feedback = self._said_with_noise(read_feedback(batch, target.shape[0], target.device))
        residual = self._residual(feedback, base_chunk, self._context_of(batch, pooled))
        valid = ~is_pad & feedback.given[:, None]
        n_valid = valid.sum().clamp_min(1)

        def joint_error(chunk: Tensor) -> Tensor:
            # In joint units (rad; the gripper's normalized units), not the base's normalized ones: a joint
            # the demos barely move (forearm roll, std ~0.02 rad) would otherwise outweigh the waist 100:1.
            err = (chunk - target) * self.action_scale
            return (err.pow(2) if self.config.loss == "mse" else err.abs()).mean(-1) * valid

        base_error = joint_error(base_chunk)
        weight = 1.0
        if self.config.loss_weighting == "relative":
            floor = RELATIVE_FLOOR_RAD ** (2 if self.config.loss == "mse" else 1)
            size = base_error.sum(1, keepdim=True) / valid.sum(1, keepdim=True).clamp_min(1)
            weight = 1 / size.clamp_min(floor)
        loss = (joint_error(base_chunk + residual) * weight).sum() / n_valid
        return loss, {
            "base_loss": (base_error.sum() / n_valid).item(),
            "residual_abs": (residual * self.action_scale).abs().mean().item(),
        }
