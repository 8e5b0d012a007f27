"""The domain core: numpy alone, one fault type, rotations with MuJoCo's and mink's own bits."""

import subprocess
import sys

import mink
import mujoco
import numpy as np
import pytest

from lerobot_orpa.core import INSERTION, TRANSFER_CUBE, Fault, FaultError, rotation
from lerobot_orpa.core.feedback import ROTATIONS, TOKEN_ID
from lerobot_orpa.core.ledger import FeedbackLedger, Request
from lerobot_orpa.core.robot import ARM_JOINTS, arm_off_command
from lerobot_orpa.core.tasks import SAMPLING_RANGES, TaskError, object_slice, phase_step, sample_object_pose
from lerobot_orpa.errors import ConfigError, OrpaError


def test_importing_the_core_loads_neither_lerobot_torch_mujoco_nor_gym_aloha():
    code = (
        "import sys, lerobot_orpa.core, lerobot_orpa.core.feedback, lerobot_orpa.core.fault\n"
        "heavy = {'torch', 'lerobot', 'mujoco', 'mink', 'gym_aloha', 'dm_control', 'gymnasium'}\n"
        "print(sorted(heavy & {m.split('.')[0] for m in sys.modules}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_rotations_have_mujocos_and_minks_bits():
    rng = np.random.default_rng(0)
    for i in range(500):
        a, b = rng.normal(size=4), rng.normal(size=4)
        expected = np.zeros(4)
        mujoco.mju_mulQuat(expected, a, b)
        assert np.array_equal(rotation.quat_mul(a, b), expected)
        rpy = rng.uniform(-np.pi, np.pi, 3) * (i % 4 != 0)  # every fourth: no turn at all
        assert np.array_equal(rotation.from_rpy(*rpy), mink.SO3.from_rpy_radians(*rpy).wxyz)
        q = a / np.linalg.norm(a)
        matrix = np.zeros(9)
        mujoco.mju_quat2Mat(matrix, q)
        assert np.array_equal(rotation.to_matrix(q), matrix.reshape(3, 3))
        axis, angle = np.eye(3)[i % 3], float(rpy[0])
        expected = np.zeros(4)
        mujoco.mju_axisAngle2Quat(expected, axis, angle)
        assert np.array_equal(rotation.axis_angle(axis, angle), expected)


def test_a_fault_is_its_words_direction_times_its_size_and_says_its_word():
    fault = Fault("too_left", 0.02, "right")
    np.testing.assert_array_equal(fault.offset, [-0.02, 0, 0, 0, 0, 0])
    feedback = fault.feedback()
    assert (feedback.token, feedback.arm, fault.unit) == ("too_left", 2, "m")
    np.testing.assert_allclose(feedback.vector, fault.offset)
    assert Fault("too_cw", 0.1, "left").unit == "rad"
    good = Fault("good", 0.0, "both")
    assert good.good and not good.offset.any() and good.feedback().token == "good"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"word": "too_sideways", "size": 0.02, "arm": "left"}, "fault word 'too_sideways'"),
        ({"word": "too_left", "size": float("nan"), "arm": "left"}, "fault size nan"),
        ({"word": "too_left", "size": -0.01, "arm": "left"}, "fault size -0.01"),
        ({"word": "too_left", "size": 0.02, "arm": "both"}, "fault arm 'both'"),
        ({"word": "good", "size": 0.0, "arm": "left"}, "fault arm 'left' for word 'good'"),
    ],
)
def test_a_fault_that_cannot_be_applied_names_the_field(kwargs, match):
    with pytest.raises(FaultError, match=match):
        Fault(**kwargs)
    assert issubclass(FaultError, OrpaError) and issubclass(FaultError, ValueError)


@pytest.mark.parametrize(("task", "arm"), [(TRANSFER_CUBE, "left"), (INSERTION, "left"), (INSERTION, "right")])
@pytest.mark.parametrize("word", ["too_far", "too_ccw"])
def test_displacing_moves_the_arms_object_only_and_one_row_equals_a_sequences_row(task, arm, word):
    pose = sample_object_pose(task, np.random.default_rng(3))
    fault = Fault(word, 0.3 if word in ROTATIONS else 0.02, arm)
    moved = fault.displace(pose, task)
    s = object_slice(task, arm)
    untouched = np.ones(len(pose), bool)
    untouched[s] = False
    np.testing.assert_array_equal(moved[untouched], pose[untouched])
    np.testing.assert_allclose(moved[s][:3], pose[s][:3] + fault.offset[:3])
    expected = rotation.rotate(pose[s][3:], fault.offset[3:])
    np.testing.assert_array_equal(moved[s][3:], expected)
    np.testing.assert_array_equal(fault.displace(np.stack([pose, pose]), task)[1], moved)


