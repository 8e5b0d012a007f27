"""lerobot-orpa-merge: the folders the shards of one run wrote -> the folder the unsharded run writes.

    lerobot-orpa-merge --shards='[data/demos_0,data/demos_1]' --repo_id=local/demos --root=data/demos
    lerobot-orpa-merge --shards='[out/bench_0,out/bench_1]' --root=out/bench

Datasets (sim-record, perturb) are joined by lerobot's aggregate_datasets, their per-episode records
renumbered alongside (data/merge.py); benchmark folders by benchmark/merge.py. See docs/sharding.md.
"""

from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import parser


@dataclass
class MergeConfig:
    shards: list[str] = field(default_factory=list)  # the shards' --root / --output_dir, in --shard.index order
    root: str | None = None  # the merged folder
    repo_id: str = ""  # the merged dataset's name (datasets only)
    overwrite: bool = False  # replace an existing --root


def _kind(folder: Path) -> str | None:
    if (folder / "meta" / "info.json").is_file():
        return "dataset"
    if (folder / "results.json").is_file():
        return "benchmark"
    return None


def merge(cfg: MergeConfig) -> Path:
    if not cfg.shards:
        raise ValueError("--shards is empty; give the shards' folders in --shard.index order, e.g. --shards='[a,b]'")
    if not cfg.root:
        raise ValueError("--root is required: the folder the merged dataset or benchmark is written to")
    kinds = [_kind(Path(s)) for s in cfg.shards]
    for i, (shard, kind) in enumerate(zip(cfg.shards, kinds, strict=True)):
        if kind is None:
            raise ValueError(
                f"--shards[{i}]={shard} is neither a LeRobotDataset (meta/info.json) nor a finished benchmark shard "
                "(results.json); give the folders the shards of one run wrote"
            )
        if kind != kinds[0]:
            raise ValueError(f"--shards[{i}]={shard} is a {kind} folder, --shards[0] a {kinds[0]} one; merge one run's")
    if kinds[0] == "benchmark":
        if cfg.repo_id:
            raise ValueError(f"--repo_id={cfg.repo_id} names a dataset; benchmark folders merge without it, drop it")
        from lerobot_orpa.benchmark.merge import merge_results

        return merge_results(cfg.shards, cfg.root, cfg.overwrite)
    if not cfg.repo_id:
        raise ValueError("--repo_id is required for datasets: the merged dataset's name, e.g. --repo_id=local/demos")
    from lerobot_orpa.data.merge import merge_shards

    return merge_shards(cfg.shards, cfg.repo_id, cfg.root, cfg.overwrite)


@parser.wrap()
def _cli(cfg: MergeConfig) -> Path:
    return merge(cfg)


def main() -> None:
    try:
        _cli()
    except (ValueError, FileExistsError, FileNotFoundError, RuntimeError) as e:
        raise SystemExit(f"lerobot-orpa-merge: error: {e}") from e


if __name__ == "__main__":
    main()
