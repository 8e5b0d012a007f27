"""lerobot-orpa-sim-record: scripted gym-aloha demos -> a LeRobotDataset v3 of successful episodes.

    lerobot-orpa-sim-record --task=AlohaTransferCube-v0 --repo_id=local/cube_demos --root=data/cube_demos \
        --num_episodes=50 --images=true --cameras='[top]' --num_workers=2

Seeds cfg.seed, cfg.seed+1, ... are tried in order until num_episodes replays succeed; each kept episode's
seed and initial object pose go to meta/orpa_episodes.jsonl (and the pose is the first frame's
observation.environment_state), so it can be re-simulated. With --shard.index/--shard.count a machine
records its contiguous slice of those episodes, on the seeds the unsharded run gives them; lerobot-orpa-merge
joins the slices. See docs/sim.md and docs/sharding.md.
"""

import json
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from lerobot.configs import parser
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

from lerobot_orpa.data.source import EPISODE_RECORD, RUN_RECORD
from lerobot_orpa.data.staging import push, staged_root
from lerobot_orpa.scripts.ordered_pool import ordered_map
from lerobot_orpa.shard import ShardConfig
from lerobot_orpa.sim.aloha_sim import RENDER_QUALITIES
from lerobot_orpa.sim.tasks import ENV_STATE_DIM, INSERTION, TASKS, TRANSFER_CUBE

FPS = 50
TASK_TEXT = {
    TRANSFER_CUBE: "Pick up the cube with the right arm and hand it over to the left arm.",
    INSERTION: "Pick up the peg and the socket and insert the peg into the socket.",
}
_JOINTS = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate", "gripper")
STATE_NAMES = [f"{arm}_{j}" for arm in ("left", "right") for j in _JOINTS]
_POSE = ("x", "y", "z", "qw", "qx", "qy", "qz")
ENV_NAMES = {
    TRANSFER_CUBE: [f"cube_{p}" for p in _POSE],
    INSERTION: [f"{o}_{p}" for o in ("peg", "socket") for p in _POSE],
}


@dataclass
class SimRecordConfig:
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

    def episodes(self) -> range:
        """The positions (0..num_episodes-1) of the episodes this shard records."""
        return self.shard.range(self.num_episodes, f"episodes (--num_episodes={self.num_episodes})")


def validate(cfg: SimRecordConfig) -> None:
    """Raise ValueError naming the flag for any input that cannot work, before anything is simulated."""
    if cfg.task not in TASKS:
        raise ValueError(f"unknown --task={cfg.task!r}; use one of {list(TASKS)}")
    if not cfg.repo_id:
        raise ValueError("--repo_id is required, e.g. --repo_id=local/aloha_cube_scripted")
    if not cfg.root:
        raise ValueError("--root is required: the folder the dataset is written to")
    if cfg.num_episodes <= 0:
        raise ValueError(f"--num_episodes={cfg.num_episodes}; give a positive number of episodes")
    if cfg.max_attempts is not None and cfg.max_attempts < cfg.num_episodes:
        raise ValueError(f"--max_attempts={cfg.max_attempts} is below --num_episodes={cfg.num_episodes}")
    cfg.episodes()
    if cfg.num_workers < 0:
        raise ValueError(f"--num_workers={cfg.num_workers}; give 0 (main process) or more")
    if cfg.render_quality not in RENDER_QUALITIES:
        raise ValueError(f"unknown --render_quality={cfg.render_quality!r}; use one of {list(RENDER_QUALITIES)}")
    if cfg.images:
        if not cfg.cameras:
            raise ValueError("--cameras is empty; give at least one camera (e.g. --cameras='[top]') or --images=false")
        if cfg.height <= 0 or cfg.width <= 0:
            raise ValueError(f"--height={cfg.height} / --width={cfg.width} must be positive")
    if Path(cfg.root).exists() and not cfg.overwrite:
        raise FileExistsError(f"--root={cfg.root} already exists; pass --overwrite=true to replace it or pick another --root")


def features(cfg: SimRecordConfig) -> dict:
    out = {
        "observation.state": {"dtype": "float32", "shape": (14,), "names": STATE_NAMES},
        "action": {"dtype": "float32", "shape": (14,), "names": STATE_NAMES},
        "observation.environment_state": {
            "dtype": "float32",
            "shape": (ENV_STATE_DIM[cfg.task],),
            "names": ENV_NAMES[cfg.task],
        },
    }
    if cfg.images:
        for cam in cfg.cameras:
            out[f"observation.images.{cam}"] = {
                "dtype": "video" if cfg.video else "image",
                "shape": (cfg.height, cfg.width, 3),
                "names": ["height", "width", "channels"],
            }
    return out


