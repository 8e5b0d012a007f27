"""lerobot-orpa-benchmark: Table II through lerobot-eval's rollout code, with tiny real checkpoints."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.envs import make_env, make_env_pre_post_processors
from lerobot.scripts.lerobot_eval import eval_policy
from safetensors.torch import load_file, save_file

from factories import ROW_KEYS, make_tiny_act
from lerobot_orpa.benchmark.config import METHODS, BenchmarkConfig, TaskCheckpoints
from lerobot_orpa.benchmark.report import method_label
from lerobot_orpa.benchmark.run import (
    MethodCheckpointError,
    _append_cell,
    _done_cells,
    directions_for,
    env_config,
    load_method,
    read_method_config,
    run_benchmark,
)
from lerobot_orpa.benchmark.stats import binned_rates, wilson_interval
from lerobot_orpa.core.feedback import ROTATIONS
from lerobot_orpa.core.tasks import sample_object_pose
from lerobot_orpa.envs import aloha_orpa
from lerobot_orpa.envs.aloha_orpa import AlohaOrpaGymEnv
from lerobot_orpa.envs.failure import ActionOffset, FailureConfig, draw_episode
from lerobot_orpa.envs.operator import OperatorConfig, SimulatedOperator
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.kinematics import AlohaKinematics
from lerobot_orpa.kinematics.shift import SHIFT_TOLERANCES
from lerobot_orpa.policies.act_ik.make_checkpoint import MakeCheckpointConfig, make_checkpoint
from lerobot_orpa.policies.act_olaf import make_checkpoint as olaf
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig
from lerobot_orpa.policies.act_orpa.modeling_act_orpa import ActOrpaPolicy
from lerobot_orpa.policies.act_orpa.processor_act_orpa import make_act_orpa_pre_post_processors
from lerobot_orpa.policies.frozen_base import act_config_from_dict
from lerobot_orpa.scripts.benchmark import main
from lerobot_orpa.shard import ShardConfig
from lerobot_orpa.sim import scripted_trajectory

BIN = Path(sys.executable).parent
TASKS = {"AlohaTransferCube-v0": 7, "AlohaInsertion-v0": 14}


def make_orpa(base: Path, out: Path, mode: str) -> Path:
    cfg = ActOrpaConfig(base_policy_path=str(base), device="cpu", feedback_mode=mode)
    base_cfg = act_config_from_dict(cfg.base_config)
    cfg.input_features, cfg.output_features = dict(base_cfg.input_features), dict(base_cfg.output_features)
    policy = ActOrpaPolicy(cfg)
    with torch.no_grad():  # an untrained head outputs zero; make the residual visible
        gen = torch.Generator().manual_seed(1)
        policy.updater.head.weight.copy_(torch.randn(policy.updater.head.weight.shape, generator=gen))
    pre, post = make_act_orpa_pre_post_processors(cfg)
    for part in (policy, pre, post):
        part.save_pretrained(out)
    return out


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[str, dict[str, str]]:
    """Per task: every method's tiny checkpoint (ACT chunk 10; act_orpa; act_ik and act_olaf via their
    make_checkpoint)."""
    root = tmp_path_factory.mktemp("ckpt")
    out = {}
    for task, env_dim in TASKS.items():
        d = root / task
        act = make_tiny_act(d / "act", chunk_size=10, env_dim=env_dim)
        ck = {"act": act}
        for key in ("orpa_discrete", "orpa_continuous", "orpa_rot_discrete", "orpa_rot_continuous"):
            ck[key] = make_orpa(act, d / key, METHODS[key].feedback)
        for key in ("ik_discrete", "ik_continuous"):
            ck[key] = make_checkpoint(
                MakeCheckpointConfig(base=str(act), out=str(d / key), feedback_mode=METHODS[key].feedback)
            )
        ck["olaf"] = olaf.make_checkpoint(olaf.MakeCheckpointConfig(base=str(act), out=str(d / "olaf")))
        out[task] = {k: str(v) for k, v in ck.items()}
    return out


def benchmark(config: dict, tmp: Path, *flags: str) -> subprocess.CompletedProcess:
    path = tmp / "bench.json"
    path.write_text(json.dumps(config))
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    return subprocess.run(
        [str(BIN / "lerobot-orpa-benchmark"), f"--config_path={path}", *flags],
        check=False,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )


def benchmark_in_process(tmp: Path, *flags: str) -> None:
    """lerobot-orpa-benchmark's own entry point and parser in this process, on the config benchmark() wrote (the
    command itself runs in subprocess above); a refused run raises SystemExit with the message it prints."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "argv", ["lerobot-orpa-benchmark", f"--config_path={tmp / 'bench.json'}", *flags])
        main()


