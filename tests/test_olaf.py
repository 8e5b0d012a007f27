"""act_olaf (Table II's ACT + OLAF): a word moves the grip point by OLAF's fixed candidate step the opposite way (FK
of the actions), whatever size the vector says; no feedback, `good` and pitch words leave ACT's actions
bit-identical; the checkpoint loads through lerobot's make_policy; the benchmark has its row."""

from __future__ import annotations

import json
import sys

import mink
import numpy as np
import pytest
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_policy, make_pre_post_processors
from safetensors.torch import load_file

import lerobot_policy_act_orpa  # noqa: F401
from factories import ROW_KEYS, make_tiny_act
from lerobot_orpa.benchmark.config import METHODS, BenchmarkConfig, TaskCheckpoints
from lerobot_orpa.benchmark.run import MethodCheckpointError, read_method_config, run_benchmark
from lerobot_orpa.core.feedback import DIRECTIONS, FEEDBACK_ARM, FEEDBACK_TOKEN, FEEDBACK_VECTOR, TOKEN_ID
from lerobot_orpa.core.tasks import TRANSFER_CUBE, sample_object_pose
from lerobot_orpa.envs import AlohaOrpaEnv
from lerobot_orpa.errors import OutputExistsError
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.policies.act_ik.make_checkpoint import MakeCheckpointConfig as IkCheckpointConfig
from lerobot_orpa.policies.act_ik.make_checkpoint import make_checkpoint as make_ik_checkpoint
from lerobot_orpa.policies.act_olaf.make_checkpoint import MakeCheckpointConfig, main, make_checkpoint
from lerobot_orpa.policies.act_olaf.modeling_act_olaf import ActOlafPolicy
from lerobot_orpa.policies.frozen_base import PolicyConfigError
from lerobot_orpa.sim import scripted_trajectory

KIN = AlohaKinematics()
STEP, YAW = 0.01, 0.1  # OLAF's candidates: 0.2 of robosuite's OSC_POSE unit action (0.05 m, 0.5 rad)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    root = tmp_path_factory.mktemp("act_olaf")
    base = make_tiny_act(root / "act")
    return {"base": base, "olaf": make_checkpoint(MakeCheckpointConfig(base=str(base), out=str(root / "olaf")))}


def load(path) -> ActOlafPolicy:
    return ActOlafPolicy.from_pretrained(path, config=PreTrainedConfig.from_pretrained(path))


@pytest.fixture(scope="module")
def demo_action():
    return scripted_trajectory(TRANSFER_CUBE, sample_object_pose(TRANSFER_CUBE, np.random.default_rng(0)))[100]


def corrected_joints(policy, joints, **feedback):
    """Joint action after act_olaf's correction of a given joint action (through the normalized space)."""
    n = ((torch.as_tensor(joints).float() - policy.action_offset) / policy.action_scale)[None]
    batch = {k: torch.as_tensor(v).float().reshape(1, -1) for k, v in feedback.items()}
    out = policy.correct(n, batch)
    return (policy.action_offset + policy.action_scale * out[0]).double().numpy(), out is n


@pytest.mark.parametrize("word", ["too_left", "too_right", "too_far", "too_close", "too_high", "too_low"])
def test_a_translation_word_moves_the_grip_point_by_olafs_step_the_opposite_way(checkpoints, demo_action, word):
    policy = load(checkpoints["olaf"])
    joints, _ = corrected_joints(policy, demo_action, **{FEEDBACK_TOKEN: TOKEN_ID[word], FEEDBACK_ARM: 2})
    moved = KIN.fk(joints, "right")[0] - KIN.fk(demo_action, "right")[0]
    np.testing.assert_allclose(moved, -DIRECTIONS[word][:3] * STEP, atol=0.003)  # IK accuracy 3 mm
    np.testing.assert_allclose(joints[:7], demo_action[:7], atol=1e-6)  # the other arm stays
    assert joints[13] == pytest.approx(demo_action[13], abs=1e-6)  # and the gripper


