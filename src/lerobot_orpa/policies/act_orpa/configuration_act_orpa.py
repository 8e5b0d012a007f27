"""act_orpa: the one place ORPA's defaults live (the paper's Table I unless noted)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import PreTrainedConfig
from lerobot.optim import AdamConfig

from lerobot_orpa.policies.frozen_base import FrozenACTConfig, PolicyConfigError

FEEDBACK_MODES = ("discrete", "continuous", "both")
BASE_CHUNK_SOURCES = ("policy", "dataset")
LOSSES = ("mse", "l1")
LOSS_WEIGHTINGS = ("none", "relative")
RESIDUAL_UNITS = ("normalized", "joint")


@PreTrainedConfig.register_subclass("act_orpa")
@dataclass
class ActOrpaConfig(FrozenACTConfig):
    """Frozen ACT + Feedback Encoder + Policy Updater.

    base_policy_path / base_config: the frozen ACT (see FrozenACTConfig).
    feedback_mode: what the encoder reads: the `discrete` token, the `continuous` vector, or `both`.
    use_arm: whether the encoder reads which arm the feedback is for.
    residual_clamp: largest residual per joint, in the action's own units (radians; the gripper's
        normalized units): one value for all 14 joints or one per joint.
    residual_units: what the updater's output is in: `normalized`, the base's normalized action units, or
        `joint`, radians (the grippers' normalized units). A joint the demos barely move (std 0.012 rad) needs
        an output of 260 in normalized units to turn 3 rad, which a turn's correction may take.
    base_chunk_source: where training gets the "bad" chunk the updater corrects: `policy` runs the frozen
        base on the batch (the paper's Algorithm 2), once per frame of the dataset (frame_cache.py); `dataset`
        reads the recorded perturbed actions (`observation.perturbed_action`, one a frame, cut into chunks as
        `action` is) and needs no base forward.
    chunk_steps_per_token: base-chunk steps the updater reads and corrects as one token (must divide the
        base's chunk_size). One token a step makes the updater cost as much to train as the base itself
        (83 ms against 22 ms an update of 32 samples at 5 steps, docs/policy.md); a residual is smooth over
        0.1 s, and the token's head still gives each step its own value.
    feedback_vector_scale: metres / radians per unit of the encoder's input, so a 2 cm error is O(1).
    feedback_size_noise: (m, rad) standard deviation of Gaussian noise added in training to each given
        component of the vector (translation, rotation), so that the updater learns what a size said with
        that error means rather than trusting it exactly. On insertion the simulated operator's size is
        0.58 cm off the fault on average, more than a word's middle size (docs/design.md, "Continuous ORPA
        on insertion learns sizes said with an error").
    loss: `mse`, the paper's, or `l1`, ACT's own: with turns in the data (targets of 1-3 rad against a
        translation's 0.1) a squared loss lets the turns outweigh the translations by their square.
    loss_weighting: `none`, or `relative`: each sample's loss divided by its zero residual's, so every sample
        counts as the share of its perturbation left, a 2 cm shift as much as a 0.3 rad turn.
    n_heads: the paper's 6 heads cannot divide hidden 128; 8 can.
    n_action_steps: chunk steps executed before the base plans again; unset: the base's own. A base that
        ensembles its chunks (ACT's temporal_ensemble_coeff) plans every step, so it takes 1 only.
    """

    feedback_mode: str = "discrete"
    use_arm: bool = True
    residual_clamp: list[float] = field(default_factory=lambda: [0.3])
    residual_units: str = "normalized"
    base_chunk_source: str = "policy"
    loss: str = "mse"
    loss_weighting: str = "none"

    feedback_embedding_dim: int = 32
    feedback_hidden_dim: int = 128
    feedback_output_dim: int = 64
    feedback_vector_scale: list[float] = field(default_factory=lambda: [0.05, 0.05, 0.05, 0.5, 0.5, 0.5])
    feedback_size_noise: list[float] = field(default_factory=lambda: [0.0, 0.0])

    chunk_steps_per_token: int = 5
    updater_dim: int = 128
    updater_layers: int = 2
    n_heads: int = 8
    updater_feedforward_dim: int = 512
    dropout: float = 0.1

    n_action_steps: int | None = None

    optimizer_lr: float = 1e-5
    optimizer_weight_decay: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        if self.feedback_mode not in FEEDBACK_MODES:
            raise PolicyConfigError(f"policy.feedback_mode={self.feedback_mode!r}; use one of {list(FEEDBACK_MODES)}")
        if self.base_chunk_source not in BASE_CHUNK_SOURCES:
            raise PolicyConfigError(
                f"policy.base_chunk_source={self.base_chunk_source!r}; use one of {list(BASE_CHUNK_SOURCES)}"
            )
        if self.loss not in LOSSES:
            raise PolicyConfigError(f"policy.loss={self.loss!r}; use one of {list(LOSSES)}")
        if self.residual_units not in RESIDUAL_UNITS:
            raise PolicyConfigError(f"policy.residual_units={self.residual_units!r}; use one of {list(RESIDUAL_UNITS)}")
        if self.loss_weighting not in LOSS_WEIGHTINGS:
            raise PolicyConfigError(
                f"policy.loss_weighting={self.loss_weighting!r}; use one of {list(LOSS_WEIGHTINGS)}"
            )
        if self.updater_dim % self.n_heads:
            raise PolicyConfigError(
                f"policy.n_heads={self.n_heads} does not divide policy.updater_dim={self.updater_dim}; "
                "pick a divisor (e.g. 8 for 128)"
            )
        if self.chunk_steps_per_token < 1 or self.base_chunk_size % self.chunk_steps_per_token:
            raise PolicyConfigError(
                f"policy.chunk_steps_per_token={self.chunk_steps_per_token} does not divide the base's chunk_size "
                f"{self.base_chunk_size}; pick a divisor (e.g. 5 for 50 or 100, 1 for one token a step)"
            )
        if len(self.residual_clamp) not in (1, 14) or min(self.residual_clamp) <= 0:
            raise PolicyConfigError(
                f"policy.residual_clamp={self.residual_clamp}; give one positive limit or one per action joint"
            )
        if len(self.feedback_vector_scale) != 6 or min(self.feedback_vector_scale) <= 0:
            raise PolicyConfigError("policy.feedback_vector_scale needs 6 positive values (m, m, m, rad, rad, rad)")
        if len(self.feedback_size_noise) != 2 or min(self.feedback_size_noise) < 0:
            raise PolicyConfigError(
                f"policy.feedback_size_noise={self.feedback_size_noise}; give 2 values >= 0: metres, radians"
            )
        if self.n_action_steps is None:
            self.n_action_steps = int(self.base_config["n_action_steps"])
        ensemble = self.base_config.get("temporal_ensemble_coeff")
        if ensemble is not None and self.n_action_steps != 1:
            raise PolicyConfigError(
                f"policy.n_action_steps={self.n_action_steps}, but the base ACT ensembles its chunks "
                f"(temporal_ensemble_coeff={ensemble}) and so acts one step at a time; "
                "leave policy.n_action_steps unset (or 1)"
            )
        if not 0 < self.n_action_steps <= self.base_chunk_size:
            raise PolicyConfigError(
                f"policy.n_action_steps={self.n_action_steps} must be in 1..{self.base_chunk_size} "
                "(the base's chunk_size)"
            )

    @property
    def base_chunk_size(self) -> int:
        return int(self.base_config["chunk_size"])

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay)

    @property
    def action_delta_indices(self) -> None:
        """lerobot loads frame t only; act_orpa cuts the chunks itself (episode_chunks.py), by lerobot's rule."""
        return None
