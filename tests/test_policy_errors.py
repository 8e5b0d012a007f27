"""What a user sees when act_orpa / act_ik get bad input: the policy's own message, naming the flag or file and the
fix, through lerobot-train / lerobot-eval (in subprocess) and the Python API; and never a non-finite action."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.policies.factory import make_pre_post_processors

from factories import ENV_DIM, STATE_DIM, dataset_features, feedback_frame, make_tiny_act, write_dataset
from lerobot_orpa.core.feedback import FEEDBACK_ARM, FEEDBACK_TOKEN, FEEDBACK_VECTOR, TOKEN_ID, Feedback, FeedbackError
from lerobot_orpa.errors import OrpaError
from lerobot_orpa.policies.act_ik.configuration_act_ik import ActIkConfig
from lerobot_orpa.policies.act_ik.make_checkpoint import MakeCheckpointConfig, make_checkpoint
from lerobot_orpa.policies.act_ik.modeling_act_ik import ActIkPolicy
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig
from lerobot_orpa.policies.act_orpa.modeling_act_orpa import ActOrpaPolicy
from lerobot_orpa.policies.act_orpa.processor_act_orpa import make_act_orpa_pre_post_processors
from lerobot_orpa.policies.frozen_base import (
    BasePolicyError,
    CheckpointError,
    NonFiniteActionError,
    act_config_from_dict,
    read_feedback,
)

BIN = Path(sys.executable).parent


def run_cli(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl", "WANDB_MODE": "disabled"}
    return subprocess.run([str(BIN / name), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def save_orpa(base: Path, out: Path) -> Path:
    cfg = ActOrpaConfig(base_policy_path=str(base), device="cpu")
    base_cfg = act_config_from_dict(cfg.base_config)
    cfg.input_features, cfg.output_features = dict(base_cfg.input_features), dict(base_cfg.output_features)
    ActOrpaPolicy(cfg).save_pretrained(out)
    for p in make_act_orpa_pre_post_processors(cfg):
        p.save_pretrained(out)
    return out


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """A tiny ACT, an act_ik and an act_orpa checkpoint on it, an empty folder and a tiny corrective dataset."""
    root = tmp_path_factory.mktemp("policy_errors")
    base = make_tiny_act(root / "act")
    frames = [
        {
            "observation.state": np.zeros(STATE_DIM, np.float32),
            "observation.environment_state": np.zeros(ENV_DIM, np.float32),
            "action": np.zeros(STATE_DIM, np.float32),
            **feedback_frame("too_left"),
        }
        for _ in range(4)
    ]
    write_dataset(root / "ds", "toy/orpa", dataset_features(), [frames])
    (root / "empty").mkdir()
    return {
        "root": root,
        "base": base,
        "ds": root / "ds",
        "empty": root / "empty",
        "act_ik": make_checkpoint(MakeCheckpointConfig(base=str(base), out=str(root / "act_ik"))),
        "act_orpa": save_orpa(base, root / "act_orpa"),
    }


def damaged(src: Path, dst: Path, file: str, how: str) -> Path:
    """A copy of a checkpoint folder with one file cut to half its size, or overwritten by broken JSON."""
    shutil.copytree(src, dst)
    target = dst / file
    if how == "truncate":
        with open(target, "r+b") as f:
            f.truncate(target.stat().st_size // 2)
    else:
        target.write_text('{"type": "act", "chunk_si')
    return dst


# --- configuration errors through the real CLIs ----------------------------------------------------------


TRAIN_CASES = {
    "no_base": ("act_orpa", [], ["policy.base_policy_path is not set", "--policy.base_policy_path=<ACT checkpoint"]),
    "missing_base": (
        "act_orpa",
        ["--policy.base_policy_path={root}/nothing"],
        ["policy.base_policy_path={root}/nothing is neither a folder here", "point --policy.base_policy_path at"],
    ),
    "act_ik_as_base": (
        "act_orpa",
        ["--policy.base_policy_path={act_ik}"],
        ["policy.base_policy_path={act_ik} is a 'act_ik' checkpoint", "lerobot-train --policy.type=act"],
    ),
    "empty_folder": (
        "act_orpa",
        ["--policy.base_policy_path={empty}"],
        ["policy.base_policy_path={empty} holds no lerobot policy", "point --policy.base_policy_path at"],
    ),
    "act_orpa_typo": (
        "act_orpa",
        ["--policy.base_policy_path={base}", "--policy.feedback_mode=typo"],
        ["policy.feedback_mode='typo'; use one of ['discrete', 'continuous', 'both']"],
    ),
    "act_ik_typo": (
        "act_ik",
        ["--policy.base_policy_path={base}", "--policy.feedback_mode=typo"],
        ["policy.feedback_mode='typo'; use one of ['discrete', 'continuous']"],
    ),
}


def train_args(made: dict, case: str) -> tuple[list[str], list[str], Path]:
    """lerobot-train's arguments for a case, the texts its error must hold, and the output folder it must not make."""
    policy, flags, expected = TRAIN_CASES[case]
    names = {k: str(v) for k, v in made.items()}
    out = made["root"] / f"train_{case}"
    args = [
        f"--policy.type={policy}",
        *(f.format(**names) for f in flags),
        "--dataset.repo_id=toy/orpa",
        f"--dataset.root={made['ds']}",
        "--policy.push_to_hub=false",
        "--policy.device=cpu",
        f"--output_dir={out}",
        "--steps=1",
    ]
    return args, [text.format(**names) for text in expected], out