def test_wilson_interval_matches_known_values():
    for (k, n), expected in {
        (0, 10): (0.0, 0.2775),
        (5, 10): (0.2366, 0.7634),
        (10, 10): (0.7225, 1.0),
        (50, 100): (0.4038, 0.5962),
        (1, 20): (0.0089, 0.2361),
    }.items():
        assert wilson_interval(k, n) == pytest.approx(expected, abs=1e-4)
    with pytest.raises(ValueError, match="n_success"):
        wilson_interval(3, 2)


def test_magnitude_bins_count_each_episode_once():
    edges = np.linspace(0.02, 0.03, 3)
    bins = binned_rates([0.02, 0.024, 0.026, 0.03], [True, False, True, True], edges)
    assert [b["n_episodes"] for b in bins] == [2, 2]
    assert [b["n_success"] for b in bins] == [1, 2]


def test_only_translation_rotation_methods_get_rotation_words():
    cfg = BenchmarkConfig()
    for method in METHODS.values():
        for condition in ("action_offset", "object_shift"):
            words = directions_for(cfg, method, condition)
            rotations = {w for w in words if w in ROTATIONS}
            if not method.rotation:
                assert words == cfg.directions
            else:
                assert rotations == ({"too_cw", "too_ccw"} if condition == "object_shift" else set(ROTATIONS))


def test_rotation_words_draw_radians_from_their_own_range():
    cfg = FailureConfig(
        condition="action_offset",
        directions=["too_left", *ROTATIONS],
        magnitude_min=0.02,
        magnitude_max=0.03,
        rotation_magnitude_min=0.15,
        rotation_magnitude_max=0.3,
    )
    eps = [draw_episode(cfg, "AlohaTransferCube-v0", s) for s in range(100_000, 100_040)]
    rot = [e.fault.size for e in eps if e.fault.word in ROTATIONS]
    trans = [e.fault.size for e in eps if e.fault.word == "too_left"]
    assert rot and trans and all(0.15 <= m <= 0.3 for m in rot) and all(0.02 <= m <= 0.03 for m in trans)
    task = "AlohaTransferCube-v0"
    assert draw_episode(cfg, task, 7).fault.size == draw_episode(cfg, task, 7).fault.size


@pytest.mark.parametrize(
    ("changes", "flag"),
    [
        ({"tasks": [TaskCheckpoints("AlohaTransferCube-v0", {"orpa": "x"})]}, "tasks\\[0\\].checkpoints"),
        ({"tasks": [TaskCheckpoints("Pusht-v0")]}, "tasks\\[0\\].task"),
        ({"conditions": ["wind"]}, "--conditions"),
        ({"seed": 0}, "--seed"),
        ({"tier": "lidar"}, "--tier"),
        ({"directions": ["too_cw"]}, "--directions"),
        ({"magnitude_min": 0.05, "magnitude_max": 0.01}, "--magnitude_min"),
        ({"n_episodes": 2, "batch_size": 1, "shard": ShardConfig(0, 3)}, "--shard.count=3 is more than the 2 batches"),
    ],
)
def test_bad_config_names_the_flag(changes, flag):
    with pytest.raises(ConfigError, match=flag):
        BenchmarkConfig(**{"tasks": [TaskCheckpoints("AlohaTransferCube-v0", {"act": "x"})], **changes})


def test_a_run_without_tasks_is_refused_before_it_makes_its_folder(tmp_path):
    """No tasks is a valid config (the settings every cell shares), but nothing to run."""
    with pytest.raises(ConfigError, match="--tasks is empty"):
        run_benchmark(BenchmarkConfig(output_dir=str(tmp_path / "out")))
    assert not (tmp_path / "out").exists()


def test_the_command_prints_a_bad_setting_with_its_flag(tmp_path, capsys):
    """Through lerobot's parser (draccus builds the config): the check's own message, not draccus's."""
    (tmp_path / "bench.json").write_text(json.dumps({"tasks": [{"checkpoints": {"act": "x"}}], "seed": 7}))
    with pytest.raises(SystemExit) as refused:
        benchmark_in_process(tmp_path)
    assert refused.value.code == 1
    assert "--seed=7: eval seeds must not overlap the demos' training seeds" in capsys.readouterr().err


