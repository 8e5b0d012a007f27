"""Demos -> a corrective LeRobotDataset of perturbed episodes with feedback labels (lerobot-orpa-perturb).

The run: read the source demos (data/source.py), draw every episode's fault up front from --seed
(data/perturbation.py), compute the perturbed executions in worker processes (data/execution.py) and write
them in order (data/corrective.py), all or nothing (data/staging.py). See docs/perturb.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import HF_LEROBOT_HOME
from tqdm import tqdm

from lerobot_orpa.core.feedback import DIRECTIONS, TRANSLATIONS, rotation_range
from lerobot_orpa.core.tasks import check_task, phase_step
from lerobot_orpa.data.corrective import camera_size, features, write_episode, write_records
from lerobot_orpa.data.execution import Job, run
from lerobot_orpa.data.perturbation import ARM_CHOICES, MODES, EpisodeSpec, sample_specs
from lerobot_orpa.data.source import IMAGE_PREFIX, DemoSource, SourceError
from lerobot_orpa.data.staging import check_apart, push, staged_root
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.parallel import ordered_map
from lerobot_orpa.shard import ShardConfig
from lerobot_orpa.sim.aloha_sim import RENDER_QUALITIES


@dataclass
class SourceConfig:
    repo_id: str = ""
    root: str | None = None


@dataclass
class PerturbConfig:
    source: SourceConfig = field(default_factory=SourceConfig)
    repo_id: str = ""
    root: str | None = None
    # Feedback words to sample from (lerobot_orpa.core.feedback.DIRECTIONS); default the six translations.
    directions: list[str] = field(default_factory=lambda: list(TRANSLATIONS))
    # Offset size, uniform in [min, max]: metres for translations, radians for rotations.
    magnitude_min: float = 0.02
    magnitude_max: float = 0.05
    # Radians for rotation words, so one dataset can mix centimetres and tenths of a radian; unset = the above.
    rotation_magnitude_min: float | None = None
    rotation_magnitude_max: float | None = None
    arm: str = "both"  # left | right | both (a random arm per episode)
    start_phase: str = "start"  # "start" or a phase name of lerobot_orpa.core.tasks.PHASES[task]
    good_fraction: float = 0.1  # share of unperturbed episodes, labelled `good`
    episodes_per_demo: int = 1
    seed: int = 0
    num_workers: int = 0  # processes that compute episodes; 0 = in the main process
    mode: str = "resim"  # resim (action + observation) | kinematic (action only, any ALOHA dataset)
    # resim: this share of the perturbed episodes is made kinematic instead. Their observations are the
    # demo's, i.e. the arm as it is once a correction has brought it back, with the same residual target:
    # without them the residual has only seen the arm off-target and fades as the arm recovers.
    action_only_fraction: float = 0.0
    # This share of the perturbed episodes is an execution error (the action_offset fault): the chunk in
    # observation.perturbed_action is the demo's, which a good base commands, and `action` is the command
    # whose shifted execution is the demo. The rest hold the error in the chunk (a base that plans wrong),
    # with the demo as `action`. Under action_offset the base's chunk is right and only its execution is off.
    execution_fraction: float = 0.0
    perceived_env_state: bool = False  # resim: write the displaced target as observation.environment_state
    # resim: objects outside the demos' poses (the object_shift fault): the arm's object lies displaced against
    # the offset, where the demo's actions miss it by the offset; the target is the demo re-planned for it.
    object_shift: bool = False
    images: bool = True  # keep the source's cameras (resim re-renders them; kinematic copies them)
    render_quality: str = "fast"  # resim rendering: fast | faithful (match the source's recording)
    task: str | None = None  # sim task; inferred from the source when omitted
    overwrite: bool = False
    push_to_hub: bool = False
    hub_repo_id: str | None = None  # defaults to repo_id
    # This machine's contiguous slice of the episodes, all sampled from --seed (docs/sharding.md).
    shard: ShardConfig = field(default_factory=ShardConfig)

    def __post_init__(self):
        if not self.source.repo_id:
            raise ConfigError("--source.repo_id is required: the demo dataset to perturb")
        if not self.repo_id:
            raise ConfigError("--repo_id is required: the name of the corrective dataset to write")
        if self.root is None:
            raise ConfigError("--root is required: the folder to write the corrective dataset to")
        if self.mode not in MODES:
            raise ConfigError(f"unknown --mode={self.mode!r}; use one of {list(MODES)}")
        if self.task is not None:
            check_task(self.task)
        for flag in ("magnitude_min", "magnitude_max", "rotation_magnitude_min", "rotation_magnitude_max"):
            value = getattr(self, flag)
            if value is not None and not math.isfinite(value):
                raise ConfigError(f"--{flag}={value} must be a finite number (metres, or radians for rotation words)")
        if not self.directions:
            raise ConfigError(f"--directions is empty; give some of {list(DIRECTIONS)}")
        unknown = [d for d in self.directions if d not in DIRECTIONS]
        if unknown:
            raise ConfigError(f"unknown --directions {unknown}; use words of {list(DIRECTIONS)}")
        if self.magnitude_min < 0 or self.magnitude_max < 0:
            raise ConfigError(
                f"--magnitude_min={self.magnitude_min} / --magnitude_max={self.magnitude_max} must be >= 0 "
                "(the direction word carries the sign)"
            )
        if self.magnitude_min > self.magnitude_max:
            raise ConfigError(
                f"--magnitude_min={self.magnitude_min} is above --magnitude_max={self.magnitude_max}; swap them"
            )
        rot_min, rot_max = rotation_range(
            self.magnitude_min, self.magnitude_max, self.rotation_magnitude_min, self.rotation_magnitude_max
        )
        if rot_min < 0 or rot_min > rot_max:
            raise ConfigError(
                f"--rotation_magnitude_min={rot_min} / --rotation_magnitude_max={rot_max} (radians) need "
                "0 <= min <= max; leave both unset to use --magnitude_min/max"
            )
        if self.arm not in ARM_CHOICES:
            raise ConfigError(f"unknown --arm={self.arm!r}; use one of {list(ARM_CHOICES)}")
        if not 0.0 <= self.good_fraction <= 1.0:
            raise ConfigError(f"--good_fraction={self.good_fraction} must be in [0, 1]")
        if self.episodes_per_demo < 1:
            raise ConfigError(f"--episodes_per_demo={self.episodes_per_demo} must be >= 1")
        if self.num_workers < 0:
            raise ConfigError(f"--num_workers={self.num_workers} must be >= 0")
        if not 0.0 <= self.action_only_fraction <= 1.0:
            raise ConfigError(f"--action_only_fraction={self.action_only_fraction} must be in [0, 1]")
        if self.action_only_fraction > 0 and self.mode != "resim":
            raise ConfigError(
                f"--action_only_fraction={self.action_only_fraction} mixes kinematic episodes into a resim "
                "dataset; with --mode=kinematic every episode is action-only already, so leave it at 0"
            )
        if not 0.0 <= self.execution_fraction <= 1.0:
            raise ConfigError(f"--execution_fraction={self.execution_fraction} must be in [0, 1]")
        if self.execution_fraction > 0 and self.perceived_env_state:
            raise ConfigError(
                f"--execution_fraction={self.execution_fraction} makes execution errors, but "
                "--perceived_env_state=true makes perception errors (a base that plans toward a displaced "
                "object); use one of them"
            )
        if self.object_shift and (self.perceived_env_state or self.execution_fraction > 0 or self.mode != "resim"):
            raise ConfigError(
                "--object_shift=true makes object-pose errors in resim mode; give it with --mode=resim and neither "
                "--perceived_env_state=true nor --execution_fraction>0 (one error kind a dataset; "
                "lerobot-orpa-merge joins them)"
            )
        if self.perceived_env_state and self.mode != "resim":
            raise ConfigError("--perceived_env_state=true needs --mode=resim (kinematic mode copies observations)")
        if self.render_quality not in RENDER_QUALITIES:
            raise ConfigError(f"unknown --render_quality={self.render_quality!r}; use one of {list(RENDER_QUALITIES)}")


def _specs(cfg: PerturbConfig, source: DemoSource) -> list[EpisodeSpec]:
    """This shard's episodes, numbered as its own dataset numbers them (lerobot-orpa-merge adds the offset
    back); every draw is made for the whole run, so a shard's episodes are the unsharded run's."""
    specs = sample_specs(
        source.num_episodes,
        cfg.episodes_per_demo,
        cfg.directions,
        cfg.magnitude_min,
        cfg.magnitude_max,
        cfg.arm,
        cfg.start_phase,
        phase_step(source.task, cfg.start_phase),
        cfg.good_fraction,
        cfg.seed,
        cfg.mode,
        cfg.action_only_fraction,
        cfg.execution_fraction,
        cfg.rotation_magnitude_min,
        cfg.rotation_magnitude_max,
    )
    mine = cfg.shard.take(specs, f"corrective episodes (source episodes x --episodes_per_demo={cfg.episodes_per_demo})")
    return [replace(spec, episode_index=i) for i, spec in enumerate(mine)]


def _image_size(cameras: list[str], source: DemoSource) -> tuple[int, int]:
    sizes = {camera_size(source, key) for key in cameras}
    if len(sizes) > 1:
        raise SourceError(f"the source's cameras have different sizes {sizes}; pass --images=false")
    return sizes.pop() if sizes else (480, 640)


def _env_dim(cfg: PerturbConfig, source: DemoSource) -> int | None:
    """observation.environment_state's size in the corrective dataset; None when it has none."""
    if cfg.mode == "resim":
        return len(source.episode(0).object_pose)
    env = source.episode(0).env_state
    return None if env is None else env.shape[1]