def test_move_left_moves_the_returned_action_left_of_the_bases_whatever_size_is_said(checkpoints):
    """Through select_action and the processors: "too right" (move left) on ACT's own next actions, step by step;
    the vector's 5 cm is not read."""
    policy = load(checkpoints["olaf"])
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(checkpoints["olaf"]))
    base = ACTPolicy.from_pretrained(checkpoints["base"]).eval()
    base_pre, base_post = make_pre_post_processors(base.config, pretrained_path=str(checkpoints["base"]))
    policy.reset()
    base.reset()
    gen = torch.Generator().manual_seed(0)
    word = {FEEDBACK_TOKEN: torch.tensor([[TOKEN_ID["too_right"]]]), FEEDBACK_ARM: torch.tensor([[2]])}
    said = {**word, FEEDBACK_VECTOR: torch.tensor([[0.05, 0, 0, 0, 0, 0]])}
    for t in range(6):
        obs = {
            "observation.state": torch.randn(1, 14, generator=gen) * 0.1,
            "observation.environment_state": torch.rand(1, 7, generator=gen) * 0.2,
        }
        with torch.no_grad():
            ours = post(policy.select_action(pre({**obs, **(said if t % 2 else word)})))[0].double().numpy()
            theirs = base_post(base.select_action(base_pre(obs)))[0].double().numpy()
        moved = KIN.fk(ours, "right")[0] - KIN.fk(theirs, "right")[0]
        np.testing.assert_allclose(moved, [-STEP, 0, 0], atol=0.003)
        np.testing.assert_allclose(ours[:7], theirs[:7], atol=1e-5)


def test_a_turn_word_turns_the_gripper_back_by_olafs_yaw_step(checkpoints, demo_action):
    policy = load(checkpoints["olaf"])
    for word, sign in (("too_cw", 1), ("too_ccw", -1)):
        policy.reset()
        joints, _ = corrected_joints(policy, demo_action, **{FEEDBACK_TOKEN: TOKEN_ID[word], FEEDBACK_ARM: 2})
        q0, q1 = KIN.fk(demo_action, "right")[1], KIN.fk(joints, "right")[1]
        turned = (mink.SO3(q1) @ mink.SO3(q0).inverse()).log()  # world-frame rotation vector
        np.testing.assert_allclose(turned, [0, 0, sign * YAW], atol=0.035)


def test_arm_0_moves_both_grip_points(checkpoints, demo_action):
    policy = load(checkpoints["olaf"])
    joints, _ = corrected_joints(policy, demo_action, **{FEEDBACK_TOKEN: TOKEN_ID["too_far"], FEEDBACK_ARM: 0})
    for arm in ("left", "right"):
        moved = KIN.fk(joints, arm)[0] - KIN.fk(demo_action, arm)[0]
        np.testing.assert_allclose(moved, [0, -STEP, 0], atol=0.003)


@pytest.mark.parametrize("word", ["none", "good", "tilted_up", "tilted_down"])
def test_no_feedback_good_and_pitch_words_leave_acts_action_untouched(checkpoints, demo_action, word):
    """OLAF's candidates are x, y, z and yaw steps: a pitch word has none, so nothing is corrected."""
    _, untouched = corrected_joints(load(checkpoints["olaf"]), demo_action, **{FEEDBACK_TOKEN: TOKEN_ID[word]})
    assert untouched


def test_without_feedback_the_actions_are_the_base_acts_bit_for_bit(checkpoints):
    policy = load(checkpoints["olaf"])
    base = ACTPolicy.from_pretrained(checkpoints["base"]).eval()
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(checkpoints["olaf"]))
    base_pre, _ = make_pre_post_processors(base.config, pretrained_path=str(checkpoints["base"]))
    policy.reset()
    base.reset()
    gen = torch.Generator().manual_seed(1)
    for t in range(8):
        obs = {
            "observation.state": torch.randn(1, 14, generator=gen) * 0.1,
            "observation.environment_state": torch.rand(1, 7, generator=gen) * 0.2,
        }
        fb = {} if t % 2 else {FEEDBACK_TOKEN: torch.tensor([[0.0]]), FEEDBACK_VECTOR: torch.ones(1, 6) * 0.02}
        with torch.no_grad():
            assert torch.equal(policy.select_action(pre({**obs, **fb})), base.select_action(base_pre(obs)))


