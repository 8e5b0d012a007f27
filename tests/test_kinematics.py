"""AlohaKinematics: FK/IK round trips over the task workspace, joint limits, agreement with the sim."""

import itertools

import mink
import numpy as np
import pytest
from gym_aloha.constants import START_ARM_POSE

from lerobot_orpa.kinematics import (
    AlohaKinematics,
    KinematicsError,
    from_mjcf_qpos,
    to_mjcf_qpos,
)

HOME = np.array([*START_ARM_POSE[:6], 1.0, *START_ARM_POSE[8:14], 1.0])
SIDE = {"left": -1.0, "right": 1.0}


@pytest.fixture(scope="module")
def kin():
    return AlohaKinematics()


def workspace_grid(arm):
    """Targets over the table area each arm works in: its own side to past the centre, table to meet height."""
    xs = [0.25, 0.1, -0.05]  # distance from the centre line toward the arm's own side
    return [np.array([SIDE[arm] * x, y, z]) for x, y, z in itertools.product(xs, [0.35, 0.5, 0.65], [0.05, 0.2, 0.35])]


def down_quat(arm):
    """A grasp orientation: the gripper pitched 0.6 rad down, pointing toward the centre."""
    return mink.SO3.from_rpy_radians(0.0, 0.6, 0.0 if arm == "left" else np.pi).wxyz


def quat_angle(q1, q2):
    return 2 * np.arccos(min(1.0, abs(float(np.dot(q1, q2)))))


@pytest.mark.parametrize("arm", ["left", "right"])
@pytest.mark.parametrize("oriented", [False, True])
def test_fk_of_ik_reaches_grid_within_1mm(kin, arm, oriented):
    lower, upper = kin.joint_limits(arm)
    other = "right" if arm == "left" else "left"
    other_pose = kin.fk(HOME, other)
    for target in workspace_grid(arm):
        quat = down_quat(arm) if oriented else None
        q = kin.ik(HOME, arm, target, quat)
        pos, got_quat = kin.fk(q, arm)
        assert np.linalg.norm(pos - target) < 1e-3, (arm, target, pos)
        if oriented:
            assert quat_angle(got_quat, quat) < 1e-2
        joints = q[0:6] if arm == "left" else q[7:13]
        assert np.all(joints >= lower - 1e-9) and np.all(joints <= upper + 1e-9)
        # the other arm and both grippers are untouched
        keep = [6, 13, *(range(7, 13) if arm == "left" else range(0, 6))]
        np.testing.assert_array_equal(q[keep], HOME[keep])
        np.testing.assert_allclose(kin.fk(q, other)[0], other_pose[0])


@pytest.mark.parametrize("arm", ["left", "right"])
def test_offset_joints_moves_grip_point_by_offset(kin, arm):
    q0 = kin.ik(HOME, arm, [SIDE[arm] * 0.1, 0.5, 0.1], down_quat(arm))
    p0, quat0 = kin.fk(q0, arm)
    for offset in ([0.03, 0, 0, 0, 0, 0], [0, -0.04, 0.02, 0, 0, 0], [0, 0, 0, 0, 0, 0.2], [0, 0, 0, 0, -0.15, 0]):
        offset = np.array(offset)
        q = kin.offset_joints(q0, arm, offset)
        p, quat = kin.fk(q, arm)
        np.testing.assert_allclose(p - p0, offset[:3], atol=1e-3)
        expected = (mink.SO3.from_rpy_radians(*offset[3:]) @ mink.SO3(quat0)).wxyz
        assert quat_angle(quat, expected) < 1e-2


def test_joint_limits_hold_over_random_targets(kin):
    """Targets all over (and beyond) the reachable space: every solution is within the joint limits, some
    of them on a limit (so the limit was active), and the rest are refused with KinematicsError."""
    rng = np.random.default_rng(0)
    lower, upper = kin.joint_limits("left")
    solved = on_limit = 0
    for _ in range(40):
        target = rng.uniform([-0.9, 0.1, 0.0], [0.3, 0.9, 0.8])
        try:
            q = kin.ik(HOME, "left", target)
        except KinematicsError:
            continue
        solved += 1
        assert np.all(q[:6] >= lower - 1e-9) and np.all(q[:6] <= upper + 1e-9)
        on_limit += bool(np.any(np.minimum(q[:6] - lower, upper - q[:6]) < 1e-3))
    assert solved >= 30 and on_limit >= 1
    with pytest.raises(KinematicsError, match="cannot reach"):
        kin.ik(HOME, "left", [-0.469, 0.5, 1.3])


def test_offset_trajectory_applies_from_start(kin):
    traj = np.stack([HOME + np.r_[np.full(6, 0.01 * t), 0, np.zeros(7)] for t in range(5)])
    out = kin.offset_trajectory(traj, "left", [-0.02, 0, 0, 0, 0, 0], start=2)
    np.testing.assert_array_equal(out[:2], traj[:2])
    for t in range(2, 5):
        np.testing.assert_allclose(kin.fk(out[t], "left")[0] - kin.fk(traj[t], "left")[0], [-0.02, 0, 0], atol=1e-3)


