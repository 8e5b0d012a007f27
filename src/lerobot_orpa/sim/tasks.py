"""The two gym-aloha tasks in MuJoCo: their MJCF files, rewards and contacts (the tasks as data: core.tasks)."""

from __future__ import annotations

from gym_aloha.constants import ASSETS_DIR
from gym_aloha.tasks.sim import InsertionTask, TransferCubeTask

from lerobot_orpa.core.tasks import INSERTION, TRANSFER_CUBE, check_task
from lerobot_orpa.errors import OrpaError


class SimError(OrpaError, ValueError):
    """A simulator call that cannot run (an unknown arm or camera, a misshaped action); the message names the fix."""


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

# gym-aloha's joint task classes; their action, qpos and reward code only reads `physics`, so reusing
# them keeps our conventions and success identical to theirs (their initialize_episode is not used).
_GYM_TASK = {TRANSFER_CUBE: TransferCubeTask, INSERTION: InsertionTask}
_REWARD_TASK = {name: cls() for name, cls in _GYM_TASK.items()}


def gym_task(task: str):
    """A gym-aloha joint task object for its before_step/get_qpos/get_reward code."""
    return _GYM_TASK[check_task(task)]()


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
