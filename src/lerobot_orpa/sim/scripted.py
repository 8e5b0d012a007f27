"""Scripted demonstrations: waypoints on gym-aloha's mocap task, recorded as joint trajectories.

Each arm's grip point follows interpolated waypoints (approach, descend, grasp, lift, meet, hand over or
insert, retreat). The plan runs on the end-effector (mocap) model, and the joint positions it reaches are
the joint-space actions replayed in the joint task. What made this reliable (SIM-NOTES): the weld's
default 13.5 cm relative pose is zeroed so the mocap sits on gripper_link, the weld is stiffened, the
mocap starts where the gripper is (no lurch at t=0), grasps are yawed along the object's faces from the
arm's side, and the meet/insert targets are corrected from where the objects really are in hand.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from gym_aloha.constants import (
    DT,
    START_ARM_POSE,
    normalize_puppet_gripper_position,
    unnormalize_puppet_gripper_position,
)

from lerobot_orpa.core import rotation
from lerobot_orpa.core.fault import Fault
from lerobot_orpa.core.robot import ARMS, GRIP_POINT
from lerobot_orpa.core.tasks import EPISODE_STEPS, INSERTION, PHASES, TRANSFER_CUBE, check_object_pose, check_task
from lerobot_orpa.sim.aloha_sim import AlohaSim, grip_pose, load_physics
from lerobot_orpa.sim.tasks import ASSETS, SimError

_T = {task: dict(phases) for task, phases in PHASES.items()}
OPEN, CLOSED = 1.0, 0.0
# Gripper command at the start pose, so the first action matches where the fingers are.
START_GRIPPER = float(normalize_puppet_gripper_position(START_ARM_POSE[6]))
_ARM_BASE = {"left": np.array([-0.469, 0.5]), "right": np.array([0.469, 0.5])}
PICK_PITCH = np.pi / 3  # cube grasp: 60 degrees below horizontal
GRASP_DZ = 0.012  # grip point above the cube centre, so the tilted fingertips clear the table
# Cube transfer: the left arm idles while the right arm picks; on one fixed path it is a clock, and ACT
# learns to read the phase from it, so a left-arm fault of 2 cm made the *right* arm miss the cube (0 of 7
# `too_close` episodes touched it). Its waypoint halfway to the meet point is moved per demo, uniformly
# within this many metres per axis, drawn from the object pose (the same demo always gets the same path).
IDLE_JITTER = 0.03
# Integral gain on the arm joints' tracking error in the joint task (grippers are left as commanded).
_KI = 0.05
_MAX_CORRECTION = 0.15  # rad
_ARM_JOINTS = np.array([1.0] * 6 + [0.0] + [1.0] * 6 + [0.0])
# Where the wrist angle crosses 0 on the way to a grasp, forearm roll and wrist rotate line up and the weld
# can spin them against each other: unrestrained, 8 of 50 transfer demos ended on the equivalent
# (roll, rotate) = (-pi, pi) branch, a second mode ACT cannot average. A spring to 0 and some damping on
# the planning model's forearm roll keep every demo on one branch (peak roll 0.1 rad; 0.7 with a 5 cm
# sideways offset of the right arm).
_PLAN_ROLL_STIFFNESS = 200.0  # N m / rad; 20 still let 5 cm sideways offsets of the right arm flip
_PLAN_ROLL_DAMPING = 10.0  # N m s / rad


@dataclass
class EEPerturbation:
    """A fault on one arm's grip point from start_step on, in the scripted planner.

    The offset is blended in over ramp_steps so the arm is not yanked; the timing of every phase is unchanged,
    so frame t of a perturbed episode aligns with frame t of its reference.
    """

    fault: Fault
    start_step: int = 0
    ramp_steps: int = 10

    def __post_init__(self):
        if self.fault.good:
            raise SimError("EEPerturbation.fault is `good`; give no perturbation for an unperturbed demo")
        if not 0 <= self.start_step < EPISODE_STEPS:
            raise SimError(f"EEPerturbation.start_step is {self.start_step}; use 0..{EPISODE_STEPS - 1}")
        if self.ramp_steps < 0:
            raise SimError(f"EEPerturbation.ramp_steps is {self.ramp_steps}; use >= 0")

    def weight(self, step: int) -> float:
        if step < self.start_step:
            return 0.0
        return min(1.0, (step - self.start_step + 1) / (self.ramp_steps + 1))


def _down_quat(yaw: float, pitch: float = np.pi / 2) -> np.ndarray:
    """Gripper pointing along heading `yaw`, tilted down by `pitch` (pi/2 = straight down)."""
    return rotation.quat_mul(rotation.axis_angle((0, 0, 1), yaw), rotation.axis_angle((0, 1, 0), pitch))


@dataclass
class _Waypoint:
    t: int
    pos: np.ndarray
    quat: np.ndarray
    gripper: float


@dataclass
class _Plan:
    """Waypoints per arm; targets after `measure_step` are refined from the objects' real in-hand poses."""

    left: list[_Waypoint] = field(default_factory=list)
    right: list[_Waypoint] = field(default_factory=list)

    def target(self, arm: str, t: int) -> tuple[np.ndarray, np.ndarray, float]:
        wps = getattr(self, arm)
        if t >= wps[-1].t:
            w = wps[-1]
            return w.pos, w.quat, w.gripper
        k = max(i for i, w in enumerate(wps) if w.t <= t)
        a, b = wps[k], wps[k + 1]
        s = (t - a.t) / (b.t - a.t)
        return a.pos + s * (b.pos - a.pos), rotation.slerp(a.quat, b.quat, s), a.gripper + s * (b.gripper - a.gripper)