def assert_refused_with(stderr: str, expected: list[str], out: Path) -> None:
    for text in expected:
        assert text in stderr, stderr[-3000:]
    assert "Couldn't instantiate" not in stderr
    assert not out.exists()  # refused while parsing the config, before any training


@pytest.mark.slow
def test_the_lerobot_train_command_prints_the_policys_own_message_and_stops_before_training(made):
    args, expected, out = train_args(made, "act_orpa_typo")
    proc = run_cli("lerobot-train", *args, cwd=made["root"])
    assert proc.returncode == 1
    assert_refused_with(proc.stderr, expected, out)


@pytest.mark.parametrize("case", list(TRAIN_CASES))
def test_lerobot_train_prints_the_policys_own_message_for_each_bad_setting(made, case, monkeypatch, capsys):
    """lerobot-train's own entry point and parser, in this process (the command itself is the test above)."""
    from lerobot.scripts.lerobot_train import main

    args, expected, out = train_args(made, case)
    monkeypatch.setattr(sys, "argv", ["lerobot-train", *args])
    monkeypatch.chdir(made["root"])
    with pytest.raises(SystemExit) as stop:
        main()
    assert stop.value.code == 1
    assert_refused_with(capsys.readouterr().err, expected, out)


def eval_args(made: dict, policy: str) -> tuple[list[str], Path]:
    out = made["root"] / f"eval_{policy}"
    return [
        f"--policy.path={made[policy]}",
        "--policy.feedback_mode=typo",
        "--env.type=aloha",
        "--env.task=AlohaTransferCube-v0",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        "--policy.device=cpu",
        f"--output_dir={out}",
    ], out


@pytest.mark.slow
def test_the_lerobot_eval_command_prints_the_policys_own_message_for_a_bad_flag(made):
    args, out = eval_args(made, "act_orpa")
    proc = run_cli("lerobot-eval", *args, cwd=made["root"])
    assert proc.returncode == 1
    assert_refused_with(
        proc.stderr, ["error: policy.feedback_mode='typo'; use one of ['discrete', 'continuous', 'both']"], out
    )


