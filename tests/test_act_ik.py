"""act_ik: a word moves the grip point by the configured size the opposite way (FK of the actions); no
feedback leaves ACT's actions bit-identical; make_checkpoint writes a checkpoint lerobot loads."""

from __future__ import annotations

import mink
import numpy as np
import pytest
import torch
from hypothesis import example, given, settings
from hypothesis import strategies as st
from lerobot.configs import PreTrainedConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors

import lerobot_policy_act_orpa  # noqa: F401
from factories import make_tiny_act
from lerobot_orpa.core.feedback import (
    DIRECTIONS,
    FEEDBACK_ARM,
    FEEDBACK_TOKEN,
    FEEDBACK_UTTERANCE,
    FEEDBACK_VECTOR,
    TOKEN_ID,
)
from lerobot_orpa.core.robot import ARM_JOINTS
from lerobot_orpa.core.tasks import sample_object_pose
from lerobot_orpa.errors import OutputExistsError
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.policies.act_ik.make_checkpoint import MakeCheckpointConfig, make_checkpoint
from lerobot_orpa.policies.act_ik.modeling_act_ik import ActIkPolicy
from lerobot_orpa.policies.frozen_base import PolicyConfigError
from lerobot_orpa.sim import scripted_trajectory


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    root = tmp_path_factory.mktemp("act_ik")
    base = make_tiny_act(root / "act")
    out = {"base": base}
    for mode in ("discrete", "continuous"):
        out[mode] = make_checkpoint(
            MakeCheckpointConfig(
                base=str(base), out=str(root / mode), offset_size=0.02, rotation_size=0.1, feedback_mode=mode
            )
        )
    out["tracking"] = make_checkpoint(
        MakeCheckpointConfig(base=str(base), out=str(root / "tracking"), joint_offset="tracking")
    )
    return out


def load(path) -> ActIkPolicy:
    return ActIkPolicy.from_pretrained(path, config=PreTrainedConfig.from_pretrained(path))


@pytest.fixture(scope="module")
def demo_action():
    task = "AlohaTransferCube-v0"
    return scripted_trajectory(task, sample_object_pose(task, np.random.default_rng(0)))[100]


def corrected_joints(policy, joints, **feedback):
    """Joint action after act_ik's correction of a given joint action (through the normalized space)."""
    n = ((torch.as_tensor(joints).float() - policy.action_offset) / policy.action_scale)[None]
    batch = {k: torch.as_tensor(v).float().reshape(1, -1) for k, v in feedback.items()}
    out = policy.correct(n, batch)
    return (policy.action_offset + policy.action_scale * out[0]).double().numpy(), out is n


KIN = AlohaKinematics()


@pytest.mark.parametrize("word", ["too_left", "too_right", "too_far", "too_close", "too_high", "too_low"])
def test_a_word_moves_the_gripper_the_opposite_way_by_offset_size(checkpoints, demo_action, word):
    policy = load(checkpoints["discrete"])
    joints, _ = corrected_joints(policy, demo_action, **{FEEDBACK_TOKEN: TOKEN_ID[word], FEEDBACK_ARM: 1})
    moved = KIN.fk(joints, "left")[0] - KIN.fk(demo_action, "left")[0]
    np.testing.assert_allclose(moved, -DIRECTIONS[word][:3] * 0.02, atol=0.004)  # IK accuracy 3 mm
    np.testing.assert_allclose(joints[7:], demo_action[7:], atol=1e-6)  # the other arm stays
    assert joints[6] == pytest.approx(demo_action[6], abs=1e-6)  # and the gripper


def _count_solves(policy) -> list:
    solves, solve = [], policy.kinematics.shift_joints

    def counted(*args, **kw):
        solves.append(args)
        return solve(*args, **kw)

    policy.kinematics.shift_joints = counted
    return solves


