"""One arm's grip-point FK and mink's position-only IK step for many joint vectors at once, in numpy.

AlohaKinematics solves a trajectory's frames one by one through mink (a quarter of a millisecond a frame,
most of it Python around small matrices), though with the orientation free they are independent. Here the same
quantities are computed for all frames together: the site pose by the MJCF's chain of hinge joints (as
mj_kinematics), its body Jacobian (as mink's Configuration.get_frame_jacobian), and mink FrameTask's
residual and Jacobian (se3_rminus / se3_jlog of mink's C ops, the same formulas, target orientation the
identity as AlohaKinematics.ik sets it), so a step agrees with mink's to rounding (~1e-15).
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_orpa.kinematics.errors import KinematicsError

EPS = 1e-10  # mink's lie ops: below it the small-angle branches


def _quat_to_mat(quat) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=np.float64))
    return mat.reshape(3, 3)


def _times(rot: np.ndarray, const: np.ndarray) -> np.ndarray:
    """(N, 3, 3) @ (3, 3) or (N, 3, 3) @ (3,) as one BLAS product (a stacked matmul is ~10x slower)."""
    n = len(rot)
    return (rot.reshape(3 * n, 3) @ const).reshape(n, 3, *const.shape[1:])


def _skew(v: np.ndarray) -> np.ndarray:
    """(N, 3, 3) skew matrices of (N, 3) vectors."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _mat_to_quat(r: np.ndarray) -> np.ndarray:
    """(N, 4) wxyz of (N, 3, 3) rotations: Shepperd's method with mju_mat2Quat's branches, normalized."""
    tr = r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]
    q = np.empty((len(r), 4))
    x_big = (r[:, 0, 0] > r[:, 1, 1]) & (r[:, 0, 0] > r[:, 2, 2])
    y_big = r[:, 1, 1] > r[:, 2, 2]
    cases = (tr > 0.0, ~(tr > 0.0) & x_big, ~(tr > 0.0) & ~x_big & y_big, ~(tr > 0.0) & ~x_big & ~y_big)
    for i, m in enumerate(cases):
        if not m.any():
            continue
        a = r[m]
        if i == 0:
            s = np.sqrt(tr[m] + 1.0) * 2.0
            q[m] = np.stack(
                [0.25 * s, (a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 1, 0] - a[:, 0, 1]) / s],
                axis=1,
            )
        elif i == 1:
            s = np.sqrt(1.0 + a[:, 0, 0] - a[:, 1, 1] - a[:, 2, 2]) * 2.0
            q[m] = np.stack(
                [(a[:, 2, 1] - a[:, 1, 2]) / s, 0.25 * s, (a[:, 0, 1] + a[:, 1, 0]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s],
                axis=1,
            )
        elif i == 2:
            s = np.sqrt(1.0 + a[:, 1, 1] - a[:, 0, 0] - a[:, 2, 2]) * 2.0
            q[m] = np.stack(
                [(a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 0, 1] + a[:, 1, 0]) / s, 0.25 * s, (a[:, 1, 2] + a[:, 2, 1]) / s],
                axis=1,
            )
        else:
            s = np.sqrt(1.0 + a[:, 2, 2] - a[:, 0, 0] - a[:, 1, 1]) * 2.0
            q[m] = np.stack(
                [(a[:, 1, 0] - a[:, 0, 1]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s, (a[:, 1, 2] + a[:, 2, 1]) / s, 0.25 * s],
                axis=1,
            )
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _so3_log(q: np.ndarray) -> np.ndarray:
    """(N, 3) rotation vectors of (N, 4) wxyz quaternions (w made >= 0)."""
    q = np.where(q[:, :1] < 0.0, -q, q)
    norm = np.linalg.norm(q[:, 1:], axis=1)
    small = norm < EPS
    safe = np.where(small, 1.0, norm)
    omega = (2.0 * np.arctan2(norm, q[:, 0]) / safe)[:, None] * q[:, 1:]
    omega[small] = 0.0
    return omega


def _vinv(omega: np.ndarray) -> np.ndarray:
    """(N, 3, 3) inverse of SE3's V matrix (the translation part of SE3 log)."""
    theta = np.linalg.norm(omega, axis=1)
    t2 = theta * theta
    small = t2 < EPS
    half = 0.5 * np.where(small, 1.0, theta)
    coeff = np.where(small, 1.0 / 12.0, (1.0 - half * np.cos(half) / np.sin(half)) / np.where(small, 1.0, t2))
    skw = _skew(omega)
    return np.eye(3) - 0.5 * skw + coeff[:, None, None] * (skw @ skw)


def _so3_ljacinv(omega: np.ndarray) -> np.ndarray:
    theta = np.linalg.norm(omega, axis=1)
    t2 = theta * theta
    small = theta < EPS
    st = np.where(small, 1.0, theta)
    beta = np.where(
        small,
        (1.0 / 12.0) * (1.0 + t2 / 60.0 * (1.0 + t2 / 42.0 * (1.0 + t2 / 40.0))),
        (1.0 / np.where(small, 1.0, t2)) * (1.0 - st * np.sin(st) / (2.0 * (1.0 - np.cos(st)))),
    )
    inner = np.einsum("ni,ni->n", omega, omega)
    outer = omega[:, :, None] * omega[:, None, :] - inner[:, None, None] * np.eye(3)
    return np.eye(3) + beta[:, None, None] * outer - 0.5 * _skew(omega)


def _se3_q(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(N, 3, 3) Q block of SE3's left Jacobian (Sola et al., eq. 180) at the tangent [v; w]."""
    theta = np.linalg.norm(w, axis=1)
    t2 = theta * theta
    small = t2 < EPS
    th = np.where(small, 1.0, theta)
    t2s, t4 = th * th, th**4
    st, ct = np.sin(th), np.cos(th)
    b = np.where(small, 1.0 / 6.0 + t2 / 120.0, (th - st) / (t2s * th))
    c = np.where(small, -1.0 / 24.0 + t2 / 720.0, (1.0 - 0.5 * t2s - ct) / t4)
    d = np.where(small, -1.0 / 60.0, (2.0 * th - 3.0 * st + th * ct) / (2.0 * t4 * th))
    vm, wm = _skew(v), _skew(w)
    vw = vm @ wm
    wv = np.swapaxes(vw, 1, 2)
    wvw = wv @ wm
    vww = vw @ wm
    b, c, d = b[:, None, None], c[:, None, None], d[:, None, None]
    return 0.5 * vm + b * (wv + vw + wvw) - c * (vww - np.swapaxes(vww, 1, 2) - 3.0 * wvw) + d * (wvw @ wm + wm @ wvw)


class ArmChain:
    """The hinge chain from the world to one site of an MjModel, evaluated for many joint vectors."""

    def __init__(self, model: mujoco.MjModel, site: str):
        site_id = model.site(site).id
        bodies, body = [], int(model.site_bodyid[site_id])
        while body != 0:
            bodies.append(body)
            body = int(model.body_parentid[body])
        self.links = []  # (pos, rot or None, (axis K, K @ K, qpos index, qpos0) or None), world -> site
        for body in reversed(bodies):
            joints = range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body])
            if len(joints) > 1 or any(
                model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE or np.any(model.jnt_pos[j]) for j in joints
            ):
                raise KinematicsError(f"body {model.body(body).name}: ArmChain takes one hinge at the body's origin")
            joint = None
            if len(joints):
                j = joints[0]
                k = _skew(model.jnt_axis[j][None])[0]
                joint = (
                    model.jnt_axis[j].copy(),
                    k,
                    k @ k,
                    int(model.jnt_qposadr[j]),
                    float(model.qpos0[model.jnt_qposadr[j]]),
                )
            rot = _quat_to_mat(model.body_quat[body])
            self.links.append((model.body_pos[body].copy(), None if np.array_equal(rot, np.eye(3)) else rot, joint))
        self.qpos_index = [joint[3] for _, _, joint in self.links if joint is not None]
        self.site_pos = model.site_pos[site_id].copy()
        self.site_rot = _quat_to_mat(model.site_quat[site_id])

    def frames(self, qpos: np.ndarray):
        """For (N, nq) qpos: site position (N, 3), rotation (N, 3, 3), joint axes and anchors (N, J, 3)."""
        n = len(qpos)
        pos, rot = np.zeros((n, 3)), np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        axes, anchors = [], []
        for body_pos, body_rot, joint in self.links:
            pos = pos + _times(rot, body_pos)
            if body_rot is not None:
                rot = _times(rot, body_rot)
            if joint is not None:
                axis, k, kk, index, zero = joint
                axes.append(_times(rot, axis))
                anchors.append(pos)
                angle = qpos[:, index] - zero
                # R @ exp(angle K), Rodrigues: R + sin R K + (1 - cos) R K K
                rot = (
                    rot
                    + np.sin(angle)[:, None, None] * _times(rot, k)
                    + (1.0 - np.cos(angle))[:, None, None] * _times(rot, kk)
                )
        return pos + _times(rot, self.site_pos), _times(rot, self.site_rot), np.stack(axes, 1), np.stack(anchors, 1)

    def position_step(self, qpos: np.ndarray, target: np.ndarray, damping: float, lm_damping: float):
        """Site positions (N, 3) at qpos (N, nq), and mink's step toward `target` positions (N, 3) for the
        chain's joints (N, J): one FrameTask (position cost 1, orientation cost 0, target orientation the
        identity, lm_damping) with solve_ik's `damping`, the joint limits left out."""
        pos, rot, axes, anchors = self.frames(qpos)
        # mink's body Jacobian: MuJoCo's world-aligned site Jacobian rotated into the site frame.
        jac_p = np.cross(axes, pos[:, None, :] - anchors)  # (N, J, 3)
        rot_t = np.swapaxes(rot, 1, 2)
        jv = rot_t @ np.swapaxes(jac_p, 1, 2)
        jw = rot_t @ np.swapaxes(axes, 1, 2)
        quat = _mat_to_quat(rot)
        # error = log(T_frame^-1 T_target); its rotation part is -omega (target orientation the identity).
        omega = _so3_log(quat)
        omega_bt = _so3_log(quat * np.array([1.0, -1.0, -1.0, -1.0]))
        error = (_vinv(omega_bt) @ (rot_t @ (target - pos)[:, :, None]))[:, :, 0]
        # Jacobian rows of the position error: -(jlog(T_target^-1 T_frame) @ J_body)[:3].
        neg_v = -(_vinv(omega) @ (pos - target)[:, :, None])[:, :, 0]
        neg_w = -omega
        lji = _so3_ljacinv(neg_w)
        jlog_vw = -lji @ _se3_q(neg_v, neg_w) @ lji
        rotating = np.einsum("ni,ni->n", neg_w, neg_w) >= EPS
        jac = -(
            np.where(rotating[:, None, None], lji, np.eye(3)) @ jv
            + np.where(rotating[:, None, None], jlog_vw, 0.0) @ jw
        )
        weighted_error = -error
        mu = lm_damping * np.einsum("ni,ni->n", weighted_error, weighted_error)
        h = np.swapaxes(jac, 1, 2) @ jac + (damping + mu)[:, None, None] * np.eye(jac.shape[2])
        c = -np.einsum("ni,nij->nj", weighted_error, jac)
        return pos, np.linalg.solve(h, -c[:, :, None])[:, :, 0]