def test_lerobot_eval_prints_act_iks_own_message_for_a_bad_flag(made, monkeypatch, capsys):
    from lerobot.scripts.lerobot_eval import main

    args, out = eval_args(made, "act_ik")
    monkeypatch.setattr(sys, "argv", ["lerobot-eval", *args])
    monkeypatch.chdir(made["root"])
    with pytest.raises(SystemExit) as stop:
        main()
    assert stop.value.code == 1
    assert_refused_with(
        capsys.readouterr().err, ["error: policy.feedback_mode='typo'; use one of ['discrete', 'continuous']"], out
    )


# --- damaged checkpoints ----------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", [ActOrpaPolicy, ActIkPolicy], ids=["act_orpa", "act_ik"])
@pytest.mark.parametrize(
    ("file", "how", "says"),
    [
        ("model.safetensors", "truncate", "is truncated or not a safetensors file"),
        ("config.json", "corrupt", "is not readable JSON"),
        ("policy_preprocessor.json", "corrupt", "is not readable JSON"),
    ],
)
def test_a_damaged_checkpoint_file_is_named_with_its_path_and_the_fix(made, tmp_path, cls, file, how, says):
    ckpt = damaged(made[cls.name], tmp_path / "ckpt", file, how)
    with pytest.raises(CheckpointError) as error:
        cls.from_pretrained(ckpt)
    assert f"{ckpt / file} {says}" in str(error.value)
    assert "re-save or re-train the policy, or point --policy.path at a whole checkpoint folder" in str(error.value)


@pytest.mark.parametrize(
    ("file", "how", "says"),
    [
        ("model.safetensors", "truncate", "model.safetensors is truncated or not a safetensors file"),
        (
            "policy_postprocessor_step_0_unnormalizer_processor.safetensors",
            "truncate",
            "policy_postprocessor_step_0_unnormalizer_processor.safetensors is truncated",
        ),
        ("config.json", "corrupt", "config.json is no readable lerobot policy config"),
    ],
)
def test_a_damaged_base_is_named_with_its_path_where_it_is_read(made, tmp_path, file, how, says):
    base = damaged(made["base"], tmp_path / "base", file, how)
    for config in (ActOrpaConfig, ActIkConfig):
        with pytest.raises(BasePolicyError) as error:
            config(base_policy_path=str(base), device="cpu")
        assert f"policy.base_policy_path={base}" in str(error.value)
        assert f"{base}/{says}" in str(error.value)
        assert "point --policy.base_policy_path at a whole ACT checkpoint folder" in str(error.value)


@pytest.mark.parametrize("cls", [ActOrpaPolicy, ActIkPolicy], ids=["act_orpa", "act_ik"])
def test_a_base_damaged_after_its_config_was_read_is_named_where_its_weights_load(made, tmp_path, cls):
    shutil.copytree(made["base"], tmp_path / "base")
    config = cls.config_class(base_policy_path=str(tmp_path / "base"), device="cpu")
    damaged(tmp_path / "base", tmp_path / "damaged", "model.safetensors", "truncate")
    config.base_policy_path = str(tmp_path / "damaged")
    with pytest.raises(BasePolicyError) as error:
        cls(config)
    file = tmp_path / "damaged" / "model.safetensors"
    assert f"policy.base_policy_path={file.parent}: {file} is truncated" in str(error.value)


def test_checkpoint_and_non_finite_errors_are_of_the_family_and_still_value_errors():
    for error in (CheckpointError, NonFiniteActionError):
        assert issubclass(error, OrpaError) and issubclass(error, ValueError)


@pytest.mark.slow
def test_lerobot_eval_names_a_truncated_checkpoint_file(made, tmp_path):
    ckpt = damaged(made["act_orpa"], tmp_path / "ckpt", "model.safetensors", "truncate")
    proc = run_cli(
        "lerobot-eval",
        f"--policy.path={ckpt}",
        "--env.type=aloha",
        "--env.task=AlohaTransferCube-v0",
        "--env.episode_length=5",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        "--policy.device=cpu",
        f"--output_dir={tmp_path / 'eval'}",
        cwd=tmp_path,
    )
    assert proc.returncode != 0
    last = proc.stderr.strip().splitlines()[-1]
    assert f"{ckpt / 'model.safetensors'} is truncated or not a safetensors file" in last, proc.stderr[-3000:]
    assert "point --policy.path at a whole checkpoint folder" in last