def _transfer_plan(cube, start, measured) -> _Plan:
    """Right arm picks the cube and lifts it to the meet point; the left arm takes it from the side."""
    t = _T[TRANSFER_CUBE]
    c = np.array([cube[0], cube[1], 0.02])  # the cube rests on the table (z = half its size)
    # Tilted grasp yawed along the line from the right arm's base to the cube, so the wrist never flips.
    heading = np.arctan2(c[1] - _ARM_BASE["right"][1], c[0] - _ARM_BASE["right"][0])
    q_pick = _down_quat(heading, PICK_PITCH)
    q_meet_r = _down_quat(np.pi, np.pi / 3)
    q_meet_l = rotation.axis_angle((1, 0, 0), np.pi / 2)  # horizontal toward +x, fingers closing along z
    meet_r = np.array([0.06, 0.5, 0.26])
    held = measured.get("cube", meet_r + np.array([-0.0, 0, 0]))
    grip_l = held + np.array([-0.015, 0.0, 0.0])
    p0l, q0l = start["left"]
    p0r, q0r = start["right"]
    pre_meet_l = grip_l + [-0.12, 0, 0]
    jitter = np.random.default_rng(np.frombuffer(np.asarray(cube, dtype=np.float64).tobytes(), dtype=np.uint32))
    idle_l = (p0l + pre_meet_l) / 2 + jitter.uniform(-IDLE_JITTER, IDLE_JITTER, 3)
    W = _Waypoint
    right = [
        W(0, p0r, q0r, START_GRIPPER),
        W(t["descend"], c + [0, 0, 0.10], q_pick, OPEN),
        W(t["grasp"], c + [0, 0, GRASP_DZ], q_pick, OPEN),
        W(t["lift"], c + [0, 0, GRASP_DZ], q_pick, CLOSED),
        W(t["meet"], meet_r, q_meet_r, CLOSED),
        W(t["handover"] + 30, meet_r, q_meet_r, CLOSED),
        W(t["retreat"], meet_r, q_meet_r, OPEN),
        W(t["retreat"] + 40, meet_r + [0.10, 0, 0.03], q_meet_r, OPEN),
    ]
    left = [
        W(0, p0l, q0l, START_GRIPPER),
        W(t["grasp"], idle_l, rotation.slerp(q0l, q_meet_l, 0.5), OPEN),
        W(t["meet"], pre_meet_l, q_meet_l, OPEN),
        W(t["handover"], pre_meet_l, q_meet_l, OPEN),
        W(t["handover"] + 30, grip_l, q_meet_l, OPEN),
        W(t["retreat"] - 10, grip_l, q_meet_l, CLOSED),
        W(t["retreat"] + 40, grip_l + [-0.10, 0, 0], q_meet_l, CLOSED),
    ]
    return _Plan(left=left, right=right)


PEG_HALF, PIN_HALF = 0.06, 0.04  # peg half-length; the pin's half-length inside the socket
INSERTION_GRASP_Z = 0.028


