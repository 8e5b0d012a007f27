"""One benchmark folder from the folders that the shards of a run wrote (lerobot-orpa-benchmark --shard.*).

Each shard evaluated its slice of every cell's episodes; here each cell gets its episodes back in seed order,
its row recounted from them, and its seconds summed over the shards (machine time, not wall time). The
folder is then what the unsharded run writes: results.json, results.md, episodes.json, cells.jsonl (keyed by
the unsharded cell's fingerprint), run.json, table.txt, the plot and the videos.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

from lerobot_orpa.benchmark.report import format_table, plot_success_vs_magnitude, results_page
from lerobot_orpa.benchmark.run import (
    _append_cell,
    _write_json,
    _write_text,
    cell_counts,
    command_line,
    now,
    size_ranges,
)
from lerobot_orpa.data.merge import check_order, check_output, config_diff
from lerobot_orpa.data.staging import staged_root
from lerobot_orpa.shard import ShardFolderError

# Settings that say where or how fast a shard ran, not what it measured.
LOCAL_FIELDS = ("output_dir", "shard", "num_threads")
FILES = ("results.json", "run.json", "episodes.json")
VIDEO = re.compile(r"eval_episode_(\d+)\.mp4")


def _read(folder: Path, position: int) -> dict:
    out = {}
    for name in FILES:
        if not (folder / name).is_file():
            raise ShardFolderError(
                f"--shards[{position}]={folder} has no {name}; give the --output_dir of each finished "
                "lerobot-orpa-benchmark shard"
            )
        out[name] = json.loads((folder / name).read_text())
    if "shard" not in out["results.json"]:
        raise ShardFolderError(
            f"--shards[{position}]={folder} is a whole run (its results.json has no 'shard'), not a shard; give "
            "the folders of one run's --shard.index=0..N-1 with --shard.count=N"
        )
    return out


def _check(folders: list[Path], shards: list[dict]) -> None:
    first = shards[0]
    for i, (folder, shard) in enumerate(zip(folders, shards, strict=True)):
        part = shard["results.json"]["shard"]
        check_order(part["index"], part["count"], i, len(folders), str(folder))
        diff = config_diff(first["run.json"]["config"], shard["run.json"]["config"], LOCAL_FIELDS)
        if diff:
            raise ShardFolderError(
                f"--shards[{i}]={folder} ran another benchmark than --shards[0] ({'; '.join(diff)}); merge the "
                "shards of one lerobot-orpa-benchmark command"
            )
        if part["cells"] != first["results.json"]["shard"]["cells"]:
            raise ShardFolderError(
                f"--shards[{i}]={folder} evaluated other cells than --shards[0]: a checkpoint's files differ "
                "between them (retrained or copied in between); rerun that shard on the same checkpoints"
            )
        n = part["episodes"][1] - part["episodes"][0]
        if len(shard["episodes.json"]) != n * len(part["cells"]):
            raise ShardFolderError(
                f"--shards[{i}]={folder}: episodes.json does not hold {n} episodes per cell; rerun it"
            )


def _cells(shards: list[dict]) -> list[dict]:
    """Per cell (in the table's order): the row recounted, the episodes in seed order, the timing summed."""
    config = shards[0]["run.json"]["config"]
    ranges = size_ranges(config)
    cells = []
    for k, cell_id in enumerate(shards[0]["results.json"]["shard"]["cells"]):
        episodes = []
        for shard in shards:
            start, stop = shard["results.json"]["shard"]["episodes"]
            episodes += shard["episodes.json"][k * (stop - start) : (k + 1) * (stop - start)]
        row = shards[0]["results.json"]["rows"][k]
        row = {**row, **cell_counts(episodes, ranges, config["magnitude_bins"])}
        seconds = sum(shard["run.json"]["timing"][k]["seconds"] for shard in shards)
        timing = {
            **shards[0]["run.json"]["timing"][k],
            "seconds": seconds,
            "seconds_per_episode": seconds / len(episodes),
        }
        cells.append({"fingerprint": cell_id, "row": row, "episodes": episodes, "timing": timing})
    return cells


def _copy_videos(folder: Path, first_episode: int, out: Path) -> None:
    """lerobot-eval numbers a shard's videos from 0; in the merged folder they are the cell's episodes."""
    for video in sorted((folder / "videos").rglob("*.mp4")):
        match = VIDEO.fullmatch(video.name)
        name = f"eval_episode_{int(match[1]) + first_episode}.mp4" if match else video.name
        target = out / video.parent.relative_to(folder) / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(video, target)


def merge_results(folders: list[str | Path], out: str | Path, overwrite: bool = False) -> Path:
    """Join the shards' folders (in --shard.index order) into out, as the unsharded run would have written it.

    out is written all or nothing (data/staging.py): refused if it exists unless overwrite, never a shard."""
    folders, out = [Path(f) for f in folders], Path(out)
    check_output(out, folders)
    shards = [_read(folder, i) for i, folder in enumerate(folders)]
    _check(folders, shards)
    cells = _cells(shards)
    config = {**shards[0]["run.json"]["config"], "output_dir": str(out), "shard": {"index": 0, "count": 1}}
    skipped = shards[0]["run.json"]["skipped"]
    rows = [c["row"] for c in cells]
    episodes = [e for c in cells for e in c["episodes"]]
    timing = [c["timing"] for c in cells]
    table = format_table(rows, [(s["task"], s["method"], s["reason"]) for s in skipped])
    with staged_root(out, overwrite) as (staging, _):
        staging.mkdir()
        for cell in cells:
            _append_cell(staging / "cells.jsonl", cell)
        binned = plot_success_vs_magnitude(
            episodes, size_ranges(config), config["magnitude_bins"], staging / "success_vs_magnitude.png"
        )
        (staging / "table.txt").write_text(table + "\n")
        _write_json(staging / "episodes.json", episodes)
        _write_json(
            staging / "run.json",
            {
                "config": config,
                "skipped": skipped,
                "timing": timing,
                "total_seconds": sum(t["seconds"] for t in timing),
                "by_magnitude": binned,
            },
        )
        for folder, shard in zip(folders, shards, strict=True):
            _copy_videos(folder, shard["results.json"]["shard"]["episodes"][0], staging)
        results = {
            "rows": rows,
            "command": command_line(),
            "versions": shards[0]["results.json"]["versions"],
            "date": now(),
            "shards": [
                {
                    "output_dir": str(f),
                    "command": s["results.json"]["command"],
                    "versions": s["results.json"]["versions"],
                    "date": s["results.json"].get("date"),
                }
                for f, s in zip(folders, shards, strict=True)
            ],
        }
        _write_text(staging / "results.md", results_page(results, config, table + "\n"))
        _write_json(staging / "results.json", results)
    print(table)
    print(f"merged {len(folders)} shards into {out / 'results.json'}")
    return out
