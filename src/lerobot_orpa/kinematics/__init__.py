"""ALOHA arm kinematics (mink on gym-aloha's MJCF): grip-point FK, IK, Cartesian offsets in joint space."""

from lerobot_orpa.kinematics.aloha import AlohaKinematics
from lerobot_orpa.kinematics.errors import KinematicsError
from lerobot_orpa.kinematics.layout import ARM_JOINTS, GRIPPER, from_mjcf_qpos, to_mjcf_qpos

__all__ = [
    "ARM_JOINTS",
    "GRIPPER",
    "AlohaKinematics",
    "KinematicsError",
    "from_mjcf_qpos",
    "to_mjcf_qpos",
]
