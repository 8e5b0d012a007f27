"""A demo LeRobotDataset read as whole episodes, checked for what a corrective dataset needs.

The perturb CLI works per episode (re-simulate it, or offset its actions), so this loads the low-dim
columns once as arrays and finds each episode's initial object pose: sim-record's per-episode record
(meta/orpa_episodes.jsonl, `object_pose`) first, else the first frame's observation.environment_state.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from lerobot_orpa.core.robot import JOINT_DIM
from lerobot_orpa.core.tasks import ENV_STATE_DIM, TASKS, check_task
from lerobot_orpa.errors import OrpaError

STATE = OBS_STATE
ENV_STATE = OBS_ENV_STATE
IMAGE_PREFIX = f"{OBS_IMAGES}."
EPISODE_RECORD = Path("meta") / "orpa_episodes.jsonl"
RUN_RECORD = Path("meta") / "orpa_sim_record.json"  # lerobot-orpa-sim-record's config and seeds
ACTION_DIM = JOINT_DIM


class SourceError(OrpaError, ValueError):
    """A source dataset that cannot be perturbed; the message names the flag and the fix."""


@dataclass
class SourceEpisode:
    index: int
    task: str  # the dataset's task string of the episode
    action: np.ndarray  # (T, 14)
    state: np.ndarray  # (T, 14)
    env_state: np.ndarray | None  # (T, d)
    object_pose: np.ndarray | None  # initial pose, for re-simulation
    from_index: int  # global frame index of the episode's first frame
    record: dict  # the source's per-episode record, {} if none


def read_records(root: Path) -> dict[int, dict]:
    path = Path(root) / EPISODE_RECORD
    if not path.exists():
        return {}
    records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {int(r["episode_index"]): r for r in records}


class DemoSource:
    """The episodes of --source.repo_id/--source.root, validated for --mode."""

    def __init__(self, repo_id: str, root: str | Path | None, mode: str, task: str | None = None):
        if root is not None and not Path(root).exists():
            raise SourceError(f"--source.root={root} does not exist; give the folder of a demo LeRobotDataset")
        try:
            self.dataset = LeRobotDataset(repo_id, root=root)
        except Exception as e:  # lerobot raises several kinds (missing files, Hub offline)
            raise SourceError(
                f"cannot load --source.repo_id={repo_id} --source.root={root}: {e}; "
                "give a local LeRobotDataset v3 folder (e.g. written by lerobot-orpa-sim-record)"
            ) from e
        features = self.dataset.features
        for key in (ACTION, STATE):
            if key not in features:
                raise SourceError(
                    f"the source dataset (--source.repo_id={repo_id}) has no {key!r} feature; "
                    "give an ALOHA demo dataset with 'action' and 'observation.state'"
                )
        for key in (ACTION, STATE):
            if tuple(features[key]["shape"]) != (ACTION_DIM,):
                raise SourceError(
                    f"the source's {key!r} has shape {tuple(features[key]['shape'])}; perturbation needs the "
                    f"{ACTION_DIM}-d ALOHA layout (6 joints + gripper per arm), so pick an ALOHA --source.repo_id"
                )
        self.fps = self.dataset.fps
        self.camera_keys = [k for k in features if k.startswith(IMAGE_PREFIX)]
        self.records = read_records(self.dataset.root)
        hf = self.dataset.hf_dataset.with_format("numpy")
        keys = [k for k in (ACTION, STATE, ENV_STATE) if k in features]
        table = self.dataset.hf_dataset.with_format("numpy", columns=keys)[:]  # one slice: not row by row
        self._columns = {k: np.asarray(table[k]) for k in keys}
        for key, column in self._columns.items():
            finite = np.isfinite(column).reshape(len(column), -1).all(axis=1)
            if not finite.all():
                i = int(np.argmin(finite))
                episode, frame = int(hf[i]["episode_index"]), int(hf[i]["frame_index"])
                raise SourceError(
                    f"source episode {episode} frame {frame} has a non-finite {key!r} ({column[i].tolist()}) in "
                    f"--source.repo_id={repo_id}; it would reach the corrective dataset; fix or drop that episode"
                )
        self.episodes_meta = self.dataset.meta.episodes
        self.task = self._infer_task(task)
        if mode == "resim":
            for i in range(self.num_episodes):
                if self.episode(i).object_pose is None:
                    raise SourceError(
                        f"--mode=resim needs each episode's initial object pose, but source episode {i} has "
                        f"no {EPISODE_RECORD} record with 'object_pose' and no {ENV_STATE!r}; record the demos "
                        "with lerobot-orpa-sim-record or use --mode=kinematic"
                    )
                if not np.isfinite(pose := self.episode(i).object_pose).all():
                    raise SourceError(
                        f"source episode {i} has a non-finite initial object pose {pose.tolist()} (its "
                        f"{EPISODE_RECORD} 'object_pose', else frame 0's {ENV_STATE}); --mode=resim cannot "
                        "re-simulate it; fix that record or drop the episode"
                    )

    @property
    def num_episodes(self) -> int:
        return len(self.episodes_meta)

    def _infer_task(self, task: str | None) -> str | None:
        if task is not None:
            return check_task(task)
        recorded = {r.get("task") for r in self.records.values()} - {None}
        if len(recorded) == 1 and (only := recorded.pop()) in TASKS:
            return only
        if ENV_STATE in self._columns:
            dim = self._columns[ENV_STATE].shape[1]
            matches = [t for t, d in ENV_STATE_DIM.items() if d == dim]
            if len(matches) == 1:
                return matches[0]
        return None

    def episode(self, i: int) -> SourceEpisode:
        meta = self.episodes_meta[i]
        lo, hi = int(meta["dataset_from_index"]), int(meta["dataset_to_index"])
        episode_index = int(meta["episode_index"])
        env = self._columns[ENV_STATE][lo:hi] if ENV_STATE in self._columns else None
        record = self.records.get(episode_index, {})
        pose = record.get("object_pose")
        if pose is None and env is not None:
            pose = env[0]
        return SourceEpisode(
            index=episode_index,
            task=meta["tasks"][0],
            action=self._columns[ACTION][lo:hi].astype(np.float64),
            state=self._columns[STATE][lo:hi],
            env_state=env,
            object_pose=None if pose is None else np.asarray(pose, dtype=np.float64),
            from_index=lo,
            record=record,
        )

    def images(self, episode: SourceEpisode, t: int) -> dict[str, np.ndarray]:
        """The source's camera frames at step t of an episode, HxWx3 uint8."""
        item = self.dataset[episode.from_index + t]
        return {k: (item[k].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8) for k in self.camera_keys}
