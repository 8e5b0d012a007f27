"""Writing a corrective LeRobotDataset: its features and its frames.

A frame pairs the (perturbed) observation at t with the reference action at t, the perturbed action chunk
starting at t, and the episode's feedback label. Every frame of a perturbed episode carries its feedback,
also before the perturbation starts: the label says what went wrong in this episode, and the residual
target (reference - perturbed) is zero there anyway. `good` episodes have perturbed == reference.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_orpa.data.execution import Execution
from lerobot_orpa.data.perturbation import EpisodeSpec, action_chunks, perceived
from lerobot_orpa.data.source import (
    ACTION,
    ENV_STATE,
    EPISODE_RECORD,
    IMAGE_PREFIX,
    STATE,
    DemoSource,
    SourceEpisode,
)
from lerobot_orpa.feedback import DATASET_FEATURES, PERTURBED_ACTION


def features(source: DemoSource, chunk_size: int, cameras: list[str], env_dim: int | None) -> dict:
    src = source.dataset.features
    out = {key: _plain(src[key]) for key in (STATE, ACTION)}
    if env_dim is not None:
        out[ENV_STATE] = _plain(src[ENV_STATE]) if ENV_STATE in src else {
            "dtype": "float32", "shape": (env_dim,), "names": None
        }
    for key in cameras:
        out[key] = _plain(src[key])
    out.update(DATASET_FEATURES)
    out[PERTURBED_ACTION] = {"dtype": "float32", "shape": (chunk_size, 14), "names": None}
    return out


def _plain(feature: dict) -> dict:
    return {"dtype": feature["dtype"], "shape": tuple(feature["shape"]), "names": feature.get("names")}


def camera_size(source: DemoSource, key: str) -> tuple[int, int]:
    """(height, width) of a source camera feature."""
    feature = source.dataset.features[key]
    names = feature.get("names") or ["height", "width", "channels"]
    shape = dict(zip(names, feature["shape"], strict=True))
    return int(shape["height"]), int(shape["width"])


def write_episode(dataset, source: DemoSource, episode: SourceEpisode, spec: EpisodeSpec, execution: Execution,
                  chunk_size: int, cameras: list[str], task: str | None, perceived_env_state: bool) -> None:
    chunks = action_chunks(execution.perturbed.astype(np.float32), chunk_size)
    target = episode.action if execution.target is None else execution.target
    label = spec.feedback().as_frame()
    resim = execution.state is not None
    state = execution.state if resim else episode.state
    env = execution.env_state if resim else episode.env_state
    if resim and perceived_env_state and not spec.good:
        env = perceived(env, task, spec).astype(np.float32)
    images = {IMAGE_PREFIX + cam: np.load(path, mmap_mode="r") for cam, path in execution.image_files.items()}
    for t in range(len(episode.action)):
        frame = {
            STATE: np.asarray(state[t], np.float32),
            ACTION: target[t].astype(np.float32),
            PERTURBED_ACTION: chunks[t],
            **label,
            "task": episode.task,
        }
        if ENV_STATE in dataset.features:
            frame[ENV_STATE] = np.asarray(env[t], np.float32)
        if cameras:
            frame.update({key: np.asarray(images[key][t]) for key in cameras} if resim else source.images(episode, t))
        dataset.add_frame(frame)
    dataset.save_episode()
    for path in execution.image_files.values():
        Path(path).unlink()


def write_records(root: Path, records: list[dict]) -> None:
    """meta/orpa_episodes.jsonl: per corrective episode its spec and where it came from."""
    path = Path(root) / EPISODE_RECORD
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