# --- feedback of the wrong type or shape ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("feedback", "match"),
    [
        ({FEEDBACK_TOKEN: "too_left"}, r"observation.feedback.token='too_left' is text; give an index into"),
        ({FEEDBACK_TOKEN: np.array(["too_left"])}, "observation.feedback.token.* is text"),
        ({FEEDBACK_TOKEN: True}, r"observation.feedback.token=True is torch.bool; give an index into"),
        ({FEEDBACK_TOKEN: torch.tensor([[True]])}, "observation.feedback.token.* is torch.bool"),
        ({FEEDBACK_TOKEN: torch.tensor([[2]]), FEEDBACK_ARM: False}, "observation.feedback.arm=False is torch.bool"),
        (
            {FEEDBACK_TOKEN: torch.tensor([[2]]), FEEDBACK_VECTOR: torch.zeros(2, 3)},
            r"observation.feedback.vector has shape \(2, 3\); give \(1, 6\) numbers",
        ),
        ({FEEDBACK_TOKEN: torch.tensor([[2]]), FEEDBACK_VECTOR: "left"}, "observation.feedback.vector='left' is text"),
        ({FEEDBACK_TOKEN: torch.tensor([[2, 2]])}, r"observation.feedback.token has shape \(1, 2\) for a batch of 1"),
    ],
)
def test_feedback_of_the_wrong_type_or_shape_in_a_batch_is_a_feedback_error_naming_the_key(made, feedback, match):
    policy = ActOrpaPolicy.from_pretrained(made["act_orpa"])
    pre, _ = make_act_orpa_pre_post_processors(policy.config)
    obs = {"observation.state": torch.zeros(STATE_DIM), "observation.environment_state": torch.zeros(ENV_DIM)}
    policy.reset()
    with pytest.raises(FeedbackError, match=match):
        policy.select_action(pre({**obs, **feedback}))
    with pytest.raises(FeedbackError, match=match):  # and as act_ik reads it, from a batch no processor saw
        read_feedback({**obs, **feedback}, 1, torch.device("cpu"))


def test_the_shapes_lerobot_passes_are_read_alike():
    """lerobot's batches hold (B, 1) indices and (B, 6) vectors; an unbatched frame (1,) and (6,)."""
    vector = torch.tensor([0.01, -0.02, 0.0, 0.0, 0.1, 0.0])
    expected = read_feedback(
        {FEEDBACK_TOKEN: torch.tensor([[3]]), FEEDBACK_VECTOR: vector[None], FEEDBACK_ARM: torch.tensor([[2]])},
        1,
        torch.device("cpu"),
    )
    for token, arm, vec in [
        (torch.tensor([3]), torch.tensor([2]), vector),
        (3, 2, vector.double().numpy()),
        (torch.tensor([[3.0]]), torch.tensor([[2.0]]), vector[None]),
    ]:
        got = read_feedback({FEEDBACK_TOKEN: token, FEEDBACK_VECTOR: vec, FEEDBACK_ARM: arm}, 1, torch.device("cpu"))
        assert all(torch.equal(getattr(got, f), getattr(expected, f)) for f in ("token", "vector", "arm"))
    batch = read_feedback(
        {FEEDBACK_TOKEN: torch.tensor([[0], [3]]), FEEDBACK_VECTOR: torch.stack([vector, vector])},
        2,
        torch.device("cpu"),
    )
    assert batch.token.tolist() == [0, 3] and batch.vector.shape == (2, 6)


