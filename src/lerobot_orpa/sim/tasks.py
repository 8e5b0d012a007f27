"""The two gym-aloha tasks: their MJCF files, object-pose sampling and success checks.

Pose sampling takes an explicit numpy Generator (gym-aloha's own sampler is unseeded in its mocap task
and goes through a global BOX_POSE), so the same seed always gives the same episode.
"""

from __future__ import annotations

import numpy as np
from gym_aloha.constants import ASSETS_DIR
from gym_aloha.tasks.sim import InsertionTask, TransferCubeTask

TRANSFER_CUBE = "AlohaTransferCube-v0"
INSERTION = "AlohaInsertion-v0"
TASKS = (TRANSFER_CUBE, INSERTION)

# task -> (joint-control MJCF, mocap (end-effector) MJCF)
ASSETS = {
    TRANSFER_CUBE: (
        ASSETS_DIR / "bimanual_viperx_transfer_cube.xml",
        ASSETS_DIR / "bimanual_viperx_end_effector_transfer_cube.xml",
    ),
    INSERTION: (
        ASSETS_DIR / "bimanual_viperx_insertion.xml",
        ASSETS_DIR / "bimanual_viperx_end_effector_insertion.xml",
    ),
}
# Object pose dimension (environment_state): cube xyz+wxyz, or peg then socket.
ENV_STATE_DIM = {TRANSFER_CUBE: 7, INSERTION: 14}

# gym-aloha's sampling ranges (gym_aloha.utils.sample_box_pose / sample_insertion_pose), x, y, z.
_RANGES = {
    "cube": ((0.0, 0.2), (0.4, 0.6), (0.05, 0.05)),
    "peg": ((0.1, 0.2), (0.4, 0.6), (0.05, 0.05)),
    "socket": ((-0.2, -0.1), (0.4, 0.6), (0.05, 0.05)),
}
_IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])

# gym-aloha's joint task classes; their action, qpos and reward code only reads `physics`, so reusing
# them keeps our conventions and success identical to theirs (their initialize_episode is not used).
_GYM_TASK = {TRANSFER_CUBE: TransferCubeTask, INSERTION: InsertionTask}
_REWARD_TASK = {name: cls() for name, cls in _GYM_TASK.items()}


def gym_task(task: str):
    """A gym-aloha joint task object for its before_step/get_qpos/get_reward code."""
    return _GYM_TASK[check_task(task)]()


def check_task(task: str, flag: str = "task") -> str:
    if task not in TASKS:
        raise ValueError(f"unknown {flag} {task!r}; use one of {list(TASKS)}")
    return task


def _sample(rng: np.random.Generator, name: str) -> np.ndarray:
    lo, hi = np.asarray(_RANGES[name], dtype=np.float64).T
    return np.concatenate([rng.uniform(lo, hi), _IDENTITY_QUAT])


def sample_object_pose(task: str, rng: np.random.Generator) -> np.ndarray:
    """Initial object pose(s) in gym-aloha's ranges: (7,) cube, or (14,) peg then socket."""
    check_task(task)
    if task == TRANSFER_CUBE:
        return _sample(rng, "cube")
    return np.concatenate([_sample(rng, "peg"), _sample(rng, "socket")])


def check_object_pose(task: str, object_pose) -> np.ndarray:
    pose = np.asarray(object_pose, dtype=np.float64).reshape(-1)
    if pose.shape != (ENV_STATE_DIM[task],):
        raise ValueError(
            f"object_pose for {task} has {pose.shape[0]} values; give {ENV_STATE_DIM[task]} "
            "(xyz + quaternion wxyz per object)"
        )
    return pose


def reward(task: str, physics) -> int:
    """gym-aloha's staged reward (0..4) for the current contacts."""
    return int(_REWARD_TASK[task].get_reward(physics))


def contact_pairs(physics) -> set[tuple[str, str]]:
    """Geom-name pairs in contact, both orders."""
    pairs = set()
    for c in physics.data.contact[: physics.data.ncon]:
        a = physics.model.id2name(c.geom1, "geom")
        b = physics.model.id2name(c.geom2, "geom")
        pairs.update({(a, b), (b, a)})
    return pairs


def cube_held_by_left(physics) -> bool:
    """Stricter than gym-aloha's reward 4: both left fingers touch the cube, the right gripper and table don't."""
    pairs = contact_pairs(physics)
    left = all(("red_box", f"vx300s_left/10_{f}_gripper_finger") in pairs for f in ("left", "right"))
    right = any(("red_box", f"vx300s_right/10_{f}_gripper_finger") in pairs for f in ("left", "right"))
    return left and not right and ("red_box", "table") not in pairs
