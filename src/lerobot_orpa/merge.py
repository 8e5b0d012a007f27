"""lerobot-orpa-merge: the folders the shards of one run wrote -> the folder the unsharded run writes.

Datasets (sim-record, perturb) are joined by lerobot's aggregate_datasets, their per-episode records
renumbered alongside (data/merge.py); benchmark folders by benchmark/merge.py. See docs/sharding.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot_orpa.benchmark.merge import merge_results
from lerobot_orpa.data.merge import merge_shards
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.shard import ShardFolderError


@dataclass
class MergeConfig:
    shards: list[str] = field(default_factory=list)  # the shards' --root / --output_dir, in --shard.index order
    root: str | None = None  # the merged folder
    repo_id: str = ""  # the merged dataset's name (datasets only)
    overwrite: bool = False  # replace an existing --root

    def __post_init__(self):
        if not self.shards:
            raise ConfigError(
                "--shards is empty; give the shards' folders in --shard.index order, e.g. --shards='[a,b]'"
            )
        if not self.root:
            raise ConfigError("--root is required: the folder the merged dataset or benchmark is written to")


def _kind(folder: Path) -> str | None:
    if (folder / "meta" / "info.json").is_file():
        return "dataset"
    if (folder / "results.json").is_file():
        return "benchmark"
    return None


def merge(cfg: MergeConfig) -> Path:
    """Merge the shards' datasets or benchmark folders, whichever they are, into cfg.root; returns it."""
    kinds = [_kind(Path(s)) for s in cfg.shards]
    for i, (shard, kind) in enumerate(zip(cfg.shards, kinds, strict=True)):
        if kind is None:
            raise ShardFolderError(
                f"--shards[{i}]={shard} is neither a LeRobotDataset (meta/info.json) nor a finished benchmark shard "
                "(results.json); give the folders the shards of one run wrote"
            )
        if kind != kinds[0]:
            raise ShardFolderError(
                f"--shards[{i}]={shard} is a {kind} folder, --shards[0] a {kinds[0]} one; merge one run's"
            )
    if kinds[0] == "benchmark":
        if cfg.repo_id:
            raise ConfigError(f"--repo_id={cfg.repo_id} names a dataset; benchmark folders merge without it, drop it")
        return merge_results(cfg.shards, cfg.root, cfg.overwrite)
    if not cfg.repo_id:
        raise ConfigError("--repo_id is required for datasets: the merged dataset's name, e.g. --repo_id=local/demos")
    return merge_shards(cfg.shards, cfg.repo_id, cfg.root, cfg.overwrite)