def _insertion_plan(pose, start, measured) -> _Plan:
    """Right arm picks the peg, left the socket; both lift, align on x, and the peg slides onto the pin."""
    t = _T[INSERTION]
    # Straight-down grasps; the grip point stays high enough that the fingertips clear the table.
    peg = np.array([pose[0], pose[1], INSERTION_GRASP_Z])
    socket = np.array([pose[7], pose[8], INSERTION_GRASP_Z])
    q_r, q_l = _down_quat(np.pi), _down_quat(0.0)
    lift_r, lift_l = np.array([0.16, 0.5, 0.22]), np.array([-0.10, 0.5, 0.22])
    # Where each arm's grip point must go so the objects (as actually held) line up on one axis.
    off_peg = measured.get("peg_in_hand", np.zeros(3))  # object minus grip point, world frame
    off_socket = measured.get("socket_in_hand", np.zeros(3))
    socket_at = lift_l + off_socket
    align = socket_at + [PEG_HALF + PEG_HALF + 0.03, 0, 0]
    inserted = socket_at + [PEG_HALF + PIN_HALF - 0.008, 0, 0]
    p0l, q0l = start["left"]
    p0r, q0r = start["right"]
    W = _Waypoint
    right = [
        W(0, p0r, q0r, START_GRIPPER),
        W(t["descend"], peg + [0, 0, 0.10], q_r, OPEN),
        W(t["grasp"], peg + [0, 0, 0.0], q_r, OPEN),
        W(t["lift"], peg + [0, 0, 0.0], q_r, CLOSED),
        W(t["meet"], lift_r, q_r, CLOSED),
        W(t["insert"], align - off_peg, q_r, CLOSED),
        W(t["hold"], inserted - off_peg, q_r, CLOSED),
    ]
    left = [
        W(0, p0l, q0l, START_GRIPPER),
        W(t["descend"], socket + [0, 0, 0.10], q_l, OPEN),
        W(t["grasp"], socket + [0, 0, 0.0], q_l, OPEN),
        W(t["lift"], socket + [0, 0, 0.0], q_l, CLOSED),
        W(t["meet"], lift_l, q_l, CLOSED),
    ]
    return _Plan(left=left, right=right)


def _measure(task: str, physics) -> dict[str, np.ndarray]:
    """Where the objects really are once held, for the targets that depend on it."""
    obj = physics.data.qpos[16:]
    if task == TRANSFER_CUBE:
        return {"cube": obj[:3].copy()}
    return {
        "peg_in_hand": obj[:3] - grip_pose(physics, "right")[0],
        "socket_in_hand": obj[7:10] - grip_pose(physics, "left")[0],
    }


_PLANNERS = {TRANSFER_CUBE: _transfer_plan, INSERTION: _insertion_plan}
# Step at which in-hand object poses are measured (the objects are lifted and settled by then).
_MEASURE_STEP = {TRANSFER_CUBE: _T[TRANSFER_CUBE]["meet"] + 20, INSERTION: _T[INSERTION]["meet"]}


def _mocap_physics(task: str):
    """The mocap model with the weld's relative pose zeroed (mocap frame = gripper_link) and stiffened."""
    physics = load_physics(ASSETS[task][1])
    model = physics.model
    model.eq_data[:, :10] = 0.0
    model.eq_data[:, 6] = 1.0  # identity relative quaternion
    model.eq_solref[:] = [0.004, 1.0]
    model.eq_solimp[:, :3] = [0.95, 0.99, 0.001]
    for arm in ARMS:
        roll = model.name2id(f"vx300s_{arm}/forearm_roll", "joint")
        model.jnt_stiffness[roll] = _PLAN_ROLL_STIFFNESS
        model.qpos_spring[model.jnt_qposadr[roll]] = 0.0
        model.dof_damping[model.jnt_dofadr[roll]] = _PLAN_ROLL_DAMPING
    return physics


def scripted_trajectory(task: str, object_pose, perturbation: EEPerturbation | None = None) -> np.ndarray:
    """(400, 14) joint-position actions of a scripted demo with the objects at object_pose.

    The mocap model turns grip-point waypoints into joint positions; the joint task runs in lockstep and
    an integral term on each arm joint removes its steady tracking error (gravity sag, joint friction), so
    the joint task reaches what the mocap plan reached. Physics is deterministic, so replaying the returned
    actions in a fresh AlohaSim reproduces that run exactly. With a perturbation, that arm's grip-point
    targets are offset from its start_step on (see EEPerturbation), and the targets planned from in-hand
    object poses keep the unperturbed run's values: the other arm moves exactly as in the reference, so the
    offset is the only thing that differs.
    """
    check_task(task)
    pose = check_object_pose(task, object_pose)
    measured = None if perturbation is None else _reference_in_hand(task, pose.tobytes())
    return _simulate(task, pose, perturbation, measured, EPISODE_STEPS)[0]


