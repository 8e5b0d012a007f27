"""gym-aloha's 14-d vector <-> the MJCF's joint positions.

observation.state and action share one layout: per arm 6 joint angles then the gripper as a normalized
finger opening (0 closed, 1 open). The MJCF has per arm 6 hinges then two mirrored finger slides.
Keeping the map in one place stops the arm slices and the gripper scaling drifting between modules.
"""

from __future__ import annotations

import numpy as np
from gym_aloha.constants import normalize_puppet_gripper_position, unnormalize_puppet_gripper_position

from lerobot_orpa.core.robot import ARM_JOINTS, ARMS, GRIPPER, JOINT_DIM
from lerobot_orpa.kinematics.errors import KinematicsError


def check_arm(arm: str) -> str:
    if arm not in ARMS:
        raise KinematicsError(f"unknown arm {arm!r}; use 'left' or 'right'")
    return arm


def check_vector(vec, name: str = "qpos14") -> np.ndarray:
    vec = np.asarray(vec, dtype=np.float64)
    if vec.shape != (JOINT_DIM,):
        raise KinematicsError(
            f"{name} has shape {vec.shape}; give the {JOINT_DIM}-d gym-aloha vector "
            "(6 joints + normalized gripper per arm, left then right)"
        )
    if not np.isfinite(vec).all():
        raise KinematicsError(f"{name} has non-finite values {vec.tolist()}; give finite joint positions")
    return vec


def to_mjcf_qpos(vec14) -> np.ndarray:
    """(16,) arm qpos of gym-aloha's bimanual MJCF (objects excluded) for a 14-d vector."""
    vec = check_vector(vec14)
    out = []
    for arm in ARMS:
        finger = unnormalize_puppet_gripper_position(vec[GRIPPER[arm]])
        out.extend([*vec[ARM_JOINTS[arm]], finger, -finger])
    return np.asarray(out)


def from_mjcf_qpos(qpos) -> np.ndarray:
    """The 14-d vector for the MJCF's qpos (its first 16 entries are the arms)."""
    qpos = np.asarray(qpos, dtype=np.float64)
    if qpos.ndim != 1 or qpos.shape[0] < 16:
        raise KinematicsError(f"MJCF qpos has shape {qpos.shape}; give at least the 16 arm entries")
    left, right = qpos[:8], qpos[8:16]
    return np.concatenate(
        [
            left[:6],
            [normalize_puppet_gripper_position(left[6])],
            right[:6],
            [normalize_puppet_gripper_position(right[6])],
        ]
    )
