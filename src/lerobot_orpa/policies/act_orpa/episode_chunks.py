"""The training dataset's per-frame actions in memory, cut into chunks by lerobot's own window rule.

lerobot-train builds a sample's `action` chunk by reading the 50 rows of the window from the dataset, and under
its torch transform that formats every column of every row: 5.6 ms a sample against 0.22 ms for the frame
alone (docs/policy.md). A residual's update costs a few ms a sample, so that window would be most of its
training. act_orpa asks lerobot for frame t only (no action_delta_indices) and cuts the chunks here from the
columns held in memory, by the rule of lerobot's `_get_query_indices`: step j of the window of the frame at
absolute index i in the episode [start, end) is row clamp(i + j, start, end - 1), padded where i + j >= end.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.io_utils import load_nested_dataset
from torch import Tensor

from lerobot_orpa.policies.frozen_base import BatchError


class EpisodeChunks:
    """Columns `keys` of the dataset behind `meta` (a LeRobotDatasetMetadata), one row per absolute frame index."""

    def __init__(self, meta, keys: list[str], chunk_size: int):
        columns = load_nested_dataset(Path(meta.root) / "data").select_columns(["index", *keys]).with_format("numpy")
        index = np.asarray(columns["index"])
        n = int(index.max()) + 1
        self.columns: dict[str, Tensor] = {}
        for key in keys:
            values = np.asarray(columns[key], dtype=np.float32)
            table = torch.zeros(n, *values.shape[1:])
            table[index] = torch.from_numpy(values)
            self.columns[key] = table
        self.start = torch.zeros(n, dtype=torch.long)
        self.end = torch.zeros(n, dtype=torch.long)
        for first, last in zip(meta.episodes["dataset_from_index"], meta.episodes["dataset_to_index"], strict=True):
            self.start[first:last], self.end[first:last] = first, last
        self.steps = torch.arange(chunk_size)

    def __len__(self) -> int:
        return len(self.start)

    def window(self, index: Tensor) -> tuple[dict[str, Tensor], Tensor]:
        """index (B,) absolute frame indices -> ({key: (B, chunk_size, ...)}, is_pad (B, chunk_size))."""
        index = index.reshape(-1).cpu().long()
        if index.numel() and (index.min() < 0 or index.max() >= len(self)):
            raise BatchError(
                f"frame index {index.tolist()} outside the dataset's 0..{len(self) - 1}; give batches of the dataset "
                "act_orpa was built with (its dataset_meta)"
            )
        query = index[:, None] + self.steps
        start, end = self.start[index][:, None], self.end[index][:, None]
        is_pad = (query < start) | (query >= end)
        rows = torch.maximum(torch.minimum(query, end - 1), start)
        return {key: table[rows] for key, table in self.columns.items()}, is_pad
