"""All-or-nothing dataset writing, and pushing a finished dataset to the Hub.

A dataset is written inside a hidden temp folder beside its root and moved into place only when the
writer finishes without error: a failed or killed run never leaves a dataset at root that loads as if
whole (at most a hidden `.<name>.*.tmp` folder, which nothing loads).
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path

from lerobot.datasets import LeRobotDataset


@contextlib.contextmanager
def staged_root(root: Path, overwrite: bool):
    """Yield (dataset dir, scratch dir) beside root; the dataset replaces root when the block succeeds."""
    root = Path(root)
    if root.exists() and not overwrite:
        raise FileExistsError(f"--root={root} already exists; pass --overwrite=true to replace it or pick another --root")
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{root.name}.", suffix=".tmp", dir=root.parent))
    scratch = tmp / "scratch"
    scratch.mkdir()
    try:
        yield tmp / "dataset", scratch
        if root.exists():
            root.rename(tmp / "replaced")
        (tmp / "dataset").rename(root)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def push(root: Path, repo_id: str) -> None:
    """LeRobotDataset's own push; a failure says so and leaves the complete local dataset alone."""
    try:
        LeRobotDataset(repo_id, root=root).push_to_hub()
    except Exception as e:  # offline, no token, or a Hub error: the local dataset is complete either way
        raise RuntimeError(
            f"--push_to_hub=true failed for {repo_id!r} ({type(e).__name__}: {e}); the local dataset at {root} is "
            "complete and loadable; check the network / `huggingface-cli login` and push it later"
        ) from e
