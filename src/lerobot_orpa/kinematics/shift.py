"""A constant grip-point offset applied to a stream of actions, re-solved only when the arm has moved."""

from __future__ import annotations

import numpy as np

from lerobot_orpa.kinematics.errors import KinematicsError
from lerobot_orpa.kinematics.layout import ARM_JOINTS

# (position m, rotation rad, iterations): the right arm's solves stall 2-3 mm short of the default 0.1 mm on
# many demo poses, which would cost 40 ms a step; 3 mm on a 2-3 cm offset is enough.
SHIFT_TOLERANCES = (3e-3, 3e-2, 40)


class StreamShift:
    """The joint change that moves one arm's grip point by `offset` at each action of a stream.

    Each solve is AlohaKinematics.shift_joints from the action itself (never chained from the last solution,
    which lets forearm roll and wrist rotate drift apart near the wrist singularity). The change varies slowly
    with the arm's pose, so it is re-solved only once a joint of that arm has moved more than RESOLVE_RAD
    (ROTATION_RESOLVE_RAD if the offset turns the gripper) since the last solve; if a target is out of reach
    the last change is kept, so the offset stays smooth instead of jumping. Measured on the scripted cube demo
    of seed 100000 (right arm, 400 steps): a 2.5 cm `x` or 3 cm `y` offset stays within 1.7 mm with 70 solves
    instead of 400; a 0.3 rad yaw within 3.4 mm with 173.

    After the first solve the change moves toward each new one by at most MAX_RATE_RAD per step, as a
    velocity-limited servo would. Near the wrist singularity a turn has two solutions (forearm roll and wrist
    rotate ~3 rad apart) and solves from nearby actions land on either: a 0.16 rad `too_cw` of the right arm
    flipped between them on consecutive steps and MuJoCo's physics blew up (mjWARN_BADQACC).
    """

    RESOLVE_RAD = 0.03
    ROTATION_RESOLVE_RAD = 0.01
    MAX_RATE_RAD = 0.1

    def __init__(self, kinematics, arm: str, offset, resolve_rad: float | None = None):
        """resolve_rad: joint motion that triggers a new solve (default by offset kind); math.inf solves once,
        at the first action, and holds that joint change (act_ik's `fixed` joint offset)."""
        self.kinematics, self.arm = kinematics, arm
        self.offset = np.asarray(offset, dtype=np.float64)
        self._joints = ARM_JOINTS[arm]
        default = self.ROTATION_RESOLVE_RAD if np.any(self.offset[3:]) else self.RESOLVE_RAD
        self._resolve = default if resolve_rad is None else resolve_rad
        self._solved_for: np.ndarray | None = None
        self._delta = np.zeros(14)
        self._target = np.zeros(14)  # the latest solve's change, which _delta moves toward

    def delta(self, action) -> np.ndarray:
        """(14,) joint change for this action (zeros for the other arm and both grippers)."""
        action = np.asarray(action, dtype=np.float64)
        if self._solved_for is None or np.abs(action[self._joints] - self._solved_for[self._joints]).max() >= self._resolve:
            try:
                self._target = self.kinematics.shift_joints(action, self.arm, self.offset) - action
                if self._solved_for is None:
                    self._delta = self._target
            except KinematicsError:
                pass
            self._solved_for = action
        self._delta = self._delta + np.clip(self._target - self._delta, -self.MAX_RATE_RAD, self.MAX_RATE_RAD)
        return self._delta