def simulate(cfg: SimRecordConfig, seed: int) -> dict:
    """Plan and replay one seed; the frames are returned only if the replay succeeded."""
    from lerobot_orpa.sim import AlohaSim, sample_object_pose, scripted_trajectory
    from lerobot_orpa.sim.scripted import replay

    pose = sample_object_pose(cfg.task, np.random.default_rng(seed))
    actions = scripted_trajectory(cfg.task, pose)
    cameras = tuple(cfg.cameras) if cfg.images else ()
    sim = AlohaSim(cfg.task, cameras, cfg.height, cfg.width, cfg.render_quality)
    frames = []

    def record(t, s):
        frames.append({"state": s.qpos(), "env": s.env_state(), "images": s.render()})

    # Check success without rendering; a success is replayed once more (deterministically) to record it.
    _, success = replay(cfg.task, pose, actions, sim=sim)
    if success:
        replay(cfg.task, pose, actions, sim=sim, on_frame=record)
    return {"seed": seed, "object_pose": pose, "actions": actions, "frames": frames, "success": success}


def succeeds(task: str, seed: int) -> bool:
    """Whether seed's scripted replay succeeds, without cameras: what decides which episode a seed becomes."""
    from lerobot_orpa.sim import sample_object_pose, scripted_trajectory
    from lerobot_orpa.sim.scripted import replay

    pose = sample_object_pose(task, np.random.default_rng(seed))
    return replay(task, pose, scripted_trajectory(task, pose))[1]


def first_seed_of_shard(cfg: SimRecordConfig, seeds: list[int], episodes_before: int) -> int:
    """The position in seeds right after the seed of episode episodes_before - 1: the seeds before it are the
    earlier shards', found by replaying each (planning and physics, no cameras, nothing written), so that this
    shard's episodes have the seeds the unsharded run gives them."""
    if episodes_before == 0:
        return 0
    found = 0
    with tqdm(total=episodes_before, desc="seeds of the earlier shards", unit="ep") as bar:
        for i, ok in enumerate(ordered_map(partial(succeeds, cfg.task), seeds, cfg.num_workers)):
            found += ok
            bar.update(int(ok))
            if found == episodes_before:
                return i + 1
    raise RuntimeError(
        f"only {found} of the {episodes_before} episodes before --shard.index={cfg.shard.index} succeeded in "
        f"{len(seeds)} seeds (--max_attempts); raise --max_attempts; nothing was written to {cfg.root}"
    )


def sim_record(cfg: SimRecordConfig) -> Path:
    validate(cfg)
    root = Path(cfg.root)
    attempts = cfg.max_attempts or 2 * cfg.num_episodes + 10
    seeds = list(range(cfg.seed, cfg.seed + attempts))
    episodes = cfg.episodes()
    want = len(episodes)
    kept, failed = [], []
    start = time.perf_counter()
    seeds = seeds[first_seed_of_shard(cfg, seeds, episodes.start):]
    with staged_root(root, cfg.overwrite) as (tmp_root, _):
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
                for ep in ordered_map(partial(simulate, cfg), seeds, cfg.num_workers):
                    if not ep["success"]:
                        failed.append(ep["seed"])
                        continue
                    for frame, action in zip(ep["frames"], ep["actions"], strict=True):
                        row = {
                            "observation.state": frame["state"].astype(np.float32),
                            "action": action.astype(np.float32),
                            "observation.environment_state": frame["env"].astype(np.float32),
                            "task": TASK_TEXT[cfg.task],
                        }
                        for cam, img in frame["images"].items():
                            row[f"observation.images.{cam}"] = img
                        dataset.add_frame(row)
                    dataset.save_episode()
                    kept.append({"episode_index": len(kept), "seed": ep["seed"], "task": cfg.task,
                                 "object_pose": ep["object_pose"].tolist()})
                    bar.update()
                    if len(kept) == want:
                        break
        finally:
            dataset.finalize()
        if len(kept) < want:
            of = f"shard {cfg.shard.index}'s {want}" if cfg.shard.sharded else f"--num_episodes={want}"
            raise RuntimeError(
                f"only {len(kept)} of {of} scripted episodes succeeded in {attempts} seeds (--max_attempts); "
                f"nothing was written to {root}"
            )
        with open(tmp_root / EPISODE_RECORD, "w") as f:
            f.writelines(json.dumps(rec) + "\n" for rec in kept)
        run = {"config": asdict(cfg), "episodes": [episodes.start, episodes.stop],
               "seeds_kept": [r["seed"] for r in kept], "seeds_failed": failed}
        (tmp_root / RUN_RECORD).write_text(json.dumps(run, indent=2))
    elapsed = time.perf_counter() - start
    print(
        f"wrote {len(kept)} episodes to {root} in {elapsed:.1f} s ({len(kept) / elapsed:.2f} demos/s); "
        f"{len(failed)} seeds failed: {failed}"
    )
    if cfg.push_to_hub:
        push(root, cfg.repo_id)
    return root


@parser.wrap()
def _cli(cfg: SimRecordConfig) -> Path:
    return sim_record(cfg)


def main() -> None:
    try:
        _cli()
    except (ValueError, FileExistsError, RuntimeError) as e:
        raise SystemExit(f"lerobot-orpa-sim-record: error: {e}") from e


if __name__ == "__main__":
    main()