def perturb(cfg: PerturbConfig) -> Path:
    """Write the corrective dataset at cfg.root; returns root."""
    source_root = cfg.source.root or HF_LEROBOT_HOME / cfg.source.repo_id
    check_apart(cfg.root, "--root", {"--source.root": source_root})
    root = Path(cfg.root)
    with staged_root(root, cfg.overwrite) as (staging, scratch):
        source = DemoSource(cfg.source.repo_id, cfg.source.root, cfg.mode, cfg.task)
        task = source.task
        if cfg.mode == "resim" and task is None:
            raise SourceError(
                "--mode=resim needs the sim task and it could not be inferred from the source; pass --task"
            )
        specs = _specs(cfg, source)
        cameras = source.camera_keys if cfg.images else []
        height, width = _image_size(cameras, source)
        if any(s.mode == "kinematic" for s in specs) and cfg.mode == "resim" and source.episode(0).env_state is None:
            raise SourceError(
                "--action_only_fraction>0 copies the demo's observation.environment_state into the action-only "
                "episodes, and this source has none; record the demos with lerobot-orpa-sim-record or pass "
                "--action_only_fraction=0"
            )
        start = time.perf_counter()
        dataset = LeRobotDataset.create(
            cfg.repo_id,
            source.fps,
            features(source, cameras, _env_dim(cfg, source)),
            root=staging,
            robot_type=source.dataset.meta.robot_type,
            use_videos=bool(source.dataset.meta.video_keys),
        )
        jobs = (
            Job(
                spec=spec,
                task=task,
                reference=source.episode(spec.source_episode).action,
                object_pose=source.episode(spec.source_episode).object_pose,
                cameras=tuple(k.removeprefix(IMAGE_PREFIX) for k in cameras)
                if spec.mode == "resim" or cfg.object_shift
                else (),
                height=height,
                width=width,
                render_quality=cfg.render_quality,
                image_dir=scratch,
                replan=cfg.perceived_env_state,
                object_shift=cfg.object_shift,
            )
            for spec in specs
        )
        records = []
        try:  # finalize even on failure: lerobot's writer would otherwise flush into the staging folder once it is gone
            executions = ordered_map(run, jobs, cfg.num_workers, import_main=False)
            for spec, execution in tqdm(zip(specs, executions, strict=True), total=len(specs), desc="perturb"):
                episode = source.episode(spec.source_episode)
                write_episode(dataset, source, episode, spec, execution, cameras, task, cfg.perceived_env_state)
                records.append(
                    {
                        **spec.record(),
                        "task": task,
                        "perceived_env_state": cfg.perceived_env_state,
                        "object_shift": cfg.object_shift,
                        "source_repo_id": cfg.source.repo_id,
                        "source_episode_index": episode.index,
                        "source_seed": episode.record.get("seed"),
                        "object_pose": None if episode.object_pose is None else episode.object_pose.tolist(),
                    }
                )
        finally:
            dataset.finalize()
        write_records(staging, records)
    elapsed = time.perf_counter() - start
    print(
        f"wrote {len(specs)} corrective episodes to {root} in {elapsed:.1f} s ({len(specs) / elapsed:.2f} episodes/s)"
    )
    if cfg.push_to_hub:
        push(root, cfg.hub_repo_id or cfg.repo_id)
    return root
