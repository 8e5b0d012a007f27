"""Sharded runs: the shards of sim-record, perturb and the benchmark, merged, are the unsharded run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

import test_benchmark
from factories import make_tiny_act
from lerobot_orpa.benchmark.config import BenchmarkConfig, TaskCheckpoints
from lerobot_orpa.benchmark.merge import merge_results
from lerobot_orpa.benchmark.run import run_benchmark
from lerobot_orpa.core.tasks import TRANSFER_CUBE, sample_object_pose
from lerobot_orpa.data.demos import DemosConfig, record_demos
from lerobot_orpa.data.generate import PerturbConfig, SourceConfig, perturb
from lerobot_orpa.data.merge import merge_shards
from lerobot_orpa.data.source import EPISODE_RECORD, RUN_RECORD
from lerobot_orpa.data.staging import OverlapError
from lerobot_orpa.errors import ConfigError, OutputExistsError
from lerobot_orpa.shard import ShardConfig, ShardFolderError, shard_range
from lerobot_orpa.sim import scripted as scripted_module

BIN = Path(sys.executable).parent
FAILING_SEED = 4


def frames(root: Path, repo_id: str) -> dict[str, np.ndarray]:
    hf = LeRobotDataset(repo_id, root=root).hf_dataset.with_format("numpy")
    return {k: np.asarray(hf[k]) for k in hf.column_names}


def lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def assert_same_dataset(a: Path, b: Path, repo_id: str) -> None:
    fa, fb = frames(a, repo_id), frames(b, repo_id)
    assert fa.keys() == fb.keys()
    for key in fa:
        np.testing.assert_array_equal(fa[key], fb[key], err_msg=key)
    assert lines(a / EPISODE_RECORD) == lines(b / EPISODE_RECORD)


def test_slices_are_contiguous_balanced_and_cover_every_item():
    for n in range(1, 12):
        for count in range(1, n + 1):
            parts = [shard_range(n, i, count) for i in range(count)]
            assert [i for p in parts for i in p] == list(range(n))
            assert max(map(len, parts)) - min(map(len, parts)) <= 1
    with pytest.raises(ValueError, match=r"--shard.count=3 is more than the 2 episodes"):
        ShardConfig(0, 3).range(2, "episodes")
    with pytest.raises(ConfigError, match=r"--shard.index=2 is outside 0..1"):
        ShardConfig(2, 2)
    with pytest.raises(ConfigError, match=r"--shard.count=0"):
        ShardConfig(0, 0)


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    """3 demos unsharded and as 2 shards merged, seed 4 made to fail: shard 1 must skip shard 0's seeds."""
    tmp = tmp_path_factory.mktemp("demos")
    failing = sample_object_pose(TRANSFER_CUBE, np.random.default_rng(FAILING_SEED))
    real = scripted_module.replay

    def replay(task, pose, *args, **kw):
        states, success = real(task, pose, *args, **kw)
        return states, success and not np.array_equal(pose, failing)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(scripted_module, "replay", replay)
        base = {"task": TRANSFER_CUBE, "repo_id": "local/demos", "num_episodes": 3, "seed": 3}
        whole = record_demos(DemosConfig(**base, root=str(tmp / "whole")))
        shards = [
            record_demos(DemosConfig(**base, root=str(tmp / f"shard{i}"), shard=ShardConfig(i, 2))) for i in range(2)
        ]
    merged = merge_shards(shards, "local/demos", tmp / "merged")
    return whole, shards, merged


def test_sim_record_shards_merge_into_the_unsharded_dataset(demos):
    whole, shards, merged = demos
    assert [LeRobotDataset("local/demos", root=s).num_episodes for s in shards] == [1, 2]
    assert [r["seed"] for r in lines(shards[1] / EPISODE_RECORD)] == [5, 6]  # seed 3 is shard 0's, 4 fails
    assert_same_dataset(whole, merged, "local/demos")
    run_whole, run_merged = (json.loads((d / RUN_RECORD).read_text()) for d in (whole, merged))
    assert run_merged["seeds_kept"] == run_whole["seeds_kept"] == [3, 5, 6]
    assert run_merged["seeds_failed"] == run_whole["seeds_failed"] == [FAILING_SEED]
    assert {**run_merged["config"], "root": None} == {**run_whole["config"], "root": None}


