"""One dataset from the datasets that the shards of a run wrote (sim-record or perturb with --shard.*).

lerobot's aggregate_datasets joins lerobot's own files; it knows nothing of the per-episode records written
beside them (meta/orpa_episodes.jsonl), so they are joined here, renumbered as aggregate_datasets renumbers the
episodes: a shard's episode e becomes e + the episodes of the shards before it. sim-record's run record
(meta/orpa_sim_record.json) is joined too, after checking that the shards are the slices of one run, in order.
"""

from __future__ import annotations

import json
from pathlib import Path

from lerobot.datasets.aggregate import aggregate_datasets, validate_all_metadata
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

from lerobot_orpa.data.source import EPISODE_RECORD, RUN_RECORD, read_records
from lerobot_orpa.data.staging import check_apart, staged_root
from lerobot_orpa.shard import ShardFolderError

# sim-record settings that say how or where a shard ran, not what it recorded.
LOCAL_FIELDS = ("root", "shard", "num_workers", "overwrite", "push_to_hub")


def check_output(root: Path, shards: list[Path]) -> None:
    """The merged folder must be none of the shards, nor hold one, nor lie inside one: --overwrite=true would
    otherwise replace what the merge reads."""
    check_apart(root, "--root", {f"--shards[{i}]": shard for i, shard in enumerate(shards)})


def config_diff(first: dict, other: dict, local: tuple[str, ...]) -> list[str]:
    """The settings two shards' configs differ in, besides the local ones."""
    keys = sorted((set(first) | set(other)) - set(local))
    return [f"{k}: {first.get(k)!r} != {other.get(k)!r}" for k in keys if first.get(k) != other.get(k)]


def check_order(index: int, count: int, position: int, n_shards: int, name: str) -> None:
    """Shard `index` of `count` given as --shards[position] of n_shards: all of one run's shards, in order."""
    if count == 1 and n_shards > 1:
        raise ShardFolderError(
            f"--shards[{position}]={name} is a whole run (--shard.count=1), not a shard; give the folders of one "
            "run's --shard.index=0..N-1 with --shard.count=N"
        )
    if count != n_shards:
        raise ShardFolderError(f"--shards has {n_shards} folders for a run of --shard.count={count}; give all {count}")
    if index != position:
        raise ShardFolderError(
            f"--shards[{position}]={name} is shard {index}; give the folders in --shard.index order (0..{count - 1})"
        )


def _metadata(repo_id: str, shards: list[Path]) -> list[LeRobotDatasetMetadata]:
    metas = []
    for i, shard in enumerate(shards):
        if not (shard / "meta" / "info.json").is_file():
            raise ShardFolderError(
                f"--shards[{i}]={shard} is not a LeRobotDataset folder (no meta/info.json); give the --root of each "
                "shard's run"
            )
        metas.append(LeRobotDatasetMetadata(repo_id, root=shard))
        try:
            validate_all_metadata([metas[0], metas[-1]])
        except ValueError as e:
            raise ShardFolderError(
                f"--shards[{i}]={shard} does not fit --shards[0]={shards[0]} (fps, robot type or features differ: "
                f"{str(e)[:300]}); merge the shards of one run"
            ) from e
    return metas


def _records(shards: list[Path], metas: list[LeRobotDatasetMetadata]) -> list[dict] | None:
    """Every shard's records with the merged dataset's episode indices; None when no shard has any."""
    have = [(shard / EPISODE_RECORD).is_file() for shard in shards]
    if not any(have):
        return None
    merged, offset = [], 0
    for i, (shard, meta) in enumerate(zip(shards, metas, strict=True)):
        records = read_records(shard) if have[i] else {}
        if sorted(records) != list(range(meta.total_episodes)):
            raise ShardFolderError(
                f"--shards[{i}]={shard} has {len(records)} {EPISODE_RECORD} records for its {meta.total_episodes} "
                "episodes (0..n-1 each once); the shards of a run write one per episode: is it one of them?"
            )
        merged += [{**records[e], "episode_index": e + offset} for e in range(meta.total_episodes)]
        offset += meta.total_episodes
    return merged


def _run_record(shards: list[Path], root: Path) -> dict | None:
    """sim-record's run records joined: the config of the whole run, its kept and failed seeds in order."""
    have = [(shard / RUN_RECORD).is_file() for shard in shards]
    if not any(have):
        return None
    runs = []
    for i, shard in enumerate(shards):
        if not have[i]:
            raise ShardFolderError(
                f"--shards[{i}]={shard} has no {RUN_RECORD}, --shards[0] has: they are not shards of one run"
            )
        runs.append(json.loads((shard / RUN_RECORD).read_text()))
        shard_cfg = runs[-1]["config"].get("shard", {"index": 0, "count": 1})
        check_order(shard_cfg["index"], shard_cfg["count"], i, len(shards), str(shard))
        diff = config_diff(runs[0]["config"], runs[-1]["config"], LOCAL_FIELDS)
        if diff:
            raise ShardFolderError(
                f"--shards[{i}]={shard} recorded another run than --shards[0] ({'; '.join(diff)}); merge the shards "
                "of one lerobot-orpa-sim-record command"
            )
    config = {**runs[0]["config"], "root": str(root), "shard": {"index": 0, "count": 1}}
    return {
        "config": config,
        "episodes": [0, config["num_episodes"]],
        "seeds_kept": [s for run in runs for s in run["seeds_kept"]],
        "seeds_failed": [s for run in runs for s in run["seeds_failed"]],
    }


def merge_shards(shards: list[str | Path], repo_id: str, root: str | Path, overwrite: bool = False) -> Path:
    """Join the shards' datasets (given in --shard.index order) into one at root with aggregate_datasets.

    root is written all or nothing (data/staging.py): refused if it exists unless overwrite, and never one of
    the shards."""
    shards, root = [Path(s) for s in shards], Path(root)
    check_output(root, shards)
    metas = _metadata(repo_id, shards)
    records = _records(shards, metas)
    run = _run_record(shards, root)
    with staged_root(root, overwrite) as (staging, _):
        aggregate_datasets([repo_id] * len(shards), repo_id, roots=shards, aggr_root=staging)
        if records is not None:
            (staging / EPISODE_RECORD).write_text("".join(json.dumps(r) + "\n" for r in records))
        if run is not None:
            (staging / RUN_RECORD).write_text(json.dumps(run, indent=2))
    total = sum(m.total_episodes for m in metas)
    print(f"merged {len(shards)} shards ({total} episodes, {sum(m.total_frames for m in metas)} frames) into {root}")
    return root
