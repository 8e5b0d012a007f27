"""The two gym-aloha tasks as data: ids, object poses and their sampling ranges, phases, episode length.

Pose sampling takes an explicit numpy Generator (gym-aloha's own sampler is unseeded in its mocap task and goes
through a global BOX_POSE), so the same seed always gives the same episode.
"""

from __future__ import annotations

import numpy as np

from lerobot_orpa.core.rotation import IDENTITY
from lerobot_orpa.errors import ConfigError, OrpaError

TRANSFER_CUBE = "AlohaTransferCube-v0"
INSERTION = "AlohaInsertion-v0"
TASKS = (TRANSFER_CUBE, INSERTION)
FPS = 50  # gym-aloha's control step is 20 ms
EPISODE_STEPS = 400
# environment_state: the cube (xyz + quaternion wxyz), or the peg then the socket.
ENV_STATE_DIM = {TRANSFER_CUBE: 7, INSERTION: 14}
# gym-aloha's sampling ranges (gym_aloha.utils.sample_box_pose / sample_insertion_pose): x, y, z (low, high).
SAMPLING_RANGES = {
    "cube": ((0.0, 0.2), (0.4, 0.6), (0.05, 0.05)),
    "peg": ((0.1, 0.2), (0.4, 0.6), (0.05, 0.05)),
    "socket": ((-0.2, -0.1), (0.4, 0.6), (0.05, 0.05)),
}
# Named phases of the scripted demos and their first step: a perturbation can start in a named phase.
PHASES: dict[str, list[tuple[str, int]]] = {
    TRANSFER_CUBE: [
        ("approach", 0),
        ("descend", 90),
        ("grasp", 130),
        ("lift", 160),
        ("meet", 200),
        ("handover", 260),
        ("retreat", 320),
    ],
    INSERTION: [
        ("approach", 0),
        ("descend", 90),
        ("grasp", 130),
        ("lift", 160),
        ("meet", 200),
        ("insert", 270),
        ("hold", 340),
    ],
}
START = "start"  # the phase name for step 0 of any task


class TaskError(OrpaError, ValueError):
    """A pose or phase that does not fit its task; the message names the value and the fix."""


def check_task(task: str, flag: str = "task") -> str:
    """`task` if it is a gym-aloha task id, else a ConfigError naming `--<flag>`."""
    if task not in TASKS:
        raise ConfigError(f"--{flag}={task!r} is an unknown task; use one of {list(TASKS)}")
    return task


def arm_object(task: str, arm: str) -> str:
    """The object an arm grasps: the cube (both arms, in turn), or the peg (right) / socket (left)."""
    if check_task(task) == INSERTION:
        return "peg" if arm == "right" else "socket"
    return "cube"


def object_slice(task: str, arm: str) -> slice:
    """Where the arm's object lies in environment_state."""
    return slice(7, 14) if arm_object(task, arm) == "socket" else slice(0, 7)


def object_range(task: str, arm: str) -> np.ndarray:
    """(3, 2) low/high of the demos' sampling range for the arm's object."""
    return np.asarray(SAMPLING_RANGES[arm_object(task, arm)], dtype=np.float64)


def _sample(rng: np.random.Generator, name: str) -> np.ndarray:
    lo, hi = np.asarray(SAMPLING_RANGES[name], dtype=np.float64).T
    return np.concatenate([rng.uniform(lo, hi), IDENTITY])


def sample_object_pose(task: str, rng: np.random.Generator) -> np.ndarray:
    """Initial object pose(s) in gym-aloha's ranges: (7,) cube, or (14,) peg then socket."""
    if check_task(task) == TRANSFER_CUBE:
        return _sample(rng, "cube")
    return np.concatenate([_sample(rng, "peg"), _sample(rng, "socket")])


def check_object_pose(task: str, object_pose) -> np.ndarray:
    pose = np.asarray(object_pose, dtype=np.float64).reshape(-1)
    if pose.shape != (ENV_STATE_DIM[check_task(task)],):
        raise TaskError(
            f"object_pose for {task} has {pose.shape[0]} values; give {ENV_STATE_DIM[task]} "
            "(xyz + quaternion wxyz per object)"
        )
    return pose


def phase_step(task: str | None, phase: str) -> int:
    """The first step of a named phase (`start` is step 0 of any task)."""
    if phase == START:
        return 0
    if task is None:
        raise TaskError(
            f"--start_phase={phase!r} needs the sim task to look up its phases, and it could not be inferred "
            "from the source; pass --task or use --start_phase=start"
        )
    phases = dict(PHASES[check_task(task)])
    if phase not in phases:
        raise TaskError(f"unknown --start_phase={phase!r} for {task}; use 'start' or one of {list(phases)}")
    return phases[phase]