def merge_cli(monkeypatch, *flags: str) -> None:
    """lerobot-orpa-merge's own entry point and parser, in this process."""
    from lerobot_orpa.scripts.merge import main

    with monkeypatch.context() as mp:
        mp.setattr(sys, "argv", ["lerobot-orpa-merge", *flags])
        main()


def test_the_merge_cli_joins_dataset_shards_and_refuses_what_it_cannot_merge(demos, tmp_path, monkeypatch, capsys):
    whole, shards, _ = demos
    merge_cli(monkeypatch, f"--shards=[{shards[0]},{shards[1]}]", "--repo_id=local/demos", f"--root={tmp_path / 'm'}")
    assert_same_dataset(whole, tmp_path / "m", "local/demos")
    with pytest.raises(SystemExit) as refused:  # as the flags are parsed
        merge_cli(monkeypatch, "--shards=[]", f"--root={tmp_path / 'x'}")
    assert refused.value.code == 1 and "error: --shards is empty" in capsys.readouterr().err
    for flags, message in [
        ([f"--shards=[{tmp_path}]", "--repo_id=local/demos"], r"--shards\[0\]=.* is neither a LeRobotDataset"),
        ([f"--shards=[{shards[0]},{shards[1]}]"], "--repo_id is required for datasets"),
    ]:
        with pytest.raises(SystemExit, match=f"^lerobot-orpa-merge: error: {message}"):  # once the run starts
            merge_cli(monkeypatch, *flags, f"--root={tmp_path / 'x'}")
    assert not (tmp_path / "x").exists()


