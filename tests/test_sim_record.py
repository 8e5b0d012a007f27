"""lerobot-orpa-sim-record writes whole, loadable, re-simulable datasets or nothing."""

import json

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_orpa.scripts import sim_record as sr
from lerobot_orpa.sim import TRANSFER_CUBE, sample_object_pose
from lerobot_orpa.sim.scripted import replay


def _cfg(tmp_path, **kw):
    base = dict(task=TRANSFER_CUBE, repo_id="local/test_demos", root=str(tmp_path / "demos"), num_episodes=2)
    return sr.SimRecordConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def state_dataset(tmp_path_factory):
    cfg = _cfg(tmp_path_factory.mktemp("state"), seed=3)
    return cfg, sr.sim_record(cfg)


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
    records = [json.loads(line) for line in (root / sr.EPISODE_RECORD).read_text().splitlines()]
    assert [r["episode_index"] for r in records] == [0, 1]
    assert [r["seed"] for r in records] == [3, 4]
    run = json.loads((root / sr.RUN_RECORD).read_text())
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
    with pytest.raises(RuntimeError, match="--push_to_hub"):
        sr.push(root, cfg.repo_id)
    assert LeRobotDataset(cfg.repo_id, root=root).num_episodes == 2


def test_image_dataset_with_workers(tmp_path):
    cfg = _cfg(tmp_path, num_episodes=1, images=True, height=48, width=64, num_workers=1)
    root = sr.sim_record(cfg)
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
    ],
)
def test_bad_flags_are_named(tmp_path, kw, match):
    with pytest.raises(ValueError, match=match):
        sr.sim_record(_cfg(tmp_path, **kw))
    assert not (tmp_path / "demos").exists()


def test_existing_root_needs_overwrite(tmp_path):
    (tmp_path / "demos").mkdir()
    with pytest.raises(FileExistsError, match="--overwrite"):
        sr.sim_record(_cfg(tmp_path))


def test_failed_run_leaves_no_loadable_dataset(tmp_path, monkeypatch):
    real = sr.simulate

    def dies_on_second(cfg, seed):
        if seed == 1:
            raise KeyboardInterrupt("killed mid-way")
        return real(cfg, seed)

    monkeypatch.setattr(sr, "simulate", dies_on_second)
    with pytest.raises(KeyboardInterrupt):
        sr.sim_record(_cfg(tmp_path))
    assert list(tmp_path.iterdir()) == []  # neither the dataset nor its staging folder remains


@pytest.mark.parametrize("name", ["transfer_cube_state.json", "insertion_vision.json"])
def test_example_configs_parse_and_validate(name, tmp_path):
    import dataclasses
    from pathlib import Path

    import draccus

    path = Path(__file__).parents[1] / "configs" / "sim_record" / name
    cfg = draccus.parse(sr.SimRecordConfig, config_path=str(path), args=[])
    sr.validate(dataclasses.replace(cfg, root=str(tmp_path / "out")))
    assert cfg.task in sr.TASKS and cfg.num_episodes == 50