def test_the_checkpoint_loads_through_lerobots_make_policy_with_the_bases_weights(checkpoints):
    path = checkpoints["olaf"]
    cfg = PreTrainedConfig.from_pretrained(path)
    assert cfg.type == "act_olaf" and cfg.base_config["type"] == "act"
    assert (cfg.translation_step, cfg.yaw_step) == (STEP, YAW)
    cfg.pretrained_path = path
    policy = make_policy(cfg=cfg, env_cfg=AlohaOrpaEnv())
    assert isinstance(policy, ActOlafPolicy)
    base = load_file(checkpoints["base"] / "model.safetensors")
    ours = policy.state_dict()
    assert all(torch.equal(ours[f"base.{k}"], v) for k, v in base.items())
    with pytest.raises(PolicyConfigError, match="act_olaf has nothing to train: make a checkpoint with"):
        cfg.get_optimizer_preset()


def test_make_checkpoint_refuses_a_used_folder_and_a_step_that_is_not_positive(checkpoints, tmp_path):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "file").write_text("x")
    with pytest.raises(OutputExistsError, match="--out"):
        make_checkpoint(MakeCheckpointConfig(base=str(checkpoints["base"]), out=str(tmp_path / "taken")))
    with pytest.raises(PolicyConfigError, match="policy.translation_step=0"):
        make_checkpoint(
            MakeCheckpointConfig(base=str(checkpoints["base"]), out=str(tmp_path / "x"), translation_step=0)
        )
    assert [p.name for p in tmp_path.iterdir()] == ["taken"]


def test_the_documented_make_checkpoint_command_writes_a_loadable_checkpoint(
    checkpoints, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "olaf"
    monkeypatch.setattr(
        sys, "argv", ["make_checkpoint", f"--base={checkpoints['base']}", f"--out={out}", "--translation_step=0.02"]
    )
    main()
    assert f"act_olaf checkpoint written to {out}" in capsys.readouterr().out
    assert PreTrainedConfig.from_pretrained(out).translation_step == 0.02


def test_the_olaf_method_refuses_another_policy_type(checkpoints, tmp_path):
    ik = make_ik_checkpoint(IkCheckpointConfig(base=str(checkpoints["base"]), out=str(tmp_path / "ik")))
    with pytest.raises(MethodCheckpointError, match=r"checkpoints\.olaf=.* is a 'act_ik' policy; olaf needs"):
        read_method_config(str(ik), "olaf", METHODS["olaf"])


def test_the_benchmark_has_an_act_olaf_row_that_matches_act_without_feedback(checkpoints, tmp_path, capsys):
    cfg = BenchmarkConfig(
        tasks=[TaskCheckpoints(TRANSFER_CUBE, {"act": str(checkpoints["base"]), "olaf": str(checkpoints["olaf"])})],
        conditions=["action_offset"],
        quick=True,
        output_dir=str(tmp_path / "out"),
    )
    out = run_benchmark(cfg)
    rows = json.loads((out / "results.json").read_text())["rows"]
    olaf = [r for r in rows if r["method"] == "ACT+OLAF"]
    assert {(r["feedback"], r["data_type"], r["condition"]) for r in olaf} == {
        ("--", "translation", "none"),
        ("--", "translation", "action_offset"),
    }
    assert all(set(r) >= ROW_KEYS and r["n_episodes"] == 2 for r in olaf)
    assert any(line.startswith("ACT+OLAF ") for line in capsys.readouterr().out.splitlines())
    episodes = json.loads((out / "episodes.json").read_text())
    none = {(e["method"], e["seed"]): (e["success"], e["sum_reward"]) for e in episodes if e["condition"] == "none"}
    assert all(none["olaf", seed] == none["act", seed] for _, seed in none)
