"""The shared sim API: scripted demos succeed, rendering is only what was asked for, seeds reproduce."""

import numpy as np
import pytest

from lerobot_orpa.core import Fault
from lerobot_orpa.core.tasks import INSERTION, PHASES, TASKS, TRANSFER_CUBE, sample_object_pose
from lerobot_orpa.errors import OrpaError
from lerobot_orpa.sim import AlohaSim, EEPerturbation, scripted_trajectory
from lerobot_orpa.sim.scripted import replay


@pytest.mark.parametrize("task", TASKS)
def test_scripted_demos_succeed_on_at_least_9_of_10_seeds(task):
    successes = []
    for seed in range(10):
        pose = sample_object_pose(task, np.random.default_rng(seed))
        actions = scripted_trajectory(task, pose)
        assert actions.shape == (400, 14)
        successes.append(replay(task, pose, actions)[1])
    assert sum(successes) >= 9, successes


@pytest.mark.parametrize("seed", [1, 8, 25])  # cubes whose demos once ended on the (roll, rotate) = (-pi, pi) branch
def test_transfer_demos_stay_on_one_wrist_branch(seed):
    """A demo whose forearm roll and wrist rotate end up at +-pi is the same grasp in other joints: a second
    mode in the demos that ACT averages into a miss."""
    actions = scripted_trajectory(TRANSFER_CUBE, sample_object_pose(TRANSFER_CUBE, np.random.default_rng(seed)))
    roll, right_rotate = actions[:, [3, 10]], actions[:, 12]
    assert np.abs(roll).max() < 0.5, np.abs(roll).max(axis=0)
    assert np.abs(right_rotate).max() < 0.5, np.abs(right_rotate).max()


def test_transfer_success_requires_the_left_gripper_to_hold_the_cube():
    pose = sample_object_pose(TRANSFER_CUBE, np.random.default_rng(3))
    actions = scripted_trajectory(TRANSFER_CUBE, pose)
    rewards, success = replay(TRANSFER_CUBE, pose, actions)
    assert success and rewards[-1] == 4
    # The left gripper never closing: the right arm alone lifts the cube (reward 2), never a transfer.
    no_left = actions.copy()
    no_left[:, 6] = 1.0
    rewards, success = replay(TRANSFER_CUBE, pose, no_left)
    assert not success and 4 not in rewards and 2 in rewards


def test_sample_object_pose_in_gym_aloha_ranges():
    rng = np.random.default_rng(0)
    cubes = np.stack([sample_object_pose(TRANSFER_CUBE, rng) for _ in range(200)])
    assert cubes.shape == (200, 7)
    assert (cubes[:, 0] >= 0).all() and (cubes[:, 0] <= 0.2).all()
    assert (cubes[:, 1] >= 0.4).all() and (cubes[:, 1] <= 0.6).all()
    np.testing.assert_array_equal(cubes[:, 2:], np.tile([0.05, 1, 0, 0, 0], (200, 1)))
    ins = np.stack([sample_object_pose(INSERTION, rng) for _ in range(200)])
    assert ins.shape == (200, 14)
    assert (ins[:, 0] >= 0.1).all() and (ins[:, 0] <= 0.2).all()  # peg right of centre
    assert (ins[:, 7] >= -0.2).all() and (ins[:, 7] <= -0.1).all()  # socket left


def test_same_seed_same_pose_same_trajectory():
    poses = [sample_object_pose(INSERTION, np.random.default_rng(7)) for _ in range(2)]
    np.testing.assert_array_equal(poses[0], poses[1])
    a, b = (scripted_trajectory(INSERTION, p) for p in poses)
    np.testing.assert_array_equal(a, b)
    other = scripted_trajectory(INSERTION, sample_object_pose(INSERTION, np.random.default_rng(8)))
    assert np.abs(other - a).max() > 1e-3


def test_render_returns_only_requested_cameras_at_requested_size():
    pose = sample_object_pose(TRANSFER_CUBE, np.random.default_rng(0))
    sim = AlohaSim(TRANSFER_CUBE, cameras=("top", "angle"), height=48, width=64)
    sim.reset(pose)
    images = sim.render()
    assert set(images) == {"top", "angle"}
    for img in images.values():
        assert img.shape == (48, 64, 3) and img.dtype == np.uint8 and img.std() > 0
    blind = AlohaSim(TRANSFER_CUBE)
    blind.reset(pose)
    assert blind.render() == {}