def test_tracking_re_solves_a_held_word_only_as_the_arm_moves_and_stays_on_size(checkpoints):
    """joint_offset=tracking shares the fault's StreamShift: far fewer IK solves than steps, each step on size."""
    task = "AlohaTransferCube-v0"
    actions = scripted_trajectory(task, sample_object_pose(task, np.random.default_rng(1)))[:200]
    policy = load(checkpoints["tracking"])
    solves = _count_solves(policy)
    for a in actions:
        joints, _ = corrected_joints(policy, a, **{FEEDBACK_TOKEN: TOKEN_ID["too_far"], FEEDBACK_ARM: 2})
        moved = KIN.fk(joints, "right")[0] - KIN.fk(a, "right")[0]
        np.testing.assert_allclose(moved, -DIRECTIONS["too_far"][:3] * 0.02, atol=0.005)  # 3 mm IK + re-use
    assert 1 < len(solves) < len(actions) // 2, len(solves)
    joints, _ = corrected_joints(policy, actions[-1], **{FEEDBACK_TOKEN: TOKEN_ID["too_close"], FEEDBACK_ARM: 2})
    moved = KIN.fk(joints, "right")[0] - KIN.fk(actions[-1], "right")[0]  # a new word is solved at once
    np.testing.assert_allclose(moved, -DIRECTIONS["too_close"][:3] * 0.02, atol=0.004)


def test_fixed_holds_the_joint_change_solved_when_the_word_came_and_the_grip_point_drifts(checkpoints):
    """The paper's baseline (the default): one IK solve per word, the same joint change on every later action."""
    task = "AlohaTransferCube-v0"
    actions = scripted_trajectory(task, sample_object_pose(task, np.random.default_rng(1)))[25:160]
    policy = load(checkpoints["discrete"])
    assert policy.config.joint_offset == "fixed"
    solves = _count_solves(policy)
    changes, moved = [], []
    for a in actions:
        joints, _ = corrected_joints(policy, a, **{FEEDBACK_TOKEN: TOKEN_ID["too_left"], FEEDBACK_ARM: 2})
        changes.append(joints - a)
        moved.append(KIN.fk(joints, "right")[0] - KIN.fk(a, "right")[0])
    assert len(solves) == 1
    np.testing.assert_allclose(changes, np.broadcast_to(changes[0], np.shape(changes)), atol=1e-5)  # float32 round trip
    np.testing.assert_allclose(moved[0], -DIRECTIONS["too_left"][:3] * 0.02, atol=0.004)  # on size where solved
    drift = np.linalg.norm(np.asarray(moved) - moved[0], axis=1).max()
    assert drift > 0.01, drift  # the arm moved on: the same joint change now also lifts the grip point
    corrected_joints(policy, actions[-1], **{FEEDBACK_TOKEN: TOKEN_ID["too_far"], FEEDBACK_ARM: 2})
    assert len(solves) == 2  # a new word is solved again


def test_rotation_word_turns_the_gripper_back(checkpoints, demo_action):
    policy = load(checkpoints["discrete"])
    joints, _ = corrected_joints(policy, demo_action, **{FEEDBACK_TOKEN: TOKEN_ID["too_cw"], FEEDBACK_ARM: 2})
    q0, q1 = KIN.fk(demo_action, "right")[1], KIN.fk(joints, "right")[1]
    turned = (mink.SO3(q1) @ mink.SO3(q0).inverse()).log()  # world-frame rotation vector
    np.testing.assert_allclose(turned, [0, 0, 0.1], atol=0.035)  # too_cw -> turned counter-clockwise


def test_continuous_moves_by_minus_the_vector_and_arm_0_moves_both(checkpoints, demo_action):
    policy = load(checkpoints["continuous"])
    vector = np.array([0.01, -0.015, 0.0, 0, 0, 0])
    joints, _ = corrected_joints(
        policy, demo_action, **{FEEDBACK_TOKEN: TOKEN_ID["too_right"], FEEDBACK_VECTOR: vector, FEEDBACK_ARM: 0}
    )
    for arm in ("left", "right"):
        moved = KIN.fk(joints, arm)[0] - KIN.fk(demo_action, arm)[0]
        np.testing.assert_allclose(moved, -vector[:3], atol=0.004)
    _, untouched = corrected_joints(policy, demo_action, **{FEEDBACK_TOKEN: TOKEN_ID["too_right"], FEEDBACK_ARM: 1})
    assert untouched  # continuous mode with no vector: nothing to move


