"""What the frozen base computes from a training frame, kept from the first time the frame is seen.

The base is frozen and in eval mode, so its chunk (and its cameras' pooled features) for a frame are the same
every epoch; a residual's training then runs the base once per frame, not once per epoch. Each entry keeps
a checksum of the observation it came from: a frame seen with another observation (image augmentation, say)
is computed afresh, never served stale.
"""

from __future__ import annotations

import torch
from torch import Tensor


def checksum(batch: dict[str, Tensor], keys: list[str]) -> Tensor:
    """(B,) float64: each sample's sum over the observation keys the base reads."""
    sums = [batch[key].reshape(batch[key].shape[0], -1).double().sum(1) for key in keys if key in batch]
    return torch.stack(sums).sum(0).cpu()


class FrameCache:
    """Values (B, ...) per absolute frame index in 0..n_frames-1, held on the CPU."""

    def __init__(self, n_frames: int):
        self.n_frames = n_frames
        self.sums = torch.full((n_frames,), float("nan"), dtype=torch.float64)
        self.values: dict[str, Tensor] = {}

    def hits(self, index: Tensor, sums: Tensor) -> Tensor:
        """(B,) bool: which frames are held, computed from this very observation."""
        return self.sums[index.cpu().long()] == sums

    def get(self, index: Tensor) -> dict[str, Tensor]:
        index = index.cpu().long()
        return {key: table[index] for key, table in self.values.items()}

    def put(self, index: Tensor, sums: Tensor, values: dict[str, Tensor]) -> None:
        index = index.cpu().long()
        for key, value in values.items():
            if key not in self.values:
                self.values[key] = torch.zeros(self.n_frames, *value.shape[1:], dtype=value.dtype)
            self.values[key][index] = value.detach().cpu()
        self.sums[index] = sums
