"""gym-aloha's bimanual ALOHA as every layer sees it: two arms, 14-d joint vectors, and the grip point."""

from __future__ import annotations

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
