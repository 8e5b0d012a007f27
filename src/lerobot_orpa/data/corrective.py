"""Writing a corrective LeRobotDataset: its features and its frames.

A frame pairs the (perturbed) observation at t with the reference action at t, the perturbed action at t,
and the episode's feedback label. Both actions are one (14,) row a frame: a trainer builds their chunks with
lerobot's delta-timestamp window over the episode (act_orpa reads `observation.perturbed_action` so), which
keeps a sample as cheap to load as a demo's and the columns plain enough for lerobot's aggregate_datasets.
Every frame of a perturbed episode carries its feedback, also before the perturbation starts: the label says
what went wrong in this episode, and the residual target (reference - perturbed) is zero there anyway. `good`
episodes have perturbed == reference.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from datasets.features.features import require_storage_embed
from lerobot.datasets import dataset_writer

from lerobot_orpa.core.feedback import DATASET_FEATURES, PERTURBED_ACTION
from lerobot_orpa.data.execution import Execution
from lerobot_orpa.data.perturbation import EpisodeSpec, perceived
from lerobot_orpa.data.source import (
    ACTION,
    ENV_STATE,
    EPISODE_RECORD,
    IMAGE_PREFIX,
    STATE,
    DemoSource,
    SourceEpisode,
)


def features(source: DemoSource, cameras: list[str], env_dim: int | None) -> dict:
    src = source.dataset.features
    out = {key: _plain(src[key]) for key in (STATE, ACTION)}
    if env_dim is not None:
        out[ENV_STATE] = (
            _plain(src[ENV_STATE]) if ENV_STATE in src else {"dtype": "float32", "shape": (env_dim,), "names": None}
        )
    for key in cameras:
        out[key] = _plain(src[key])
    out.update(DATASET_FEATURES)
    out[PERTURBED_ACTION] = {"dtype": "float32", "shape": (14,), "names": None}
    return out


def _plain(feature: dict) -> dict:
    return {"dtype": feature["dtype"], "shape": tuple(feature["shape"]), "names": feature.get("names")}


def camera_size(source: DemoSource, key: str) -> tuple[int, int]:
    """(height, width) of a source camera feature."""
    feature = source.dataset.features[key]
    names = feature.get("names") or ["height", "width", "channels"]
    shape = dict(zip(names, feature["shape"], strict=True))
    return int(shape["height"]), int(shape["width"])


def write_episode(
    dataset,
    source: DemoSource,
    episode: SourceEpisode,
    spec: EpisodeSpec,
    execution: Execution,
    cameras: list[str],
    task: str | None,
    perceived_env_state: bool,
) -> None:
    """One corrective episode through lerobot's writer: frame by frame (add_frame) where cameras need their
    images staged, else the whole episode at once (save_episode's episode_data, lerobot's own buffer layout),
    which spares 400 per-frame calls."""
    n = len(episode.action)
    resim = execution.state is not None
    env = execution.env_state if resim else episode.env_state
    if perceived_env_state and not spec.fault.good:
        # Action-only episodes too: the arm once corrected (the demo's states) while the perception stays off.
        env = perceived(env, task, spec)
    columns = {
        STATE: np.asarray(execution.state if resim else episode.state, np.float32),
        ACTION: np.asarray(episode.action if execution.target is None else execution.target, np.float32),
        PERTURBED_ACTION: np.asarray(execution.perturbed, np.float32),
        **{key: np.repeat(value[None], n, axis=0) for key, value in spec.fault.feedback().as_frame().items()},
    }
    if ENV_STATE in dataset.features:
        columns[ENV_STATE] = np.asarray(env, np.float32)
    with _embed_only_media():
        if cameras:
            images = {IMAGE_PREFIX + cam: np.load(path, mmap_mode="r") for cam, path in execution.image_files.items()}
            for t in range(n):
                frame = {key: value[t] for key, value in columns.items()}
                frame.update({k: np.asarray(images[k][t]) for k in cameras} if resim else source.images(episode, t))
                dataset.add_frame({**frame, "task": episode.task})
            dataset.save_episode()
        else:
            dataset.save_episode(
                episode_data={
                    **columns,
                    "size": n,
                    "task": [episode.task] * n,
                    "episode_index": dataset.meta.total_episodes,
                    "frame_index": np.arange(n),
                    "timestamp": np.arange(n) / dataset.fps,
                    "index": [],
                    "task_index": [],
                }
            )
    for path in execution.image_files.values():
        Path(path).unlink()


@contextmanager
def _embed_only_media():
    """lerobot's save_episode embeds image bytes with a per-frame datasets.map (about 3 ms a frame, most of
    a state-tier episode's writing) even when no column holds images, where that map returns its input
    unchanged; within this block it runs only for datasets with a column to embed."""
    embed = dataset_writer.embed_images

    def embed_media(ep_dataset):
        if any(require_storage_embed(f) for f in ep_dataset.features.values()):
            return embed(ep_dataset)
        return ep_dataset

    dataset_writer.embed_images = embed_media
    try:
        yield
    finally:
        dataset_writer.embed_images = embed


def write_records(root: Path, records: list[dict]) -> None:
    """meta/orpa_episodes.jsonl: per corrective episode its spec and where it came from."""
    path = Path(root) / EPISODE_RECORD
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
