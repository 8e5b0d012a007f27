"""Forward and inverse kinematics of the two ViperX arms of gym-aloha, with mink.

The model is gym-aloha's own bimanual MJCF with the objects, actuators and finger slides stripped, so the
arm geometry cannot drift from the simulator's. A site on each gripper_link marks the grip point (between
the finger pads); IK moves one arm's six joints and leaves the other arm and both grippers untouched.
"""

from __future__ import annotations

from ctypes import c_int

import daqp
import mink
import mujoco
import numpy as np
from gym_aloha.constants import ASSETS_DIR

from lerobot_orpa.core import rotation
from lerobot_orpa.core.robot import GRIP_POINT
from lerobot_orpa.kinematics.batch import ArmChain
from lerobot_orpa.kinematics.errors import KinematicsError
from lerobot_orpa.kinematics.layout import ARM_JOINTS, ARMS, check_arm, check_vector
from lerobot_orpa.kinematics.shift import StreamShift

MAX_STEP = 0.2  # rad per solver iteration
FULL_ORIENTATION, SOFT_ORIENTATION = 0.5, 0.05  # orientation weights relative to position (1 per m)
SOFT_ROT_TOLERANCE = 0.05  # rad
ACCEPT_POS = 1e-3  # m: the most a solution may miss by once the iterations run out
DAMPING = 1e-6  # Levenberg-Marquardt; more makes convergence crawl near the wrist singularity
LM_DAMPING = 1e-3  # the grip-point task's own, scaled by its squared error
LIMIT_GAIN = 0.95  # mink.ConfigurationLimit's default: a step covers at most this share of the room to a limit
MJCF = ASSETS_DIR / "bimanual_viperx_transfer_cube.xml"


def _arm_model() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(MJCF))
    for element in [*spec.actuators, *spec.keys, spec.body("box")]:
        spec.delete(element)
    for arm in ARMS:
        for finger in ("left_finger", "right_finger"):
            spec.delete(spec.joint(f"vx300s_{arm}/{finger}"))
        spec.body(f"vx300s_{arm}/gripper_link").add_site(name=f"{arm}_grip", pos=list(GRIP_POINT))
    return spec.compile()


