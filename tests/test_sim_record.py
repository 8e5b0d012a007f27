"""lerobot-orpa-sim-record writes whole, loadable, re-simulable datasets or nothing."""

import json
from pathlib import Path

import draccus
import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_orpa.core.tasks import TASKS, TRANSFER_CUBE, sample_object_pose
from lerobot_orpa.data import demos
from lerobot_orpa.data.demos import DemosConfig, record_demos
from lerobot_orpa.data.source import EPISODE_RECORD, RUN_RECORD
from lerobot_orpa.data.staging import PushError, push
from lerobot_orpa.errors import ConfigError, OutputExistsError
from lerobot_orpa.shard import ShardConfig
from lerobot_orpa.sim.scripted import replay


def _cfg(tmp_path, **kw):
    base = dict(task=TRANSFER_CUBE, repo_id="local/test_demos", root=str(tmp_path / "demos"), num_episodes=2)
    return DemosConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def state_dataset(tmp_path_factory):
    cfg = _cfg(tmp_path_factory.mktemp("state"), seed=3)
    return cfg, record_demos(cfg)


def test_state_dataset_loads_and_batches(state_dataset):
    cfg, root = state_dataset
    ds = LeRobotDataset(cfg.repo_id, root=root, delta_timestamps={"action": [i / 50 for i in range(10)]})
    assert ds.num_episodes == 2 and len(ds) == 800 and ds.fps == 50
    assert ds.features["observation.state"]["names"][0] == "left_waist"
    assert ds.features["observation.environment_state"]["shape"] == (7,)
    batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=4, shuffle=True)))
    assert batch["action"].shape == (4, 10, 14)
    assert batch["observation.state"].shape == (4, 14)
    assert "observation.images.top" not in batch


def test_episode_records_let_each_episode_be_resimulated(state_dataset):
    cfg, root = state_dataset
    records = [json.loads(line) for line in (root / EPISODE_RECORD).read_text().splitlines()]
    assert [r["episode_index"] for r in records] == [0, 1]
    assert [r["seed"] for r in records] == [3, 4]
    run = json.loads((root / RUN_RECORD).read_text())
    assert run["seeds_kept"] == [3, 4] and run["seeds_failed"] == []
    ds = LeRobotDataset(cfg.repo_id, root=root)
    for rec in records:
        pose = np.asarray(rec["object_pose"])
        np.testing.assert_array_equal(pose, sample_object_pose(cfg.task, np.random.default_rng(rec["seed"])))
        frames = ds.hf_dataset.filter(lambda f, i=rec["episode_index"]: f["episode_index"] == i)
        first_env = np.asarray(frames[0]["observation.environment_state"])
        np.testing.assert_allclose(first_env, pose, atol=1e-6)
        actions = np.stack([np.asarray(a) for a in frames["action"]])
        assert replay(cfg.task, pose, actions)[1]  # float32 actions still succeed


def test_push_offline_fails_clearly_and_keeps_the_dataset(state_dataset, monkeypatch):
    cfg, root = state_dataset
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    with pytest.raises(PushError, match="--push_to_hub"):
        push(root, cfg.repo_id)
    assert LeRobotDataset(cfg.repo_id, root=root).num_episodes == 2


def test_image_dataset_with_workers(tmp_path):
    cfg = _cfg(tmp_path, num_episodes=1, images=True, height=48, width=64, num_workers=1)
    root = record_demos(cfg)
    ds = LeRobotDataset(cfg.repo_id, root=root)
    frame = ds[10]
    assert frame["observation.images.top"].shape == (3, 48, 64)
    assert ds.features["observation.images.top"]["dtype"] == "video"
    assert float(frame["observation.images.top"].std()) > 0


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"task": "AlohaPushT-v0"}, "--task"),
        ({"num_episodes": 0}, "--num_episodes"),
        ({"repo_id": ""}, "--repo_id"),
        ({"render_quality": "ultra"}, "--render_quality"),
        ({"images": True, "cameras": []}, "--cameras"),
        ({"num_episodes": 2, "shard": ShardConfig(0, 3)}, r"--shard.count=3 is more than the 2 episodes"),
        ({"max_attempts": 1}, "--max_attempts=1 is below --num_episodes=2"),
    ],
)
def test_bad_flags_are_named(tmp_path, kw, match):
    with pytest.raises(ConfigError, match=match):
        record_demos(_cfg(tmp_path, **kw))
    assert not (tmp_path / "demos").exists()


def test_existing_root_needs_overwrite(tmp_path):
    (tmp_path / "demos").mkdir()
    with pytest.raises(OutputExistsError, match="--overwrite"):
        record_demos(_cfg(tmp_path))


def test_failed_run_leaves_no_loadable_dataset(tmp_path, monkeypatch):
    real = demos.simulate

    def dies_on_second(cfg, seed):
        if seed == 1:
            raise KeyboardInterrupt("killed mid-way")
        return real(cfg, seed)

    monkeypatch.setattr(demos, "simulate", dies_on_second)
    with pytest.raises(KeyboardInterrupt):
        record_demos(_cfg(tmp_path))
    assert list(tmp_path.iterdir()) == []  # neither the dataset nor its staging folder remains


@pytest.mark.parametrize("name", ["transfer_cube_state.json", "insertion_vision.json"])
def test_example_configs_parse_and_validate(name):
    path = Path(__file__).parents[1] / "configs" / "sim_record" / name
    cfg = draccus.parse(DemosConfig, config_path=str(path), args=[])  # checked as it is built (__post_init__)
    assert cfg.task in TASKS and cfg.num_episodes == 50