@functools.lru_cache(maxsize=64)
def _reference_in_hand(task: str, pose_bytes: bytes) -> dict[str, np.ndarray]:
    """The unperturbed plan's in-hand poses, run up to its measuring step once per pose: lerobot-orpa-perturb
    makes several perturbed episodes of each demo."""
    pose = np.frombuffer(pose_bytes, dtype=np.float64)
    return _simulate(task, pose, None, None, _MEASURE_STEP[task] + 1)[1]


def _simulate(task, pose, perturbation, measured, steps) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """`steps` actions of the plan, and the in-hand poses it measured (or was given as `measured`, used
    from the measuring step on, as the reference uses its own)."""
    physics = _mocap_physics(task)
    with physics.reset_context():
        physics.data.qpos[:16] = START_ARM_POSE
        physics.data.qpos[16:] = pose
    start = {arm: grip_pose(physics, arm) for arm in ARMS}
    for i, arm in enumerate(ARMS):
        body = f"vx300s_{arm}/gripper_link"
        physics.data.mocap_pos[i] = physics.named.data.xpos[body]
        physics.data.mocap_quat[i] = physics.named.data.xquat[body]
    joint_sim = AlohaSim(task)
    joint_sim.reset(pose)
    in_hand: dict[str, np.ndarray] = {}  # until the measuring step, every plan uses the defaults
    plan = _PLANNERS[task](pose, start, in_hand)
    n_substeps = round(DT / physics.model.opt.timestep)
    offset = None if perturbation is None else perturbation.fault.offset
    grip_point = np.asarray(GRIP_POINT)
    actions = np.zeros((steps, 14))
    integral = np.zeros(14)
    for t in range(steps):
        if t == _MEASURE_STEP[task]:
            in_hand = dict(measured) if measured is not None else _measure(task, joint_sim.physics)
            plan = _PLANNERS[task](pose, start, in_hand)
        grippers = []
        for i, arm in enumerate(ARMS):
            pos, quat, grip = plan.target(arm, t)
            if perturbation is not None and perturbation.fault.arm == arm:
                w = perturbation.weight(t)
                pos = pos + w * offset[:3]
                quat = rotation.rotate(quat, w * offset[3:])
            physics.data.mocap_pos[i] = pos - rotation.to_matrix(quat) @ grip_point
            physics.data.mocap_quat[i] = quat
            grippers.append(grip)
        g = [unnormalize_puppet_gripper_position(x) for x in grippers]
        physics.set_control(np.array([g[0], -g[0], g[1], -g[1]]))
        physics.step(n_substeps)
        qpos = physics.data.qpos
        reference = np.concatenate([qpos[0:6], [grippers[0]], qpos[8:14], [grippers[1]]])
        actions[t] = reference + integral
        joint_sim.step(actions[t])
        integral = np.clip(
            integral + _KI * _ARM_JOINTS * (reference - joint_sim.qpos()), -_MAX_CORRECTION, _MAX_CORRECTION
        )
    return actions, in_hand


def replay(task: str, object_pose, actions, sim=None, on_frame=None) -> tuple[list[int], bool]:
    """Replay joint actions in the joint task; returns per-step rewards and whether the episode succeeded.

    Success is gym-aloha's (reward 4 reached); for cube transfer the cube must also be held by the left
    gripper alone and off the table at the end, since gym-aloha's check passes on a brief touch.
    on_frame(t, sim) is called before each step t (the observation of frame t).
    """
    sim = AlohaSim(task) if sim is None else sim
    sim.reset(object_pose)
    rewards = []
    for t, action in enumerate(actions):
        if on_frame is not None:
            on_frame(t, sim)
        sim.step(action)
        rewards.append(sim.reward())
    success = max(rewards) == 4
    if task == TRANSFER_CUBE:
        success = success and sim.cube_held_by_left()
    return rewards, success