def test_fast_quality_turns_off_shadows_and_msaa_only_on_its_own_model():
    fast = AlohaSim(TRANSFER_CUBE, render_quality="fast")
    stock = AlohaSim(TRANSFER_CUBE, render_quality="faithful")
    assert not fast.physics.model.light_castshadow.any() and fast.physics.model.vis.quality.offsamples == 0
    assert stock.physics.model.light_castshadow.any() and stock.physics.model.vis.quality.offsamples == 4


def test_sim_follows_gym_aloha_conventions():
    pose = sample_object_pose(INSERTION, np.random.default_rng(1))
    sim = AlohaSim(INSERTION)
    sim.reset(pose)
    np.testing.assert_array_equal(sim.env_state(), pose)
    q = sim.qpos()
    assert q.shape == (14,) and 0.05 < q[6] < 0.15 and 0.05 < q[13] < 0.15  # normalized grippers
    hold = q.copy()
    hold[[6, 13]] = 1.0  # open both grippers
    for _ in range(50):
        sim.step(hold)
    assert sim.qpos()[6] > 0.9 and sim.qpos()[13] > 0.9
    pos, quat = sim.gripper_pose("left")
    assert pos[0] < 0 and abs(np.linalg.norm(quat) - 1) < 1e-9
    assert sim.reward() == 0 and not sim.is_success()


def test_perturbation_offsets_the_arm_and_keeps_the_timing():
    task = TRANSFER_CUBE
    pose = sample_object_pose(task, np.random.default_rng(2))
    ref = scripted_trajectory(task, pose)
    start = dict(PHASES[task])["descend"]
    pert = EEPerturbation(Fault("too_left", 0.03, "right"), start_step=start)
    bad = scripted_trajectory(task, pose, pert)
    np.testing.assert_array_equal(bad[: start - 1], ref[: start - 1])
    sims = []
    for actions in (ref, bad):
        sim = AlohaSim(task)
        sim.reset(pose)
        for a in actions[: start + 30]:
            sim.step(a)
        sims.append(sim.gripper_pose("right")[0])
    shift = sims[1] - sims[0]
    assert shift[0] == pytest.approx(-0.03, abs=0.008) and np.abs(shift[1:]).max() < 0.008


def test_a_perturbed_plan_moves_the_other_arm_as_in_the_reference():
    """The handover grip is planned from the cube in hand; a right-arm offset moves that cube, but the
    left arm keeps the reference's plan, so a corrective pair differs only by the offset."""
    task = TRANSFER_CUBE
    pose = sample_object_pose(task, np.random.default_rng(0))
    ref = scripted_trajectory(task, pose)
    bad = scripted_trajectory(task, pose, EEPerturbation(Fault("too_far", 0.03, "right")))
    assert np.abs(bad[:, 7:13] - ref[:, 7:13]).max() > 0.05
    assert np.abs(bad[:, :6] - ref[:, :6]).max() < 0.1


def _left_grip_at(task, pose, actions, step):
    sim = AlohaSim(task)
    sim.reset(pose)
    for a in actions[:step]:
        sim.step(a)
    return sim.gripper_pose("left")[0]


def test_the_idle_left_arm_takes_a_different_path_in_each_transfer_demo():
    task, step = TRANSFER_CUBE, dict(PHASES[TRANSFER_CUBE])["grasp"]
    grips = []
    for seed in range(4):
        pose = sample_object_pose(task, np.random.default_rng(seed))
        grips.append(_left_grip_at(task, pose, scripted_trajectory(task, pose), step))
    spread = np.ptp(np.asarray(grips), axis=0)
    assert spread.max() > 0.01 and spread.max() < 0.12, spread


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: AlohaSim("AlohaPushT-v0"), "unknown task"),
        (lambda: AlohaSim(TRANSFER_CUBE, cameras=("nope",)), "unknown cameras"),
        (lambda: AlohaSim(TRANSFER_CUBE, render_quality="best"), "render_quality"),
        (lambda: AlohaSim(TRANSFER_CUBE).reset(np.zeros(14)), "object_pose"),
        (lambda: sample_object_pose("x", np.random.default_rng(0)), "unknown task"),
        (lambda: EEPerturbation(Fault("too_left", 0.03, "middle")), "arm"),
        (lambda: EEPerturbation(Fault("too_left", float("nan"), "left")), "size"),
        (lambda: EEPerturbation(Fault("too_left", 0.03, "left"), start_step=400), "start_step"),
    ],
)
def test_bad_input_names_the_field(call, match):
    with pytest.raises(OrpaError, match=match):
        call()
