"""What counts as a finished stage output: the same tests the next stage relies on, cheap enough to run on every
start."""

from __future__ import annotations

import json
from pathlib import Path

from lerobot.datasets.lerobot_dataset import LeRobotDataset

CHECKPOINT_FILES = ("config.json", "model.safetensors")


def dataset_problem(root: Path, repo_id: str) -> str | None:
    """None when root is a LeRobotDataset that loads (meta/info.json present), else why not."""
    if not (root / "meta" / "info.json").is_file():
        return f"{root} has no meta/info.json"
    try:
        dataset = LeRobotDataset(repo_id, root=root, video_backend="pyav")  # no decoding; skips torchcodec's probe
    except Exception as e:  # noqa: BLE001  (a truncated or foreign folder: any error means "not complete")
        return f"{root} does not load as a LeRobotDataset ({type(e).__name__}: {e})"
    if dataset.num_episodes < 1:
        return f"{root} holds no episodes"
    return None


def checkpoint_problem(path: Path, steps: int | None = None) -> str | None:
    """None when path is a saved lerobot policy (and, given steps, lerobot-train's checkpoint at that step)."""
    missing = [f for f in CHECKPOINT_FILES if not (path / f).is_file()]
    if missing:
        return f"{path} has no {', '.join(missing)}"
    if steps is None:
        return None
    step_file = path.parent / "training_state" / "training_step.json"
    if not step_file.is_file():
        return f"{step_file} is missing"
    step = json.loads(step_file.read_text())["step"]
    if step != steps:
        return f"{path} is the checkpoint of step {step}, not of step {steps}"
    return None


def results_problem(path: Path) -> str | None:
    """None when path is a results.json in docs/CONVENTIONS.md's format with at least one row."""
    if not path.is_file():
        return f"{path} is missing"
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        return f"{path} is not JSON ({e})"
    if not isinstance(data, dict) or not data.get("rows"):
        return f"{path} has no rows"
    return None