def test_quick_preset_keeps_explicit_values():
    assert BenchmarkConfig(quick=True).n_episodes == 2
    assert BenchmarkConfig(quick=True, n_episodes=5, max_episodes_rendered=1).n_episodes == 5
    assert BenchmarkConfig(quick=True, max_episodes_rendered=1).max_episodes_rendered == 1


def test_reference_plans_are_kept_on_disk_and_reused(tmp_path, monkeypatch):
    failure = {"condition": "action_offset", "directions": ["too_left"], "arm": "right"}
    env = AlohaOrpaGymEnv(failure=failure, render_mode=None, reference_cache_dir=str(tmp_path))
    env.reset(seed=100_000)
    first = aloha_orpa._REFERENCES[(env.task, env.episode.object_pose.tobytes(), "right")]
    assert len(list(tmp_path.glob("*.npz"))) == 1
    monkeypatch.setattr(aloha_orpa, "_REFERENCES", {})  # a new process: only the disk copy is left

    def no_planning(*_):
        raise AssertionError("planned again although the plan is on disk")

    again = AlohaOrpaGymEnv(failure=failure, render_mode=None, reference_cache_dir=str(tmp_path))
    monkeypatch.setattr(again, "_plan_reference", no_planning)
    again.reset(seed=100_000)
    reused = aloha_orpa._REFERENCES[(env.task, env.episode.object_pose.tobytes(), "right")]
    np.testing.assert_array_equal(first[0], reused[0])
    assert first[1] == reused[1]
    _, _, _, _, info = again.step(np.zeros(14))
    assert info["failure_direction"] == "too_left" and 0.02 <= info["failure_magnitude"] <= 0.03


def test_without_feedback_every_method_takes_acts_actions(checkpoints, tmp_path):
    """Through lerobot's eval_policy on `none`: ORPA and IK roll out bit-identical actions to plain ACT."""
    cfg = BenchmarkConfig(quick=True)
    task = "AlohaTransferCube-v0"
    actions = {}
    for key in ("act", "orpa_discrete", "ik_continuous"):
        env_cfg = env_config(cfg, task, "none", METHODS[key], None, tmp_path / "cache")
        env_cfg.episode_length = 30
        policy_cfg = read_method_config(checkpoints[task][key], key, METHODS[key])
        policy, pre, post = load_method(checkpoints[task][key], policy_cfg, "cpu", env_cfg)
        env = make_env(env_cfg, n_envs=2)["aloha_orpa"][0]
        env_pre, env_post = make_env_pre_post_processors(env_cfg, policy.config)
        info = eval_policy(
            env, policy, env_pre, env_post, pre, post, n_episodes=2, return_episode_data=True, start_seed=100_000
        )
        env.close()
        actions[key] = info["episodes"]["action"]
    assert actions["act"].abs().sum() > 0
    for key in ("orpa_discrete", "ik_continuous"):
        assert torch.equal(actions[key], actions["act"]), key


