"""The simulator: gym-aloha's tasks in MuJoCo without globals, scripted demos, and end-effector perturbations.
The tasks as data (ids, poses, phases) are `lerobot_orpa.core.tasks`."""

from lerobot_orpa.sim.aloha_sim import AlohaSim
from lerobot_orpa.sim.scripted import EEPerturbation, replay, scripted_trajectory
from lerobot_orpa.sim.tasks import SimError

__all__ = ["AlohaSim", "EEPerturbation", "SimError", "replay", "scripted_trajectory"]
