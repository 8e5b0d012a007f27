"""What the oracle tools read that no policy sees: an aloha_orpa episode's action_offset fault and its exact undo
(from tests/factories.py, which the tests share), the grip error its operator sees, and act_orpa's base action
under the residual.

Research code, not the package's API: it reads the objects' private state from outside
(AlohaOrpaGymEnv._execute, ._sim and ._t; ActionOffset._shift; ActOrpaPolicy._chunk and ._step), so a change to
those classes can break it without any test of the package noticing.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from factories import cancel, fault_of  # noqa: E402  (the fault and its exact undo, shared with the tests)

__all__ = ["base_action", "cancel", "fault_of", "grip_error"]


def grip_error(env) -> np.ndarray | None:
    """What the operator sees now: the faulty arm's pose error against the reference (None under `none`)."""
    return env.operator.error(env._t, *env._sim.gripper_pose(env.episode.fault.arm))


def base_action(policy):
    """act_orpa's frozen base's own (normalized) action for the step select_action last returned, before the
    residual: the step's entry of the chunk the policy keeps (its ensembled action on an ensembling base)."""
    return policy._chunk[:, policy._step - 1]