class AlohaKinematics:
    """FK/IK of the grip points in gym-aloha's world frame, on 14-d gym-aloha vectors."""

    def __init__(self, pos_tolerance: float = 1e-4, rot_tolerance: float = 1e-2, max_iters: int = 100):
        self.model = _arm_model()
        self.pos_tolerance = pos_tolerance
        self.rot_tolerance = rot_tolerance
        self.max_iters = max_iters
        self._config = mink.Configuration(self.model)
        # (arm, orientation weight) -> task: 0 solves the position only; SOFT_ORIENTATION is the fallback
        # when the exact pose is out of the joint limits.
        self._tasks = {
            (arm, w): mink.FrameTask(
                f"{arm}_grip", "site", position_cost=1.0, orientation_cost=w, lm_damping=LM_DAMPING
            )
            for arm in ARMS
            for w in (FULL_ORIENTATION, SOFT_ORIENTATION, 0.0)
        }
        self._site = {arm: self.model.site(f"{arm}_grip").id for arm in ARMS}
        self._chains = {arm: ArmChain(self.model, f"{arm}_grip") for arm in ARMS}
        # mink.ConfigurationLimit's inequalities, G dq <= h: an upper and a lower bound a joint (all limited)
        if not self.model.jnt_limited.all() or self.model.nq != self.model.nv:
            raise KinematicsError(f"{MJCF.name}: the arm model needs limited hinge joints only")
        self._qp_g = np.vstack([np.eye(self.model.nv), -np.eye(self.model.nv)])
        self._qp_lower, self._qp_sense = np.full(2 * self.model.nv, -1e30), np.zeros(2 * self.model.nv, dtype=c_int)
        self.lower = self.model.jnt_range[:, 0].copy()
        self.upper = self.model.jnt_range[:, 1].copy()

    # The model's qpos is the 12 arm joints, left then right (no grippers).
    @staticmethod
    def _model_q(vec: np.ndarray) -> np.ndarray:
        return np.concatenate([vec[ARM_JOINTS["left"]], vec[ARM_JOINTS["right"]]])

    @staticmethod
    def _model_slice(arm: str) -> slice:
        return slice(0, 6) if arm == "left" else slice(6, 12)

    def joint_limits(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of that arm's six joints, radians."""
        s = self._model_slice(check_arm(arm))
        return self.lower[s].copy(), self.upper[s].copy()

    def _pose(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        data = self._config.data
        site = self._site[arm]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[site])
        return data.site_xpos[site].copy(), quat

    def fk(self, qpos14, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion wxyz (4,)) of that arm's grip point in the world frame."""
        vec = check_vector(qpos14)
        self._config.update(self._model_q(vec))
        return self._pose(check_arm(arm))

    def ik(self, qpos14, arm: str, target_pos, target_quat=None, initial=None) -> np.ndarray:
        """qpos14 with that arm's joints moved so its grip point reaches the target.

        target_quat None solves the position only (the orientation is free). `initial` (14-d) seeds the
        solver (e.g. the previous frame's solution). Joint limits hold; the other arm and the grippers are copied.
        """
        vec = check_vector(qpos14)
        check_arm(arm)
        target_pos = np.asarray(target_pos, dtype=np.float64)
        if target_pos.shape != (3,) or not np.isfinite(target_pos).all():
            raise KinematicsError(f"target_pos {target_pos.tolist()} must be 3 finite numbers (metres, world frame)")
        full = target_quat is not None
        if full:
            target_quat = np.asarray(target_quat, dtype=np.float64)
            if target_quat.shape != (4,) or not np.isfinite(target_quat).all() or np.linalg.norm(target_quat) < 1e-9:
                raise KinematicsError(f"target_quat {target_quat.tolist()} must be a non-zero wxyz quaternion")
            rotation = mink.SO3(target_quat / np.linalg.norm(target_quat))
        else:
            rotation = mink.SO3.identity()
        target = mink.SE3.from_rotation_and_translation(rotation, target_pos)
        start = vec if initial is None else check_vector(initial, "initial")
        q = np.clip(self._model_q(start), self.lower, self.upper)
        if not full:
            solved = self._solve(q, arm, target, 0.0, np.inf)
        else:
            try:
                solved = self._solve(q, arm, target, FULL_ORIENTATION, self.rot_tolerance)
            except KinematicsError:
                # e.g. a demo whose wrist sits at its +-pi roll limit: keep the position exact and let the
                # orientation give by up to SOFT_ROT_TOLERANCE.
                solved = self._solve(q, arm, target, SOFT_ORIENTATION, SOFT_ROT_TOLERANCE)
        out = vec.copy()
        out[ARM_JOINTS[arm]] = solved[self._model_slice(arm)]
        return out

    def _solve(self, q: np.ndarray, arm: str, target: mink.SE3, weight: float, rot_tolerance: float) -> np.ndarray:
        """Damped Gauss-Newton on one grip-point task under the joint limits. A step is mink.solve_ik(config,
        [task], dt=1, solver="daqp", damping=DAMPING, limits=[mink.ConfigurationLimit(model, gain=LIMIT_GAIN)])
        without its layers (qpsolvers' Problem and dispatch, a limit check that only logs): the same arrays
        into the same daqp call, so the same bits in half the time."""
        task = self._tasks[arm, weight]
        task.set_target(target)
        model, data, site = self.model, self._config.data, self._site[arm]
        goal = target.translation()
        nv = model.nv
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        pos_err = rot_err = last = np.inf
        for _ in range(self.max_iters):
            pos_err = float(np.linalg.norm(data.site_xpos[site] - goal))
            rot_err = 0.0
            if weight:
                rot_err = float(np.linalg.norm((target.rotation().inverse() @ mink.SO3(self._pose(arm)[1])).log()))
            if pos_err < self.pos_tolerance and rot_err < rot_tolerance:
                return data.qpos.copy()
            err = pos_err + 0.1 * rot_err
            if last - err < 1e-7:  # stalled (e.g. against a joint limit)
                break
            last = err
            weighted_jacobian, weighted_error, mu = task.compute_qp_residual(self._config)
            hessian = weighted_jacobian.T @ weighted_jacobian
            linear = -(weighted_error @ weighted_jacobian)
            hessian.flat[:: nv + 1] += DAMPING + mu
            bounds = np.concatenate([LIMIT_GAIN * (self.upper - data.qpos), LIMIT_GAIN * (data.qpos - self.lower)])
            v, _, exitflag, _ = daqp.solve(
                hessian, linear, self._qp_g, bounds, self._qp_lower, self._qp_sense, primal_start=None
            )
            if exitflag <= 0:
                raise mink.NoSolutionFound("daqp")
            # Cap the Gauss-Newton step: far targets otherwise make it jump across the workspace and stall at a
            # limit. A shortened step of a feasible step stays within the (box) joint limits.
            mujoco.mj_integratePos(model, data.qpos, v * min(1.0, MAX_STEP / max(np.abs(v).max(), 1e-12)), 1.0)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
        if pos_err < ACCEPT_POS and rot_err < rot_tolerance:
            return data.qpos.copy()  # crawling near the wrist singularity, but within the 1 mm contract
        raise KinematicsError(
            f"{arm} grip point cannot reach position {np.round(target.translation(), 4).tolist()} "
            f"(ends {pos_err * 1000:.1f} mm and {rot_err:.3f} rad away within the joint limits); "
            "use a smaller offset or a target inside the arm's workspace"
        )

    def offset_joints(self, qpos14, arm: str, offset6, initial=None) -> np.ndarray:
        """qpos14 whose grip point is FK(qpos14) moved by offset6 (dx, dy, dz, droll, dpitch, dyaw).

        The translation is in the world frame; the rotation is about the world axes, through the grip point.
        """
        offset = self._offset(offset6)
        pos, quat = self.fk(qpos14, arm)
        rot = mink.SO3(rotation.rotate(quat, offset[3:]))
        return self.ik(qpos14, arm, pos + offset[:3], rot.wxyz, initial=initial)

    def shift_joints(self, qpos14, arm: str, offset6) -> np.ndarray:
        """The smallest joint change that moves the grip point by offset6, solved from qpos14 itself.

        A pure translation leaves the orientation free: holding it exactly near the wrist singularity takes
        forearm roll and wrist rotate turning against each other (0.63 / 0.71 rad for a 2.6 cm sideways shift
        of the right arm at step 50 of a cube-transfer demo, 51 / 60 demo stds), a joint state no demo shows.
        Offsets with a rotation are solved in full (offset_joints).
        """
        offset = self._offset(offset6)
        if np.any(offset[3:]):
            return self.offset_joints(qpos14, arm, offset)
        return self.ik(qpos14, arm, self.fk(qpos14, arm)[0] + offset[:3])

    def shift_many(self, actions, arm: str, offset6) -> tuple[np.ndarray, np.ndarray]:
        """shift_joints of every row of (N, 14) `actions` by a translation, solved all at once: (solved (N, 14),
        ok (N,)). The same steps as one solve a row (kinematics.batch): 15 ms for a 400-frame demo, against
        110 ms for shift_joints a frame.
        ok is False where the batch does not stand for shift_joints and the caller calls it: a row that is
        not finite, whose step a joint limit would cut (mink's QP, not done here), or that ends out of reach
        (shift_joints raises the error)."""
        offset = self._offset(offset6)
        if np.any(offset[3:]):
            raise KinematicsError(f"shift_many takes translations; offset {offset.tolist()} turns the gripper")
        check_arm(arm)
        actions = np.asarray(actions, dtype=np.float64)
        if actions.ndim != 2 or actions.shape[1] != 14:
            raise KinematicsError(f"actions have shape {actions.shape}; give (N, 14) gym-aloha actions")
        chain, joints = self._chains[arm], self._model_slice(arm)
        start = np.concatenate([actions[:, ARM_JOINTS["left"]], actions[:, ARM_JOINTS["right"]]], axis=1)
        ok = np.zeros(len(actions), dtype=bool)
        active = np.flatnonzero(np.isfinite(start).all(axis=1))
        target = np.zeros((len(actions), 3))
        target[active] = chain.frames(start[active])[0] + offset[:3]
        q = np.clip(start, self.lower, self.upper)
        last, pos_err = np.full(len(actions), np.inf), np.full(len(actions), np.inf)
        lower, upper = self.lower[joints], self.upper[joints]
        for _ in range(self.max_iters):  # AlohaKinematics._solve, a row per active frame
            if not len(active):
                break
            pos, step = chain.position_step(q[active], target[active], DAMPING, LM_DAMPING)
            err = pos_err[active] = np.linalg.norm(pos - target[active], axis=1)
            done = err < self.pos_tolerance
            stalled = ~done & (last[active] - err < 1e-7)
            ok[active[done]] = True
            ok[active[stalled]] = err[stalled] < ACCEPT_POS
            go = ~done & ~stalled
            last[active[go]] = err[go]
            active, step = active[go], step[go]
            bounded = (step > LIMIT_GAIN * (upper - q[active, joints])).any(axis=1) | (
                -step > LIMIT_GAIN * (q[active, joints] - lower)
            ).any(axis=1)
            active, step = active[~bounded], step[~bounded]
            scale = np.minimum(1.0, MAX_STEP / np.maximum(np.abs(step).max(axis=1), 1e-12))
            q[active, joints] += step * scale[:, None]
        else:
            ok[active] = pos_err[active] < ACCEPT_POS
        solved = actions.copy()
        solved[:, ARM_JOINTS[arm]] = q[:, joints]
        return solved, ok

    @staticmethod
    def _offset(offset6) -> np.ndarray:
        offset = np.asarray(offset6, dtype=np.float64)
        if offset.shape != (6,) or not np.isfinite(offset).all():
            raise KinematicsError(
                f"offset {offset.tolist()} must be 6 finite numbers (dx, dy, dz m; droll, dpitch, dyaw rad)"
            )
        return offset

    def offset_trajectory(self, actions, arm: str, offset6, start: int = 0, frame_by_frame: bool = False) -> np.ndarray:
        """(T, 14) actions with shift_joints applied from frame `start` on.

        Each frame is solved from its own reference joints, not from the previous solution: near the wrist
        singularity a chained seed carries small roll/rotate drifts from frame to frame until they stick at
        the +-pi limits, while the reference is always close to the answer. The change is the aloha_orpa
        env's action_offset fault's (StreamShift, solved at every frame): a frame the arm cannot reach keeps
        the previous change (a 0.25 rad turn stalls the solver on single frames of a demo), and where a turn's
        solves flip between the two wrist branches the change crosses over at StreamShift.MAX_RATE_RAD a
        frame. The first shifted frame must be reachable.

        A translation's frames are solved together (shift_many), to ~1e-12 of shift_joints a frame.
        frame_by_frame=True solves each through shift_joints itself, for its exact bits: commands that
        MuJoCo executes, where a contact can turn a 1e-12 difference into centimetres (a cube that slips
        or not at the hand-over), so that the states are those of any other caller of shift_joints.
        """
        actions = np.asarray(actions, dtype=np.float64)
        if actions.ndim != 2 or actions.shape[1] != 14:
            raise KinematicsError(f"actions have shape {actions.shape}; give (T, 14) gym-aloha actions")
        out = actions.copy()
        shift = StreamShift(self, arm, offset6, resolve_rad=0.0)
        frames = range(max(start, 0), len(actions))
        solved = ok = None
        if len(frames) and not frame_by_frame and not np.any(self._offset(offset6)[3:]):
            solved, ok = self.shift_many(actions[frames.start :], arm, offset6)
        for i, t in enumerate(frames):
            out[t] = actions[t] + shift.delta(actions[t], solved[i] if ok is not None and ok[i] else None)
            if shift.first_error is not None:
                raise shift.first_error  # there is no earlier change to keep
        return out
