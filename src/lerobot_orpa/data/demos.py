"""Scripted gym-aloha demos -> a LeRobotDataset v3 of the successful episodes (lerobot-orpa-sim-record).

Seeds cfg.seed, cfg.seed+1, ... are tried in order until num_episodes replays succeed; each kept episode's
seed and initial object pose go to meta/orpa_episodes.jsonl (and the pose is the first frame's
observation.environment_state), so it can be re-simulated. A shard records its contiguous slice of those
episodes, on the seeds the unsharded run gives them (docs/sharding.md).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE
from tqdm import tqdm

from lerobot_orpa.core.robot import JOINT_DIM, MOTORS
from lerobot_orpa.core.tasks import ENV_STATE_DIM, FPS, INSERTION, TRANSFER_CUBE, check_task, sample_object_pose
from lerobot_orpa.data.source import EPISODE_RECORD, RUN_RECORD
from lerobot_orpa.data.staging import push, staged_root
from lerobot_orpa.errors import ConfigError, OrpaError
from lerobot_orpa.parallel import ordered_map
from lerobot_orpa.shard import ShardConfig, ShardError
from lerobot_orpa.sim import scripted
from lerobot_orpa.sim.aloha_sim import RENDER_QUALITIES, AlohaSim

TASK_TEXT = {
    TRANSFER_CUBE: "Pick up the cube with the right arm and hand it over to the left arm.",
    INSERTION: "Pick up the peg and the socket and insert the peg into the socket.",
}
_POSE = ("x", "y", "z", "qw", "qx", "qy", "qz")
ENV_NAMES = {
    TRANSFER_CUBE: [f"cube_{p}" for p in _POSE],
    INSERTION: [f"{o}_{p}" for o in ("peg", "socket") for p in _POSE],
}


class DemosError(OrpaError, RuntimeError):
    """Too few scripted replays succeeded in the seeds allowed; nothing was written."""


@dataclass
class DemosConfig:
    task: str = TRANSFER_CUBE
    repo_id: str = ""
    root: str | None = None
    num_episodes: int = 50
    seed: int = 0  # first seed tried; seed k gives sample_object_pose(task, np.random.default_rng(k))
    max_attempts: int | None = None  # seeds to try before giving up; default 2 * num_episodes + 10
    images: bool = False
    cameras: list[str] = field(default_factory=lambda: ["top"])
    height: int = 480
    width: int = 640
    render_quality: str = "fast"  # fast (no shadows, no MSAA) | faithful (gym-aloha's stock look)
    video: bool = True  # images stored as video (mp4) rather than PNG frames
    num_workers: int = 0  # processes that plan and simulate; 0 = all in the main process
    overwrite: bool = False
    push_to_hub: bool = False
    shard: ShardConfig = field(default_factory=ShardConfig)  # this machine's slice of the num_episodes

    def __post_init__(self):
        check_task(self.task)
        if not self.repo_id:
            raise ConfigError("--repo_id is required, e.g. --repo_id=local/aloha_cube_scripted")
        if not self.root:
            raise ConfigError("--root is required: the folder the dataset is written to")
        if self.num_episodes <= 0:
            raise ConfigError(f"--num_episodes={self.num_episodes}; give a positive number of episodes")
        if self.max_attempts is not None and self.max_attempts < self.num_episodes:
            raise ConfigError(f"--max_attempts={self.max_attempts} is below --num_episodes={self.num_episodes}")
        try:
            self.episodes()
        except ShardError as e:  # more shards than episodes: a flag, printed as one by lerobot's parser
            raise ConfigError(str(e)) from e
        if self.num_workers < 0:
            raise ConfigError(f"--num_workers={self.num_workers}; give 0 (main process) or more")
        if self.render_quality not in RENDER_QUALITIES:
            raise ConfigError(f"unknown --render_quality={self.render_quality!r}; use one of {list(RENDER_QUALITIES)}")
        if self.images:
            if not self.cameras:
                raise ConfigError(
                    "--cameras is empty; give at least one camera (e.g. --cameras='[top]') or --images=false"
                )
            if self.height <= 0 or self.width <= 0:
                raise ConfigError(f"--height={self.height} / --width={self.width} must be positive")

    def episodes(self) -> range:
        """The positions (0..num_episodes-1) of the episodes this shard records."""
        return self.shard.range(self.num_episodes, f"episodes (--num_episodes={self.num_episodes})")


def features(cfg: DemosConfig) -> dict:
    out = {
        OBS_STATE: {"dtype": "float32", "shape": (JOINT_DIM,), "names": list(MOTORS)},
        ACTION: {"dtype": "float32", "shape": (JOINT_DIM,), "names": list(MOTORS)},
        OBS_ENV_STATE: {"dtype": "float32", "shape": (ENV_STATE_DIM[cfg.task],), "names": ENV_NAMES[cfg.task]},
    }
    if cfg.images:
        for cam in cfg.cameras:
            out[f"{OBS_IMAGES}.{cam}"] = {
                "dtype": "video" if cfg.video else "image",
                "shape": (cfg.height, cfg.width, 3),
                "names": ["height", "width", "channels"],
            }
    return out


def simulate(cfg: DemosConfig, seed: int) -> dict:
    """Plan and replay one seed (in a worker); the frames are returned only if the replay succeeded."""
    pose = sample_object_pose(cfg.task, np.random.default_rng(seed))
    actions = scripted.scripted_trajectory(cfg.task, pose)
    cameras = tuple(cfg.cameras) if cfg.images else ()
    sim = AlohaSim(cfg.task, cameras, cfg.height, cfg.width, cfg.render_quality)
    frames = []

    def record(t, s):
        frames.append({"state": s.qpos(), "env": s.env_state(), "images": s.render()})

    # Check success without rendering; a success is replayed once more (deterministically) to record it.
    _, success = scripted.replay(cfg.task, pose, actions, sim=sim)
    if success:
        scripted.replay(cfg.task, pose, actions, sim=sim, on_frame=record)
    return {"seed": seed, "object_pose": pose, "actions": actions, "frames": frames, "success": success}


def succeeds(task: str, seed: int) -> bool:
    """Whether seed's scripted replay succeeds, without cameras: what decides which episode a seed becomes."""
    pose = sample_object_pose(task, np.random.default_rng(seed))
    return scripted.replay(task, pose, scripted.scripted_trajectory(task, pose))[1]


