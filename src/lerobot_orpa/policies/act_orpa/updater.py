"""Policy Updater g_omega: (feedback latent, observation, base chunk) -> a residual for every chunk step."""

from __future__ import annotations

import torch
from torch import Tensor, nn


class PolicyUpdater(nn.Module):
    """A small transformer encoder over one token per context item and one per `steps_per_token` base-chunk steps.

    Context tokens: the feedback latent, the robot state, the environment state (if the base reads it)
    and one pooled backbone feature per camera (the frozen base's ResNet features, not a second ResNet).
    The output at each chunk token is its steps' residuals. The head starts at zero, so an untrained updater
    leaves the base's actions unchanged.
    """

    def __init__(
        self,
        feedback_dim: int,
        state_dim: int | None,
        env_state_dim: int | None,
        n_cameras: int,
        image_feature_dim: int,
        chunk_size: int,
        steps_per_token: int,
        action_dim: int,
        dim: int,
        n_layers: int,
        n_heads: int,
        feedforward_dim: int,
        dropout: float,
    ):
        super().__init__()
        self.feedback_in = nn.Linear(feedback_dim, dim)
        self.state_in = nn.Linear(state_dim, dim) if state_dim else None
        self.env_state_in = nn.Linear(env_state_dim, dim) if env_state_dim else None
        self.image_in = nn.Linear(image_feature_dim, dim) if n_cameras else None
        self.steps_per_token = steps_per_token
        self.action_in = nn.Linear(action_dim * steps_per_token, dim)
        n_context = 1 + bool(state_dim) + bool(env_state_dim) + n_cameras
        self.position = nn.Parameter(torch.randn(n_context + chunk_size // steps_per_token, dim) * 0.02)
        layer = nn.TransformerEncoderLayer(
            dim, n_heads, feedforward_dim, dropout, activation="gelu", batch_first=True, norm_first=True
        )
        self.transformer = nn.TransformerEncoder(layer, n_layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(dim)
        self.head = nn.Linear(dim, action_dim * steps_per_token)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    def forward(
        self,
        feedback: Tensor,
        base_chunk: Tensor,
        state: Tensor | None = None,
        env_state: Tensor | None = None,
        image_features: list[Tensor] | None = None,
    ) -> Tensor:
        """feedback (B, F), base_chunk (B, k, A), state (B, S), env_state (B, E), image_features [(B, C)]
        -> residual (B, k, A), in the units of act_orpa's residual_units."""
        tokens = [self.feedback_in(feedback)]
        if self.state_in is not None:
            tokens.append(self.state_in(state))
        if self.env_state_in is not None:
            tokens.append(self.env_state_in(env_state))
        if self.image_in is not None:
            tokens.extend(self.image_in(f) for f in image_features)
        context = torch.stack(tokens, dim=1)
        b, k, a = base_chunk.shape
        steps = base_chunk.reshape(b, k // self.steps_per_token, self.steps_per_token * a)
        sequence = torch.cat([context, self.action_in(steps)], dim=1)
        sequence = sequence + self.position[: sequence.shape[1]]
        out = self.norm(self.transformer(sequence))
        return self.head(out[:, context.shape[1] :]).reshape(b, k, a)
