"""Feedback Encoder f_psi: feedback (token, vector, arm) -> latent r_t."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from lerobot_orpa.core.feedback import ARMS, VECTOR_DIM, VOCAB


class FeedbackEncoder(nn.Module):
    """Token embedding (+ projected continuous vector, + arm embedding) -> MLP -> latent.

    The parts are summed in the embedding space, so `discrete`, `continuous` and `both` share one MLP.
    """

    def __init__(
        self,
        mode: str,
        use_arm: bool,
        embedding_dim: int,
        hidden_dim: int,
        output_dim: int,
        vector_scale: list[float],
    ):
        super().__init__()
        self.mode = mode
        self.use_arm = use_arm
        self.token_embedding = nn.Embedding(len(VOCAB), embedding_dim) if mode != "continuous" else None
        self.vector_projection = nn.Linear(VECTOR_DIM, embedding_dim) if mode != "discrete" else None
        # `continuous` still needs to tell "good" from a zero-magnitude error, hence a presence embedding.
        self.presence = nn.Parameter(torch.zeros(embedding_dim)) if mode == "continuous" else None
        self.arm_embedding = nn.Embedding(len(ARMS), embedding_dim) if use_arm else None
        self.register_buffer("vector_scale", torch.tensor(vector_scale, dtype=torch.float32), persistent=False)
        self.mlp = nn.Sequential(nn.Linear(embedding_dim, hidden_dim), nn.GELU(), nn.Linear(hidden_dim, output_dim))

    def forward(self, token: Tensor, vector: Tensor, arm: Tensor) -> Tensor:
        """token (B,) long, vector (B, 6) float, arm (B,) long -> (B, output_dim)."""
        parts = []
        if self.token_embedding is not None:
            parts.append(self.token_embedding(token))
        if self.vector_projection is not None:
            parts.append(self.vector_projection(vector / self.vector_scale))
        if self.presence is not None:
            parts.append(self.presence.expand(token.shape[0], -1))
        if self.arm_embedding is not None:
            parts.append(self.arm_embedding(arm))
        return self.mlp(torch.stack(parts).sum(0))
