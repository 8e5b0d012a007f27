"""The shared sim API: gym-aloha's tasks without globals, scripted demos, and end-effector perturbations."""

from lerobot_orpa.sim.aloha_sim import GRIP_OFFSET, AlohaSim
from lerobot_orpa.sim.scripted import EPISODE_STEPS, PHASES, EEPerturbation, replay, scripted_trajectory
from lerobot_orpa.sim.tasks import INSERTION, TASKS, TRANSFER_CUBE, sample_object_pose

__all__ = [
    "AlohaSim",
    "EEPerturbation",
    "EPISODE_STEPS",
    "GRIP_OFFSET",
    "INSERTION",
    "PHASES",
    "TASKS",
    "TRANSFER_CUBE",
    "replay",
    "sample_object_pose",
    "scripted_trajectory",
]
