"""gym-aloha's bimanual ALOHA as every layer sees it: two arms, 14-d joint vectors, and the grip point."""

from __future__ import annotations

import numpy as np

ARMS = ("left", "right")
# Per arm, in gym-aloha's qpos order, as lerobot's aloha datasets name them; the gripper is a normalized finger
# opening (0 closed, 1 open). observation.state and action share this 14-d layout.
JOINTS = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate", "gripper")
JOINT_DIM = 2 * len(JOINTS)
MOTORS = tuple(f"{arm}_{joint}" for arm in ARMS for joint in JOINTS)
# Indices into the 14-d vector.
ARM_JOINTS = {"left": slice(0, 6), "right": slice(7, 13)}
GRIPPER = {"left": 6, "right": 13}
# The grip point in each gripper_link frame: on the gripper axis between the finger pads, 2.4 cm short of the
# fingertips (the finger meshes span x = 0.064..0.154 there). The sim's grip pose, the planner and the IK use it.
GRIP_POINT = (0.13, 0.0, 0.0)

# An arm counts as off its command when its joints' summed gap to the last command is at least this many times the
# other arm's and this large (rad). At the operator's first word under cube transfer's action_offset the faulty
# arm's gap is 0.10-0.27 rad and the other's 0.04-0.10 (p5-p95), the first over the second by 1.45 or more in 95
# of 100 episodes (tools/unnamed_arm.py; docs/design.md, "A word that names no arm").
OFF_COMMAND_RATIO = 1.5
OFF_COMMAND_MIN = 0.05


def arm_off_command(state, command) -> str | None:
    """The arm whose joints sit off the position last commanded to them, where an execution error shows (a
    position-controlled arm otherwise follows its command to within its lag); None when neither clearly does.
    state: the joints now, command: the action sent the step before (both 14-d, joint units)."""
    state, command = np.asarray(state, dtype=np.float64), np.asarray(command, dtype=np.float64)
    gap = {arm: float(np.abs(state[j] - command[j]).sum()) for arm, j in ARM_JOINTS.items()}
    (_, low_gap), (high, high_gap) = sorted(gap.items(), key=lambda kv: kv[1])
    return high if high_gap >= OFF_COMMAND_MIN and high_gap >= OFF_COMMAND_RATIO * low_gap else None