def first_seed_of_shard(cfg: DemosConfig, seeds: list[int], episodes_before: int) -> int:
    """The position in seeds right after the seed of episode episodes_before - 1: the seeds before it are the
    earlier shards', found by replaying each (planning and physics, no cameras, nothing written), so that this
    shard's episodes have the seeds the unsharded run gives them."""
    if episodes_before == 0:
        return 0
    found = 0
    with tqdm(total=episodes_before, desc="seeds of the earlier shards", unit="ep") as bar:
        for i, ok in enumerate(ordered_map(partial(succeeds, cfg.task), seeds, cfg.num_workers, import_main=False)):
            found += ok
            bar.update(int(ok))
            if found == episodes_before:
                return i + 1
    raise DemosError(
        f"only {found} of the {episodes_before} episodes before --shard.index={cfg.shard.index} succeeded in "
        f"{len(seeds)} seeds (--max_attempts); raise --max_attempts; nothing was written to {cfg.root}"
    )


def _write_episode(dataset: LeRobotDataset, task: str, episode: dict) -> None:
    for frame, action in zip(episode["frames"], episode["actions"], strict=True):
        row = {
            OBS_STATE: frame["state"].astype(np.float32),
            ACTION: action.astype(np.float32),
            OBS_ENV_STATE: frame["env"].astype(np.float32),
            "task": TASK_TEXT[task],
        }
        for cam, img in frame["images"].items():
            row[f"{OBS_IMAGES}.{cam}"] = img
        dataset.add_frame(row)
    dataset.save_episode()


def record_demos(cfg: DemosConfig) -> Path:
    """Write this shard's successful demos at cfg.root (all or nothing, data/staging.py); returns root."""
    root = Path(cfg.root)
    attempts = cfg.max_attempts or 2 * cfg.num_episodes + 10
    seeds = list(range(cfg.seed, cfg.seed + attempts))
    episodes = cfg.episodes()
    want = len(episodes)
    kept, failed = [], []
    start = time.perf_counter()
    with staged_root(root, cfg.overwrite) as (tmp_root, _):
        seeds = seeds[first_seed_of_shard(cfg, seeds, episodes.start) :]
        dataset = LeRobotDataset.create(
            cfg.repo_id,
            FPS,
            features(cfg),
            root=tmp_root,
            robot_type="aloha",
            use_videos=cfg.video,
            image_writer_threads=4 if cfg.images else 0,
        )
        try:  # finalize even on failure, so lerobot's writer is closed before the staging folder goes
            with tqdm(total=want, desc=f"{cfg.task} demos", unit="ep") as bar:
                for ep in ordered_map(partial(simulate, cfg), seeds, cfg.num_workers, import_main=False):
                    if not ep["success"]:
                        failed.append(ep["seed"])
                        continue
                    _write_episode(dataset, cfg.task, ep)
                    kept.append(
                        {
                            "episode_index": len(kept),
                            "seed": ep["seed"],
                            "task": cfg.task,
                            "object_pose": ep["object_pose"].tolist(),
                        }
                    )
                    bar.update()
                    if len(kept) == want:
                        break
        finally:
            dataset.finalize()
        if len(kept) < want:
            of = f"shard {cfg.shard.index}'s {want}" if cfg.shard.sharded else f"--num_episodes={want}"
            raise DemosError(
                f"only {len(kept)} of {of} scripted episodes succeeded in {attempts} seeds (--max_attempts); "
                f"nothing was written to {root}"
            )
        (tmp_root / EPISODE_RECORD).write_text("".join(json.dumps(rec) + "\n" for rec in kept))
        run = {
            "config": asdict(cfg),
            "episodes": [episodes.start, episodes.stop],
            "seeds_kept": [r["seed"] for r in kept],
            "seeds_failed": failed,
        }
        (tmp_root / RUN_RECORD).write_text(json.dumps(run, indent=2))
    elapsed = time.perf_counter() - start
    print(
        f"wrote {len(kept)} episodes to {root} in {elapsed:.1f} s ({len(kept) / elapsed:.2f} demos/s); "
        f"{len(failed)} seeds failed: {failed}"
    )
    if cfg.push_to_hub:
        push(root, cfg.repo_id)
    return root
