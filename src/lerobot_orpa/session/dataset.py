"""The dataset a recording session (lerobot-orpa-record, lerobot-orpa-rollout) writes.

It is the LeRobotDataset lerobot-record / lerobot-rollout create from --dataset.*, plus our columns
(session/frames.py), written in a staging folder (data/staging.py) and moved to --dataset.root only when
the session ends normally with an episode saved: a killed session leaves no dataset there, and a failed
one keeps the episodes it saved in a folder the log names.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.datasets import LeRobotDataset
from lerobot.utils.constants import HF_LEROBOT_HOME

from lerobot_orpa.data.staging import saved_episodes, staged_root
from lerobot_orpa.errors import OrpaError
from lerobot_orpa.session.frames import session_features


class SessionError(OrpaError, RuntimeError):
    """A session that ended without a dataset to write."""


def session_dataset(ds: DatasetRecordConfig, features: dict, robot, root: Path, **kwargs) -> LeRobotDataset:
    """lerobot's LeRobotDataset.create call from --dataset.* (kwargs: what one CLI adds), with our columns."""
    return LeRobotDataset.create(
        ds.repo_id,
        ds.fps,
        root=root,
        robot_type=robot.name,
        features=session_features(features, robot),
        use_videos=ds.video,
        image_writer_processes=ds.num_image_writer_processes,
        image_writer_threads=ds.num_image_writer_threads_per_camera * len(getattr(robot, "cameras", {})),
        batch_encoding_size=ds.video_encoding_batch_size,
        rgb_encoder=ds.rgb_encoder,
        depth_encoder=ds.depth_encoder,
        encoder_threads=ds.encoder_threads,
        streaming_encoding=ds.streaming_encoding,
        encoder_queue_maxsize=ds.encoder_queue_maxsize,
        **kwargs,
    )


def dataset_root(ds: DatasetRecordConfig) -> Path:
    """--dataset.root, or lerobot's default for --dataset.repo_id."""
    return Path(ds.root) if ds.root is not None else HF_LEROBOT_HOME / ds.repo_id


@contextlib.contextmanager
def session_root(ds: DatasetRecordConfig) -> Iterator[Path]:
    """The folder the session writes its dataset in, moved to dataset_root(ds) when the block ends normally;
    an existing root is never replaced (lerobot's --resume is refused)."""
    with staged_root(dataset_root(ds), None, "--dataset.root", keep_failed=True) as (staging, _):
        yield staging
        if not saved_episodes(staging):
            raise SessionError("no episode was saved (stopped before the first one ended); nothing was written")