def test_no_feedback_or_good_is_bit_identical_to_the_base(checkpoints):
    policy = load(checkpoints["discrete"])
    base = ACTPolicy.from_pretrained(checkpoints["base"]).eval()
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(checkpoints["discrete"]))
    base_pre, _ = make_pre_post_processors(base.config, pretrained_path=str(checkpoints["base"]))
    policy.reset()
    base.reset()
    gen = torch.Generator().manual_seed(0)
    for t in range(8):
        obs = {
            "observation.state": torch.randn(1, 14, generator=gen) * 0.1,
            "observation.environment_state": torch.rand(1, 7, generator=gen) * 0.2,
        }
        fb = {FEEDBACK_TOKEN: torch.tensor([[0.0 if t % 2 else 1.0]])}  # none / good
        with torch.no_grad():
            ours = policy.select_action(pre({**obs, **fb}))
            theirs = base.select_action(base_pre(obs))
        assert torch.equal(ours, theirs)


@st.composite
def finite_vectors(draw) -> torch.Tensor:
    """6 values finite in their own precision, float32 or float64, of any size it holds (1e300 included)."""
    dtype = draw(st.sampled_from([torch.float32, torch.float64]))
    floats = st.floats(allow_nan=False, allow_infinity=False, width=32 if dtype == torch.float32 else 64)
    return torch.tensor(draw(st.lists(floats, min_size=6, max_size=6)), dtype=dtype)


@pytest.fixture(scope="module")
def loaded(checkpoints) -> dict:
    """mode -> (policy, preprocessor), loaded once for the property test's examples."""
    out = {}
    for mode in ("discrete", "continuous", "tracking"):
        policy = load(checkpoints[mode])
        out[mode] = policy, make_pre_post_processors(policy.config, pretrained_path=str(checkpoints[mode]))[0]
    return out


@settings(max_examples=20, deadline=None)
@given(
    mode=st.sampled_from(["discrete", "continuous", "tracking"]),
    token=st.integers(0, 11),
    arm=st.integers(0, 2),
    vector=finite_vectors(),
    seed=st.integers(0, 1000),
)
@example(mode="continuous", token=2, arm=0, vector=torch.tensor([1e20, 0, 0, 0, 0, 0]), seed=0)
@example(
    mode="continuous", token=8, arm=2, vector=torch.tensor([0, -1e300, 0, 0, 0, 1e300], dtype=torch.float64), seed=1
)
@example(mode="continuous", token=0, arm=1, vector=torch.tensor([0.01, 0, 0, 0, 0, 0]), seed=2)
def test_any_finite_feedback_gives_finite_actions(loaded, mode, token, arm, vector, seed):
    """The vector is clipped to feedback.VECTOR_LIMIT before the IK; token none is the base's own action."""
    policy, pre = loaded[mode]
    gen = torch.Generator().manual_seed(seed)
    obs = {
        "observation.state": torch.randn(14, generator=gen) * 0.1,
        "observation.environment_state": torch.rand(7, generator=gen) * 0.2,
    }
    fb = {FEEDBACK_TOKEN: torch.tensor([token]), FEEDBACK_VECTOR: vector, FEEDBACK_ARM: torch.tensor([arm])}
    policy.reset()
    plain = policy.select_action(pre(obs))
    for predict in (policy.select_action, policy.predict_action_chunk):
        policy.reset()
        action = predict(pre({**obs, **fb}))
        assert torch.isfinite(action).all()
        if token == TOKEN_ID["none"]:
            assert torch.equal(action if action.dim() == 2 else action[:, 0], plain)


def test_feedback_changes_the_next_action(checkpoints):
    policy = load(checkpoints["discrete"])
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(checkpoints["discrete"]))
    obs = {"observation.state": torch.zeros(1, 14), "observation.environment_state": torch.zeros(1, 7)}
    policy.reset()
    plain = policy.select_action(pre(obs))
    policy.reset()
    fed = policy.select_action(pre({**obs, FEEDBACK_TOKEN: torch.tensor([[2.0]]), FEEDBACK_ARM: torch.tensor([[1.0]])}))
    assert not torch.equal(plain, fed)
    assert torch.equal(plain[:, 7:], fed[:, 7:])  # only the left arm's joints change