@pytest.mark.slow
def test_quick_benchmark_writes_every_cell(checkpoints, tmp_path):
    config = {"tasks": [{"task": t, "checkpoints": ck} for t, ck in checkpoints.items()]}
    proc = benchmark(config, tmp_path, "--quick=true", f"--output_dir={tmp_path / 'out'}")
    assert proc.returncode == 0, proc.stderr[-4000:]
    out = tmp_path / "out"
    results = json.loads((out / "results.json").read_text())
    assert set(results) == {"rows", "command", "versions"}
    assert "lerobot-orpa-benchmark" in results["command"] and results["versions"]["lerobot"] == "0.6.1"
    rows = results["rows"]
    conditions = ("none", "action_offset", "perception_offset", "object_shift")
    cells = {(r["task"], method_label(r), r["condition"]) for r in rows}
    labels = {
        method_label({"method": m.name, "feedback": m.feedback, "data_type": m.data_type}) for m in METHODS.values()
    }
    assert cells == {(t, lab, c) for t in TASKS for lab in labels for c in conditions}
    assert len(rows) == len(cells)
    for r in rows:
        assert set(r) >= ROW_KEYS
        assert 0 <= r["n_success"] <= r["n_episodes"] == 2
        assert r["success_rate"] == r["n_success"] / r["n_episodes"]
        assert r["ci95"] == pytest.approx(list(wilson_interval(r["n_success"], r["n_episodes"])))
        assert r["ci95"][0] <= r["success_rate"] <= r["ci95"][1]
        first, last = r["seeds"]
        assert last - first + 1 == r["n_episodes"] and first >= 1000  # disjoint from training seeds 0..999
        assert r["tier"] == "state"
    for label in labels:  # the printed table has a row per method
        assert any(line.startswith(label) for line in proc.stdout.splitlines()), label
    assert (out / "success_vs_magnitude.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    episodes = json.loads((out / "episodes.json").read_text())
    assert len(episodes) == 2 * len(rows)
    for task in TASKS:  # `none`: every method's episodes are ACT's, seed by seed
        none = [e for e in episodes if e["task"] == task and e["condition"] == "none"]
        act = {e["seed"]: (e["success"], e["sum_reward"]) for e in none if e["method"] == "act"}
        for e in none:
            assert (e["success"], e["sum_reward"]) == act[e["seed"]], e
    shifted = [e for e in episodes if e["condition"] != "none"]
    assert all(0.02 <= e["magnitude"] <= 0.03 for e in shifted if e["unit"] == "m")
    assert not any(e["unit"] == "rad" for e in shifted if not METHODS[e["method"]].rotation)


@pytest.mark.slow
def test_missing_checkpoints_are_skipped_and_videos_kept(checkpoints, tmp_path):
    task = "AlohaTransferCube-v0"
    act = tmp_path / "act"  # a copy: retrained below
    shutil.copytree(checkpoints[task]["act"], act)
    config = {"tasks": [{"task": task, "checkpoints": {"act": str(act)}}], "conditions": ["action_offset"]}
    proc = benchmark(
        config,
        tmp_path,
        "--quick=true",
        "--n_episodes=1",
        "--batch_size=1",
        "--max_episodes_rendered=1",
        f"--output_dir={tmp_path / 'out'}",
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    rows = json.loads((tmp_path / "out" / "results.json").read_text())["rows"]
    assert {(r["method"], r["condition"]) for r in rows} == {("ACT", "none"), ("ACT", "action_offset")}
    skipped = json.loads((tmp_path / "out" / "run.json").read_text())["skipped"]
    assert {s["method"] for s in skipped} == set(METHODS) - {"act"}
    assert "skipped: orpa_discrete on AlohaTransferCube-v0 (no checkpoint given)" in proc.stdout
    videos = sorted((tmp_path / "out" / "videos").rglob("*.mp4"))
    assert len(videos) == 2 and all(v.stat().st_size > 0 for v in videos)
    flags = (
        "--quick=true",
        "--n_episodes=1",
        "--batch_size=1",
        "--max_episodes_rendered=1",
        f"--output_dir={tmp_path / 'out'}",
    )
    with pytest.raises(SystemExit) as again:
        benchmark_in_process(tmp_path, *flags)
    assert "--output_dir" in str(again.value.code)
    # A run killed before results.json resumes: finished cells are read back, not evaluated again.
    timing = json.loads((tmp_path / "out" / "run.json").read_text())["timing"]
    (tmp_path / "out" / "results.json").unlink()
    benchmark_in_process(tmp_path, *flags)
    assert json.loads((tmp_path / "out" / "results.json").read_text())["rows"] == rows
    assert json.loads((tmp_path / "out" / "run.json").read_text())["timing"] == timing
    # The same folder retrained is another policy: its cells are evaluated again, not read back.
    weights = load_file(act / "model.safetensors")
    save_file({k: v + 1e-3 if v.is_floating_point() else v for k, v in weights.items()}, act / "model.safetensors")
    (tmp_path / "out" / "results.json").unlink()
    cells = len((tmp_path / "out" / "cells.jsonl").read_text().splitlines())
    benchmark_in_process(tmp_path, *flags)
    assert len((tmp_path / "out" / "cells.jsonl").read_text().splitlines()) == cells + 2


def test_operator_names_the_largest_error_it_has_a_word_for():
    """A gripper rolled more than it is off (no roll word in the vocabulary) still gets a word, not a crash;
    the roll is in what it sees (`full`), not in what it names."""
    op = SimulatedOperator(OperatorConfig(mode="continuous", vector="full"))
    reference = np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (26, 1))
    op.reset("right", reference, 25, np.random.default_rng(0))
    rolled = np.array([np.cos(0.25), np.sin(0.25), 0.0, 0.0])  # 0.5 rad about x
    fb = op.observe(op.judge_step, np.array([0.02, 0.0, 0.0]), rolled)
    assert fb.token == "too_right" and fb.vector[3] == pytest.approx(0.5, abs=1e-5)


def test_action_offset_reusing_its_correction_stays_within_the_ik_tolerance():
    task = "AlohaTransferCube-v0"
    actions = scripted_trajectory(task, sample_object_pose(task, np.random.default_rng(100_000)))[:200]
    kin = AlohaKinematics(*SHIFT_TOLERANCES)
    offset = np.array([0.025, 0.0, 0.0, 0.0, 0.0, 0.0])
    fault = ActionOffset(kin, "right", offset)
    solves = 0
    solve = kin.shift_joints

    def counted(*args, **kw):
        nonlocal solves
        solves += 1
        return solve(*args, **kw)

    kin.shift_joints = counted
    for a in actions:
        executed = fault(a)
        moved = kin.fk(executed, "right")[0] - kin.fk(a, "right")[0]
        assert np.linalg.norm(moved - offset[:3]) < 4e-3
        np.testing.assert_array_equal(executed[:7], a[:7])  # the other arm is untouched
    assert 0 < solves < len(actions) // 2, solves


def test_a_missing_checkpoint_stops_the_run_before_any_cell_is_evaluated(checkpoints, tmp_path):
    task = "AlohaTransferCube-v0"
    cfg = BenchmarkConfig(
        tasks=[TaskCheckpoints(task, {"act": checkpoints[task]["act"], "orpa_discrete": str(tmp_path / "typo")})],
        conditions=["action_offset"],
        quick=True,
        output_dir=str(tmp_path / "out"),
    )
    with pytest.raises(MethodCheckpointError, match=r"checkpoints\.orpa_discrete=.*typo is no folder"):
        run_benchmark(cfg)
    assert not (tmp_path / "out" / "cells.jsonl").exists()  # ACT's cells, first in the plan, never ran


@pytest.mark.parametrize(
    ("file", "damage", "says"),
    [
        ("config.json", "corrupt", "{file} is not readable JSON"),
        ("model.safetensors", "truncate", "{file} is truncated or not a safetensors file"),
        ("policy_postprocessor.json", "remove", "lacks \\['policy_postprocessor.json'\\]"),
    ],
)
def test_a_damaged_checkpoint_is_named_before_any_cell_is_evaluated(checkpoints, tmp_path, file, damage, says):
    task = "AlohaTransferCube-v0"
    broken = tmp_path / "orpa"
    shutil.copytree(checkpoints[task]["orpa_discrete"], broken)
    if damage == "corrupt":
        (broken / file).write_text('{"type": "act_orpa", "feedback_mo')
    elif damage == "truncate":
        (broken / file).write_bytes((broken / file).read_bytes()[:100])
    else:
        (broken / file).unlink()
    cfg = BenchmarkConfig(
        tasks=[TaskCheckpoints(task, {"act": checkpoints[task]["act"], "orpa_discrete": str(broken)})],
        conditions=["action_offset"],
        quick=True,
        output_dir=str(tmp_path / "out"),
    )
    says = says.format(file=broken / file)
    with pytest.raises(MethodCheckpointError, match=rf"checkpoints\.orpa_discrete={broken}.* {says}"):
        run_benchmark(cfg)
    assert not (tmp_path / "out" / "cells.jsonl").exists()


def test_a_torn_last_cell_record_does_not_swallow_the_next_one(tmp_path):
    log = tmp_path / "cells.jsonl"
    first = {"fingerprint": "a", "row": {}, "episodes": [], "timing": {}}
    log.write_text(json.dumps(first) + "\n" + '{"fingerprint": "b", "ro')  # killed mid-write
    assert set(_done_cells(log)) == {"a"}
    _append_cell(log, {**first, "fingerprint": "c"})
    assert set(_done_cells(log)) == {"a", "c"}
    assert [json.loads(line)["fingerprint"] for line in log.read_text().splitlines()] == ["a", "c"]