def test_beyond_range_puts_the_object_past_the_sampling_edge_the_word_points_to():
    pose = sample_object_pose(INSERTION, np.random.default_rng(0))
    (x_lo, _), (_, y_hi), _ = SAMPLING_RANGES["socket"]
    assert Fault("too_left", 0.03, "left").beyond_range(pose, INSERTION)[7] == pytest.approx(x_lo - 0.03)
    assert Fault("too_far", 0.03, "left").beyond_range(pose, INSERTION)[8] == pytest.approx(y_hi + 0.03)
    turned = Fault("too_ccw", 0.2, "right").beyond_range(pose, INSERTION)
    np.testing.assert_allclose(turned[3:7], rotation.axis_angle((0, 0, 1), 0.2))


def test_phases_and_tasks_refuse_unknown_names_with_the_flag():
    assert phase_step(TRANSFER_CUBE, "start") == 0 and phase_step(INSERTION, "insert") == 270
    with pytest.raises(TaskError, match="unknown --start_phase='wave'"):
        phase_step(TRANSFER_CUBE, "wave")
    with pytest.raises(ConfigError, match="--task='AlohaJuggle-v0' is an unknown task"):
        sample_object_pose("AlohaJuggle-v0", np.random.default_rng(0))


def test_the_ledger_counts_new_utterances_holds_on_good_and_clears_on_none():
    ledger = FeedbackLedger()
    left, high = TOKEN_ID["too_left"], TOKEN_ID["too_high"]
    zeros = np.zeros(6)
    assert ledger.hear(left, zeros, 1, 1)
    assert not ledger.hear(left, zeros, 1, 1)  # the latched channel repeats it: nothing new
    assert ledger.hear(left, zeros, 1, 2)  # said again
    assert ledger.hear(high, zeros, 2, 3)
    assert ledger.requests == {Request(left, 1, (0.0,) * 6): 2, Request(high, 2, (0.0,) * 6): 1}
    assert not ledger.hear(TOKEN_ID["good"], zeros, 0, 4)
    assert sum(ledger.requests.values()) == 3
    assert ledger.hear(TOKEN_ID["none"], zeros, 0, 5)
    assert ledger.requests == {}


def test_a_channel_that_numbers_no_utterances_replaces_the_request_instead():
    ledger = FeedbackLedger()
    ledger.hear(TOKEN_ID["too_left"], np.zeros(6), 1, 0)
    ledger.hear(TOKEN_ID["too_far"], np.zeros(6), 1, 0)
    assert ledger.requests == {Request(TOKEN_ID["too_far"], 1, (0.0,) * 6): 1}


def test_the_arm_off_its_command_is_the_one_whose_joints_sit_clearly_further_from_it():
    command = np.linspace(-1.0, 1.0, 14)
    state = command.copy()
    state[ARM_JOINTS["right"]] += 0.03  # an execution error on the right arm
    state[ARM_JOINTS["left"]] += 0.004  # the left arm's own lag
    assert arm_off_command(state, command) == "right"
    state[ARM_JOINTS["left"]] += 0.02  # now over two thirds of the right arm's gap: it cannot tell
    assert arm_off_command(state, command) is None
    assert arm_off_command(command + 0.001, command) is None  # both follow their commands


def test_a_word_naming_no_arm_is_asked_of_the_arm_unnamed_gives_once_per_utterance():
    ledger, calls = FeedbackLedger(), []

    def unnamed():
        calls.append(1)
        return 2

    left, zeros = TOKEN_ID["too_left"], np.zeros(6)
    assert ledger.hear(left, zeros, 0, 1, unnamed)
    assert not ledger.hear(left, zeros, 0, 1, unnamed)  # the latched repeat is not resolved again
    assert ledger.hear(left, zeros, 1, 2, unnamed)  # a named arm is its own
    assert ledger.requests == {Request(left, 2, (0.0,) * 6): 1, Request(left, 1, (0.0,) * 6): 1}
    assert len(calls) == 1
