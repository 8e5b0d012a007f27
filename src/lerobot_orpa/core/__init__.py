"""The domain, in numpy alone: tasks (`tasks`), the robot's layout and grip point (`robot`), feedback words and
keys (`feedback`), faults (`fault`) and rotations (`rotation`). Every other layer imports it; it imports neither
lerobot, torch, MuJoCo nor gym-aloha, so a worker or a parser that needs only the domain loads none of them."""

from lerobot_orpa.core.fault import GOOD, Fault, FaultError
from lerobot_orpa.core.tasks import (
    ENV_STATE_DIM,
    EPISODE_STEPS,
    INSERTION,
    PHASES,
    TASKS,
    TRANSFER_CUBE,
    TaskError,
    check_task,
    sample_object_pose,
)

__all__ = [
    "ENV_STATE_DIM",
    "EPISODE_STEPS",
    "GOOD",
    "INSERTION",
    "PHASES",
    "TASKS",
    "TRANSFER_CUBE",
    "Fault",
    "FaultError",
    "TaskError",
    "check_task",
    "sample_object_pose",
]