def test_offset_trajectory_holds_the_last_change_where_the_arm_cannot_reach(kin):
    low = HOME.copy()
    low[1] = 0.0  # reaching forward, grip point near the table
    high = HOME.copy()
    high[1:3] = -0.5  # reaching up: 15 cm higher is out of reach
    traj = np.stack([low, low, high, low])
    up = [0, 0, 0.15, 0, 0, 0]
    with pytest.raises(KinematicsError, match="cannot reach"):
        kin.shift_joints(high, "left", up)
    out = kin.offset_trajectory(traj, "left", up)
    np.testing.assert_allclose(out[2] - traj[2], out[1] - traj[1])  # held, not a jump back to no offset
    for t in (0, 1, 3):
        np.testing.assert_allclose(kin.fk(out[t], "left")[0] - kin.fk(traj[t], "left")[0], up[:3], atol=1e-3)
    with pytest.raises(KinematicsError, match="cannot reach"):  # nothing to hold on the first frame
        kin.offset_trajectory(traj, "left", up, start=2)


def test_mjcf_layout_round_trip():
    q16 = to_mjcf_qpos(HOME)
    assert q16.shape == (16,)
    assert q16[6] == pytest.approx(-q16[7]) and q16[6] == pytest.approx(0.058)  # gripper 1.0 = fully open
    np.testing.assert_allclose(from_mjcf_qpos(q16), HOME)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda k: k.fk(np.zeros(13), "left"), "shape"),
        (lambda k: k.fk(HOME, "middle"), "unknown arm"),
        (lambda k: k.ik(HOME, "left", [0.0, 0.5]), "target_pos"),
        (lambda k: k.ik(HOME, "left", [0.0, 0.5, 0.2], [0, 0, 0, 0]), "target_quat"),
        (lambda k: k.offset_joints(HOME, "left", [0.01, 0, 0]), "offset"),
        (lambda k: k.offset_joints(HOME, "left", [2.0, 0, 0, 0, 0, 0]), "cannot reach"),
        (lambda k: k.fk(np.full(14, np.nan), "left"), "non-finite"),
    ],
)
def test_bad_input_names_the_value(kin, call, match):
    with pytest.raises(KinematicsError, match=match):
        call(kin)


def test_agrees_with_sim_gripper_pose(kin):
    from lerobot_orpa.core.tasks import sample_object_pose
    from lerobot_orpa.sim import AlohaSim

    rng = np.random.default_rng(0)
    sim = AlohaSim("AlohaTransferCube-v0")
    sim.reset(sample_object_pose("AlohaTransferCube-v0", rng))
    for _ in range(3):
        action = HOME + np.r_[rng.uniform(-0.3, 0.3, 6), 0, rng.uniform(-0.3, 0.3, 6), 0]
        for _ in range(25):
            sim.step(action)
        for arm in ("left", "right"):
            pos, quat = kin.fk(sim.qpos(), arm)
            sim_pos, sim_quat = sim.gripper_pose(arm)
            np.testing.assert_allclose(pos, sim_pos, atol=1e-4)
            assert quat_angle(quat, sim_quat) < 1e-3


def test_a_turn_follows_one_wrist_branch_and_its_opposite_undoes_it():
    """Benchmark seed 100009's fault (0.223 rad too_ccw, right arm) on its scripted cube demo. Solved fresh
    from each action, the turn's solves flipped between the two wrist solutions (3.1 rad apart), and a
    correction by the opposite turn followed by the fault missed the demo's grip pose by up to 13 cm."""
    from lerobot_orpa.benchmark.config import METHODS, BenchmarkConfig
    from lerobot_orpa.benchmark.run import failure_config
    from lerobot_orpa.envs.failure import draw_episode
    from lerobot_orpa.envs.operator import pose_error
    from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES, StreamShift
    from lerobot_orpa.sim import scripted_trajectory

    failure = failure_config(BenchmarkConfig(), "action_offset", METHODS["orpa_rot_discrete"])
    ep = draw_episode(failure, "AlohaTransferCube-v0", 100009)  # the T+R benchmark cell's draw
    assert (ep.fault.word, ep.fault.arm, round(ep.fault.size, 3)) == ("too_ccw", "right", 0.223)
    kin = AlohaKinematics(*SHIFT_TOLERANCES)
    demo = scripted_trajectory("AlohaTransferCube-v0", ep.object_pose)
    fault, correction = StreamShift(kin, ep.fault.arm, ep.offset), StreamShift(kin, ep.fault.arm, -ep.offset)
    targets, deltas, misses = [], [], []
    for action in demo:
        corrected = action + correction.delta(action)
        deltas.append(fault.delta(corrected).copy())
        targets.append(fault.target)
        miss = pose_error(*kin.fk(corrected + deltas[-1], ep.fault.arm), *kin.fk(action, ep.fault.arm))
        misses.append((np.linalg.norm(miss[:3]), np.linalg.norm(miss[3:])))
    assert np.abs(np.diff(targets, axis=0)).max() < 0.5  # one branch: no 3 rad flips
    assert np.abs(np.diff(deltas, axis=0)).max() <= StreamShift.MAX_RATE_RAD + 1e-9
    misses = np.array(misses)
    assert misses[:, 0].max() < 0.01 and misses[:, 1].max() < 0.05  # within the solver's tolerances
    # corrective data shifts a demo the same way, solved at every frame
    change = kin.offset_trajectory(demo, ep.fault.arm, ep.offset) - demo
    assert np.abs(np.diff(change, axis=0)).max() <= StreamShift.MAX_RATE_RAD + 1e-9