def test_make_checkpoint_writes_act_ik_and_refuses_to_overwrite(checkpoints, tmp_path):
    config = PreTrainedConfig.from_pretrained(checkpoints["discrete"])
    assert config.type == "act_ik" and config.offset_size == 0.02 and config.base_config["type"] == "act"
    assert config.joint_offset == "fixed"
    assert set(config.input_features) == {"observation.state", "observation.environment_state"}
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "file").write_text("x")
    with pytest.raises(OutputExistsError, match="--out"):
        make_checkpoint(MakeCheckpointConfig(base=str(checkpoints["base"]), out=str(tmp_path / "taken")))
    with pytest.raises(PolicyConfigError, match="policy.feedback_mode"):
        make_checkpoint(
            MakeCheckpointConfig(base=str(checkpoints["base"]), out=str(tmp_path / "x"), feedback_mode="loud")
        )
    with pytest.raises(PolicyConfigError, match="policy.joint_offset"):
        make_checkpoint(
            MakeCheckpointConfig(base=str(checkpoints["base"]), out=str(tmp_path / "x"), joint_offset="often")
        )
    assert not (tmp_path / "x").exists() and [p.name for p in tmp_path.iterdir()] == ["taken"]


def test_the_documented_make_checkpoint_command_writes_a_loadable_checkpoint(
    checkpoints, tmp_path, monkeypatch, capsys
):
    """The command's entry point and parser in this process (the pipeline's act_ik stages run the command)."""
    import sys

    from lerobot_orpa.policies.act_ik.make_checkpoint import main

    out = tmp_path / "ik"
    monkeypatch.setattr(
        sys, "argv", ["make_checkpoint", f"--base={checkpoints['base']}", f"--out={out}", "--feedback_mode=continuous"]
    )
    main()
    assert f"act_ik checkpoint written to {out}" in capsys.readouterr().out
    config = PreTrainedConfig.from_pretrained(out)
    assert config.type == "act_ik" and config.feedback_mode == "continuous"


def test_a_word_said_again_moves_the_gripper_as_far_again_good_holds_and_clear_restores(checkpoints, demo_action):
    """Numbered utterances compose: too_left twice is 4 cm, `good` keeps it, `none` is the base's action."""
    policy = load(checkpoints["discrete"])

    def said(word: str, utterance: int):
        return corrected_joints(
            policy, demo_action, **{FEEDBACK_TOKEN: TOKEN_ID[word], FEEDBACK_ARM: 1, FEEDBACK_UTTERANCE: utterance}
        )

    for utterance, word, times in ((1, "too_left", 1), (1, "too_left", 1), (2, "too_left", 2), (3, "good", 2)):
        joints, _ = said(word, utterance)
        moved = KIN.fk(joints, "left")[0] - KIN.fk(demo_action, "left")[0]
        np.testing.assert_allclose(moved, -DIRECTIONS["too_left"][:3] * 0.02 * times, atol=0.004)
    _, untouched = said("none", 4)
    assert untouched


@pytest.mark.parametrize("off", ["left", "right"])
def test_a_word_naming_no_arm_moves_only_the_arm_off_its_last_command(checkpoints, demo_action, off):
    """The state one step after an action shows the `off` arm 0.1 rad a joint away from it (an execution error):
    too_left with arm 0 then moves that arm's grip point alone, as if it had been named."""
    policy = load(checkpoints["discrete"])
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(checkpoints["discrete"]))
    env_state = torch.zeros(1, 7)
    first = pre({"observation.state": torch.zeros(1, 14), "observation.environment_state": env_state})
    base = ACTPolicy.from_pretrained(checkpoints["base"]).eval()
    policy.reset()
    sent = post(policy.select_action(first))
    base.select_action(first)  # the base at the same place in its chunk queue
    state = sent.clone()
    state[0, ARM_JOINTS[off]] += 0.1
    word = {
        FEEDBACK_TOKEN: torch.tensor([[TOKEN_ID["too_left"] * 1.0]]),
        FEEDBACK_ARM: torch.tensor([[0.0]]),
        FEEDBACK_UTTERANCE: torch.tensor([[1.0]]),
    }
    batch = pre({"observation.state": state, "observation.environment_state": env_state, **word})
    corrected = post(policy.select_action(batch))[0].double().numpy()
    plain = post(base.select_action(batch))[0].double().numpy()
    other = "left" if off == "right" else "right"
    np.testing.assert_array_equal(corrected[ARM_JOINTS[other]], plain[ARM_JOINTS[other]])
    moved = KIN.fk(corrected, off)[0] - KIN.fk(plain, off)[0]
    np.testing.assert_allclose(moved, -DIRECTIONS["too_left"][:3] * 0.02, atol=0.004)
