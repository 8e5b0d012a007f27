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

    A translation is solved by AlohaKinematics.shift_joints from the action itself (never chained from the
    last solution: with the orientation free, forearm roll and wrist rotate drift apart near the wrist
    singularity). The change varies slowly with the arm's pose, so it is re-solved only once a joint of that
    arm has moved more than RESOLVE_RAD (ROTATION_RESOLVE_RAD if the offset turns the gripper) since the last
    solve; if a target is out of reach the last change is kept, so the offset stays smooth instead of jumping
    (an unreachable first target leaves it zero and is kept in `first_error`). Measured on the scripted cube
    demo of seed 100000 (right arm, 400 steps): a 2.5 cm `x` or 3 cm `y` offset stays within 1.7 mm with 70
    solves instead of 400; a 0.3 rad yaw within 6.4 mm with 173 (solved fresh, crossing between the wrist
    branches at the rate limit below: 158 mm).

    A turn is solved differently: a full pose has a few isolated solutions, and near the wrist singularity
    solves from the action itself land on either of two (forearm roll and wrist rotate ~3 rad apart), so each
    solve after the first starts from the last solution and follows one of them through the motion. Solved
    fresh, a 0.16 rad `too_cw` of the right arm flipped between them on consecutive steps and MuJoCo's
    physics blew up (mjWARN_BADQACC); a correction and the fault it undoes, each a StreamShift, crossed
    over at different steps and missed each other by up to 13 cm (docs/env.md).
    After the first solve the change moves toward each new one by at most MAX_RATE_RAD per step, as a
    velocity-limited servo would, so a jump that remains (a solve held at a joint limit) stays a motion.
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
        self._turns = bool(np.any(self.offset[3:]))
        default = self.ROTATION_RESOLVE_RAD if self._turns else self.RESOLVE_RAD
        self._resolve = default if resolve_rad is None else resolve_rad
        self._solved_for: np.ndarray | None = None
        self._delta = np.zeros(14)
        self._target = np.zeros(14)
        self.first_error: KinematicsError | None = None

    @property
    def target(self) -> np.ndarray:
        """The latest solve's change, which delta() moves toward."""
        return self._target.copy()

    @property
    def applied(self) -> np.ndarray:
        """The change the last delta() returned (zeros before the first)."""
        return self._delta.copy()

    def delta(self, action, solved=None) -> np.ndarray:
        """(14,) joint change for this action (zeros for the other arm and both grippers).

        solved: a translation's shift_joints(action) when the caller has it already
        (AlohaKinematics.shift_many solves many frames together); used only where this stream solves."""
        action = np.asarray(action, dtype=np.float64)
        if (
            self._solved_for is None
            or np.abs(action[self._joints] - self._solved_for[self._joints]).max() >= self._resolve
        ):
            try:
                if solved is None and self._turns and self._solved_for is not None:
                    solved = self.kinematics.offset_joints(action, self.arm, self.offset, initial=action + self._target)
                elif solved is None:
                    solved = self.kinematics.shift_joints(action, self.arm, self.offset)
                self._target = solved - action
                if self._solved_for is None:
                    self._delta = self._target
            except KinematicsError as error:
                if self._solved_for is None:
                    self.first_error = error  # nothing to keep yet: the change stays zero until a solve works
            self._solved_for = action
        self._delta = self._delta + np.clip(self._target - self._delta, -self.MAX_RATE_RAD, self.MAX_RATE_RAD)
        return self._delta