def test_merge_refuses_what_it_must_not_touch(demos, tmp_path):
    whole, shards, merged = demos
    before = sorted(p.name for p in merged.rglob("*"))
    with pytest.raises(OutputExistsError, match="--overwrite"):
        merge_shards(shards, "local/demos", merged)
    assert sorted(p.name for p in merged.rglob("*")) == before
    with pytest.raises(OverlapError, match=r"is, contains or is inside --shards\[0\]"):
        merge_shards(shards, "local/demos", shards[0], overwrite=True)
    with pytest.raises(
        ShardFolderError, match=r"--shards\[0\]=.*shard1 is shard 1; give the folders in --shard.index order"
    ):
        merge_shards(shards[::-1], "local/demos", tmp_path / "out")
    with pytest.raises(ShardFolderError, match=r"whole run \(--shard.count=1\), not a shard"):
        merge_shards([whole, shards[1]], "local/demos", tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_perturb_shards_merge_into_the_unsharded_corrective_dataset(demos, tmp_path):
    """Also: aggregate_datasets joins corrective datasets (observation.perturbed_action one (14,) row a frame)."""
    source = demos[0]

    def run(root, **kw):
        return perturb(
            PerturbConfig(
                source=SourceConfig("local/demos", str(source)),
                repo_id="local/corrective",
                root=str(tmp_path / root),
                good_fraction=0.34,
                seed=1,
                **kw,
            )
        )

    whole = run("whole")
    shards = [run(f"shard{i}", shard=ShardConfig(i, 2)) for i in range(2)]
    assert [r["episode_index"] for r in lines(shards[1] / EPISODE_RECORD)] == [0, 1]
    merged = merge_shards(shards, "local/corrective", tmp_path / "merged")
    assert_same_dataset(whole, merged, "local/corrective")
    records = lines(merged / EPISODE_RECORD)
    assert [r["episode_index"] for r in records] == [0, 1, 2]
    assert [r["source_seed"] for r in records] == [3, 5, 6]
    assert {r["word"] for r in records} - {"good"}  # perturbed episodes are in it, not only `good` ones


def test_benchmark_shards_merge_into_the_unsharded_results(tmp_path):
    """3 episodes in batches of 2: shard 0 the first batch, shard 1 the second (one episode, on a 2-env batch);
    every episode rendered, so shard 1's videos are renumbered."""
    task = "AlohaTransferCube-v0"
    act = make_tiny_act(tmp_path / "act", chunk_size=10)
    orpa = test_benchmark.make_orpa(act, tmp_path / "orpa", "discrete")

    def cfg(out, **kw):
        return BenchmarkConfig(
            tasks=[TaskCheckpoints(task, {"act": str(act), "orpa_discrete": str(orpa)})],
            conditions=["action_offset"],
            quick=True,
            n_episodes=3,
            batch_size=2,
            episode_length=40,
            max_episodes_rendered=3,
            video_height=48,
            video_width=64,
            output_dir=str(tmp_path / out),
            **kw,
        )

    whole = run_benchmark(cfg("whole"))
    shards = [run_benchmark(cfg(f"shard{i}", shard=ShardConfig(i, 2))) for i in range(2)]
    assert json.loads((shards[1] / "results.json").read_text())["shard"]["episodes"] == [2, 3]
    merged = merge_results(shards, tmp_path / "merged")
    assert json.loads((merged / "episodes.json").read_text()) == json.loads((whole / "episodes.json").read_text())
    results = {d: json.loads((d / "results.json").read_text()) for d in (whole, merged)}
    assert results[merged]["rows"] == results[whole]["rows"]
    assert [r["seeds"] for r in results[merged]["rows"]] == [[100_000, 100_002]] * 4
    cells = {
        d: [(c["fingerprint"], c["row"], c["episodes"]) for c in lines(d / "cells.jsonl")] for d in (whole, merged)
    }
    assert cells[merged] == cells[whole]
    assert (merged / "table.txt").read_text() == (whole / "table.txt").read_text()
    # x264 under lerobot-eval's writer threads need not give the same bytes for the same frames twice, so a
    # merged video is checked against the shard file it came from, and the names against the unsharded run's.
    videos = {
        d: {str(p.relative_to(d)): p.read_bytes() for p in (d / "videos").rglob("*.mp4")}
        for d in (*shards, whole, merged)
    }
    assert len(videos[whole]) == 4 * 3 and videos[merged].keys() == videos[whole].keys()
    for name, data in videos[merged].items():
        index = int(name.rsplit("_", 1)[1].removesuffix(".mp4"))
        shard, own = (shards[0], index) if index < 2 else (shards[1], index - 2)
        assert data == videos[shard][name.replace(f"_{index}.mp4", f"_{own}.mp4")], name
    run = {d: json.loads((d / "run.json").read_text()) for d in (whole, merged)}
    assert run[merged]["by_magnitude"] == run[whole]["by_magnitude"]
    assert {**run[merged]["config"], "output_dir": None} == {**run[whole]["config"], "output_dir": None}


def test_bad_shard_flags_are_named_by_the_real_clis(demos, tmp_path):
    """An index outside the count (refused as the flags are parsed) and more shards than episodes."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    commands = {
        "sim-record": [
            str(BIN / "lerobot-orpa-sim-record"),
            "--repo_id=local/x",
            f"--root={tmp_path / 'x'}",
            "--shard.index=2",
            "--shard.count=2",
        ],
        "perturb": [
            str(BIN / "lerobot-orpa-perturb"),
            "--source.repo_id=local/demos",
            f"--source.root={demos[0]}",
            "--repo_id=local/y",
            f"--root={tmp_path / 'y'}",
            "--shard.index=0",
            "--shard.count=4",
        ],
    }
    procs = {
        name: subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for name, cmd in commands.items()
    }
    out = {name: (proc.communicate(timeout=300)[1], proc.returncode) for name, proc in procs.items()}
    assert out["sim-record"][1] == 1
    assert "error: --shard.index=2 is outside 0..1 for --shard.count=2" in out["sim-record"][0]
    assert out["perturb"][1] == 1
    assert "--shard.count=4 is more than the 3 corrective episodes" in out["perturb"][0]
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