def test_a_training_batch_of_a_real_dataset_passes_the_preprocessor_and_is_read(made):
    """lerobot's DataLoader collates the (1,)-shaped token and arm of each frame into (B,)."""
    from lerobot.datasets import LeRobotDataset

    policy = ActOrpaPolicy.from_pretrained(made["act_orpa"])
    pre, _ = make_act_orpa_pre_post_processors(policy.config)
    loader = torch.utils.data.DataLoader(LeRobotDataset("toy/orpa", root=made["ds"]), batch_size=4)
    batch = pre(next(iter(loader)))
    feedback = read_feedback(batch, 4, torch.device("cpu"))
    assert feedback.token.tolist() == [TOKEN_ID["too_left"]] * 4 and feedback.arm.tolist() == [1] * 4
    assert torch.equal(feedback.vector, torch.from_numpy(feedback_frame("too_left")[FEEDBACK_VECTOR]).expand(4, 6))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"token": True}, "feedback token True is a bool; give a word"),
        ({"token": 2}, "feedback token 2 is a int; give a word"),
        ({"token": "too_left", "arm": True}, "feedback arm True is a bool; give 0 \\(both\\), 1 \\(left\\) or 2"),
        ({"token": "too_left", "vector": np.zeros((2, 3))}, r"feedback vector has shape \(2, 3\); give 6 values"),
        ({"token": "too_left", "vector": ["left", 0, 0, 0, 0, 0]}, "is not 6 numbers"),
        ({"token": "too_left", "vector": [1e300, 0, 0, 0, 0, 0]}, "does not fit float32; give metres and radians"),
    ],
)
def test_feedback_of_the_wrong_type_or_shape_is_refused_where_it_is_made(kwargs, match):
    with pytest.raises(FeedbackError, match=match):
        Feedback(**kwargs)
    assert Feedback("too_left", arm=np.int64(2)).arm == 2  # a numpy index is an index


# --- non-finite actions ------------------------------------------------------------------------------------


def _nan_state_batch(pre) -> dict:
    state = torch.zeros(STATE_DIM)
    state[3] = float("nan")
    return pre(
        {
            "observation.state": state,
            "observation.environment_state": torch.zeros(ENV_DIM),
            **{k: torch.from_numpy(v) for k, v in feedback_frame("none").items()},
        }
    )


@pytest.mark.parametrize("cls", [ActOrpaPolicy, ActIkPolicy], ids=["act_orpa", "act_ik"])
@pytest.mark.parametrize("call", ["select_action", "predict_action_chunk"])
def test_a_nan_observation_is_refused_with_an_error_naming_it_instead_of_a_nan_action(made, cls, call):
    policy = cls.from_pretrained(made[cls.name], config=PreTrainedConfig.from_pretrained(made[cls.name]))
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(made[cls.name]))
    policy.reset()
    with pytest.raises(
        NonFiniteActionError,
        match=rf"{cls.name} computed a non-finite action for sample\(s\) \[0\]"
        r".*NaN or inf in \['observation.state'\]; fix what sends it",
    ):
        getattr(policy, call)(_nan_state_batch(pre))
    finite = pre({"observation.state": torch.zeros(STATE_DIM), "observation.environment_state": torch.zeros(ENV_DIM)})
    assert torch.isfinite(getattr(policy, call)(finite)).all()  # the next observation is planned afresh


def test_nan_weights_with_a_finite_observation_point_at_the_checkpoint(made):
    policy = ActOrpaPolicy.from_pretrained(made["act_orpa"])
    pre, _ = make_act_orpa_pre_post_processors(policy.config)
    with torch.no_grad():
        policy.updater.head.bias.fill_(float("nan"))
    obs = {
        "observation.state": torch.zeros(STATE_DIM),
        "observation.environment_state": torch.zeros(ENV_DIM),
        **{k: torch.from_numpy(v) for k, v in Feedback.directional("too_left", 0.02).as_frame().items()},
    }
    policy.reset()
    with pytest.raises(NonFiniteActionError, match="its observation is finite, so the checkpoint's weights"):
        policy.select_action(pre(obs))
