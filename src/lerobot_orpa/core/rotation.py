"""Rotations as unit quaternions (w, x, y, z) in numpy: the one set the planner, the faults and the IK use.

Feedback vectors turn about the world axes: roll about x, then pitch about y, then yaw about z, so
R = Rz(dyaw) Ry(dpitch) Rx(droll). The products are written in MuJoCo's and mink's term order, so they give the
same bits as `mujoco.mju_mulQuat` and `mink.SO3` (tests/test_core.py).
"""

from __future__ import annotations

import numpy as np

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def quat_mul(a, b) -> np.ndarray:
    """The Hamilton product a * b (b applied first)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return np.array(
        [
            a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
        ]
    )


def axis_angle(axis, angle: float) -> np.ndarray:
    """The turn by `angle` radians about a unit `axis`."""
    half = 0.5 * float(angle)
    return np.concatenate([[np.cos(half)], np.asarray(axis, dtype=np.float64) * np.sin(half)])


def exp(rotvec) -> np.ndarray:
    """The turn by the rotation vector's length about its direction (the identity below 1e-15 rad)."""
    rotvec = np.asarray(rotvec, dtype=np.float64)
    angle = float(np.sqrt(rotvec[0] * rotvec[0] + rotvec[1] * rotvec[1] + rotvec[2] * rotvec[2]))
    if angle < 1e-15:
        return IDENTITY.copy()
    return axis_angle(rotvec * (1.0 / angle), angle)


def from_rpy(droll: float, dpitch: float, dyaw: float) -> np.ndarray:
    """The world-frame turn Rz(dyaw) Ry(dpitch) Rx(droll) of a feedback vector's rotation part."""
    return quat_mul(quat_mul(exp((0.0, 0.0, dyaw)), exp((0.0, dpitch, 0.0))), exp((droll, 0.0, 0.0)))


def rotate(quat, drpy) -> np.ndarray:
    """`quat` turned about the world axes by drpy = (droll, dpitch, dyaw)."""
    return quat_mul(from_rpy(*drpy), quat)


def to_matrix(quat) -> np.ndarray:
    """(3, 3) rotation matrix of a unit quaternion."""
    w, x, y, z = np.asarray(quat, dtype=np.float64)
    return np.array(
        [
            [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
        ]
    )


def slerp(q0, q1, s: float) -> np.ndarray:
    """The unit quaternion a share `s` of the shortest way from q0 to q1."""
    q0, q1 = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    dot = float(np.dot(q0, q1))
    if dot < 0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + s * (q1 - q0)
    else:
        theta = np.arccos(dot)
        q = (np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta)
    return q / np.linalg.norm(q)
