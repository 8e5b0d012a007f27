"""lerobot-orpa-benchmark: Table II through lerobot-eval's rollout code, with tiny real checkpoints."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import draccus
import gymnasium as gym
import numpy as np
import pytest
import torch
from lerobot.envs import make_env, make_env_pre_post_processors
from lerobot.scripts.lerobot_eval import eval_policy
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.image import imread
from safetensors.torch import load_file, save_file

from factories import ROW_KEYS, make_tiny_act
from lerobot_orpa.benchmark.config import METHODS, BenchmarkConfig, TaskCheckpoints
from lerobot_orpa.benchmark.merge import merge_results
from lerobot_orpa.benchmark.report import (
    EMPTY,
    HEADER,
    ResultsFolderError,
    folder_page,
    format_table,
    joined_pages,
    method_label,
    plot_success_vs_magnitude,
    success_vs_magnitude_figure,
)
from lerobot_orpa.benchmark.report import main as report_main
from lerobot_orpa.benchmark.run import (
    MethodCheckpointError,
    _append_cell,
    _done_cells,
    directions_for,
    env_config,
    evaluate_cell,
    load_method,
    outcome,
    read_method_config,
    run_benchmark,
)
from lerobot_orpa.benchmark.stats import binned_rates, success_by_size, wilson_interval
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
CONFIGS = Path(__file__).parent.parent / "configs" / "benchmark"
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


def test_success_by_size_bins_each_kind_of_word_in_its_own_unit():
    episodes = [
        {"unit": "m", "magnitude": m, "success": ok}
        for m, ok in [(0.005, True), (0.02, True), (0.03, False), (0.07, False), (0.06, False)]
    ] + [{"unit": "rad", "magnitude": 0.4, "success": True}]
    sizes = success_by_size(episodes, {"m": (0.005, 0.07), "rad": (0.05, 0.5)}, 2)
    assert set(sizes) == {"translation", "rotation"}
    assert sizes["translation"]["unit"] == "m" and sizes["translation"]["edges"] == pytest.approx([0.005, 0.0375, 0.07])
    assert [(b["n_episodes"], b["n_success"]) for b in sizes["translation"]["bins"]] == [(3, 2), (2, 0)]
    assert sizes["translation"]["bins"][0]["success_rate"] == pytest.approx(2 / 3)
    assert sizes["translation"]["bins"][1]["ci95"] == pytest.approx(list(wilson_interval(0, 2)))
    assert sizes["rotation"]["edges"] == pytest.approx([0.05, 0.275, 0.5])
    assert [(b["n_episodes"], b["n_success"]) for b in sizes["rotation"]["bins"]] == [(0, 0), (1, 1)]
    assert "success_rate" not in sizes["rotation"]["bins"][0]  # an empty bin has no rate
    assert set(success_by_size(episodes[:5], {"m": (0.005, 0.07), "rad": (0.05, 0.5)}, 2)) == {"translation"}


def test_the_plot_legend_shows_every_method_name_whole(tmp_path):
    """One panel, nine long method names: the saved PNG holds the panel and, below it, the whole legend."""
    labels = [
        method_label({"method": m.name, "feedback": m.feedback, "data_type": m.data_type, "operator": m.operator})
        for m in METHODS.values()
    ]
    episodes = [
        {"task": "AlohaTransferCube-v0", "condition": "action_offset", "unit": "m", "label": label,
         "magnitude": 0.02 + 0.001 * k, "success": k % 2 == 0}
        for label in labels for k in range(10)
    ]  # fmt: skip
    ranges = {"m": (0.02, 0.03), "rad": (0.15, 0.3)}
    fig, _ = success_vs_magnitude_figure(episodes, ranges, 4)
    legend = fig.legends[0]
    assert [t.get_text() for t in legend.get_texts()] == labels
    extent = legend.get_window_extent(FigureCanvasAgg(fig).get_renderer())  # pixels at the saved dpi (100)
    plot_success_vs_magnitude(episodes, ranges, 4, tmp_path / "plot.png")
    height, width, _ = imread(tmp_path / "plot.png").shape
    assert width >= extent.width and height >= fig.bbox.height + extent.height


def test_wide_sizes_is_the_state_table_with_faults_on_both_sides_of_the_corrective_data():
    """configs/benchmark/wide_sizes.yaml is state.yaml with the documented flags, and its faults fall in
    bins below, around and above the corrective data's 2-3 cm."""
    wide = draccus.parse(BenchmarkConfig, config_path=CONFIGS / "wide_sizes.yaml", args=[])
    flags = [
        "--magnitude_min=0.005",
        "--magnitude_max=0.07",
        "--rotation_magnitude_min=0.05",
        "--rotation_magnitude_max=0.5",
        "--magnitude_bins=6",
        "--output_dir=outputs/benchmark/wide_sizes",
    ]
    assert wide == draccus.parse(BenchmarkConfig, config_path=CONFIGS / "state.yaml", args=flags)
    assert wide.conditions == ["action_offset", "perception_offset", "object_shift"]
    failure = FailureConfig(
        condition="object_shift",
        directions=wide.directions,
        magnitude_min=wide.magnitude_min,
        magnitude_max=wide.magnitude_max,
    )
    sizes = [draw_episode(failure, "AlohaTransferCube-v0", wide.seed + k).fault.size for k in range(200)]
    sizes_by_bin = success_by_size(
        [{"unit": "m", "magnitude": m, "success": True} for m in sizes],
        {"m": (wide.magnitude_min, wide.magnitude_max)},
        wide.magnitude_bins,
    )["translation"]["bins"]
    assert all(b["n_episodes"] >= 20 for b in sizes_by_bin)
    assert sizes_by_bin[0]["magnitude"][1] < 0.02 and sizes_by_bin[-1]["magnitude"][0] > 0.03


def test_an_episodes_words_are_what_the_env_counted_at_its_end(checkpoints, tmp_path):
    """The closed-loop operator (--operator.repeat_every), 3 episodes in batches of 2 (the last on a 2-env
    batch): each episode's n_feedback is the env's info["n_feedback"] when its own actions are replayed on its
    seed in a fresh env. Seeds 100003-100005 fault the left, left, right arm: judged 40 steps before its grasp
    (no sight_steps), only the right arm is spoken to within 100 steps."""
    task = "AlohaTransferCube-v0"
    operator = OperatorConfig(sight_steps=0, repeat_every=3)
    cfg = BenchmarkConfig(quick=True, n_episodes=3, batch_size=2, seed=100_003, operator=operator)
    env_cfg = env_config(cfg, task, "action_offset", METHODS["act"], None, tmp_path / "cache")
    policy_cfg = read_method_config(checkpoints[task]["act"], "act", METHODS["act"])
    policy, pre, post = load_method(checkpoints[task]["act"], policy_cfg, "cpu", env_cfg)
    metrics, _ = evaluate_cell(cfg, task, "action_offset", "act", policy, pre, post, env_cfg, tmp_path, range(3))
    env = make_env(env_cfg, n_envs=2)["aloha_orpa"][0]
    env_pre, env_post = make_env_pre_post_processors(env_cfg, policy.config)
    data = eval_policy(
        env, policy, env_pre, env_post, pre, post, n_episodes=3, return_episode_data=True, start_seed=cfg.seed
    )["episodes"]
    env.close()
    counted = []
    replay = gym.make(env_cfg.gym_id, **env_cfg.gym_kwargs)
    for k in range(3):
        replay.reset(seed=cfg.seed + k)
        for action in data["action"][data["episode_index"] == k][:-1]:  # the last one is lerobot's padding
            *_, info = replay.step(action.numpy())
        counted.append(info["n_feedback"])
    assert metrics["n_feedback"] == counted
    assert len(set(counted)) > 1, counted  # episodes that differ, so an episode given another's count shows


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
    assert set(results) == {"rows", "command", "versions", "date"}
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
    # Words per episode: the operator's utterances, from the env, 0 where nothing went wrong.
    assert all(e["n_feedback"] == 0 for e in episodes if e["condition"] == "none")
    assert any(e["n_feedback"] > 0 for e in shifted)
    by_cell = {}
    for e in episodes:
        by_cell.setdefault((e["task"], e["label"], e["condition"]), []).append(e)
    for r in rows:
        eps = by_cell[(r["task"], method_label(r), r["condition"])]
        assert r["words_per_episode"] == pytest.approx(np.mean([e["n_feedback"] for e in eps]))
        # Success per bin of the fault's size (2 bins with --quick), each kind of word in its own unit.
        if r["condition"] == "none":
            assert "by_size" not in r
            continue
        units = {e["unit"] for e in eps}
        assert set(r["by_size"]) == {{"m": "translation", "rad": "rotation"}[u] for u in units}
        for kind, (unit, lo, hi) in {"translation": ("m", 0.02, 0.03), "rotation": ("rad", 0.15, 0.3)}.items():
            if kind not in r["by_size"]:
                continue
            sizes = r["by_size"][kind]
            assert sizes["unit"] == unit and sizes["edges"] == pytest.approx([lo, (lo + hi) / 2, hi])
            drawn = [e for e in eps if e["unit"] == unit]
            assert sum(b["n_episodes"] for b in sizes["bins"]) == len(drawn)
            assert sum(b["n_success"] for b in sizes["bins"]) == sum(e["success"] for e in drawn)
            for b in sizes["bins"]:
                inside = [e for e in drawn if b["magnitude"][0] <= e["magnitude"] <= b["magnitude"][1]]
                assert b["n_episodes"] == len(inside)
                if inside:
                    assert b["success_rate"] == b["n_success"] / b["n_episodes"]
                    assert b["ci95"] == pytest.approx(list(wilson_interval(b["n_success"], b["n_episodes"])))
    # table.txt: every failure condition the env offers, on by default, and the words per episode of each cell.
    table = (out / "table.txt").read_text().splitlines()
    header = [h.strip() for h in table[0].split("|")[1:]]
    assert header == [f"{short}/{c}" for short in ("Transfer", "Insertion") for c in conditions]
    words = table[table.index("") + 1 :]
    act = next(line for line in words if line.startswith("ACT "))
    act_words = [r["words_per_episode"] for r in rows if r["method"] == "ACT"]
    assert [float(x) for x in act.split("|")[1:]] == pytest.approx(act_words, abs=0.005)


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


def results_folder(folder: Path, task: str, successes: int) -> Path:
    """A benchmark output folder's results.json, run.json and table.txt, as lerobot-orpa-benchmark writes them."""
    rows = []
    for condition, k in (("none", 10), ("action_offset", successes)):
        row = {"task": task, "method": "ACT", "feedback": "none", "data_type": "none", "operator": "discrete"}
        rows.append(
            {
                **row,
                "condition": condition,
                "words_per_episode": 0.5,
                **outcome([True] * k + [False] * (10 - k), 100_000),
            }
        )
    folder.mkdir()
    results = {
        "rows": rows,
        "command": f"lerobot-orpa-benchmark --config_path=bench.json --output_dir={folder}",
        "versions": {"lerobot": "0.6.1", "torch": "2.9.9", "mujoco": "3.3.3", "lerobot_policy_act_orpa": "0.1.0"},
        "date": "2000-01-02T03:04:05+00:00",
    }
    (folder / "results.json").write_text(json.dumps(results))
    (folder / "run.json").write_text(json.dumps({"config": asdict(BenchmarkConfig(n_episodes=10))}))
    (folder / "table.txt").write_text(format_table(rows) + "\n")
    return folder


def test_the_results_page_holds_the_table_byte_for_byte_the_command_and_the_versions(tmp_path):
    folder = results_folder(tmp_path / "bench", "AlohaTransferCube-v0", 3)
    page = folder_page(folder)
    table = (folder / "table.txt").read_text()
    assert page.startswith("## AlohaTransferCube-v0\n")
    assert page.split("```\n")[1] == table  # the fenced block is table.txt, newline included
    results = json.loads((folder / "results.json").read_text())
    assert f"```bash\n{results['command']}\n```" in page
    for name in ("lerobot", "torch", "mujoco", "lerobot_policy_act_orpa"):
        assert f"{name} {results['versions'][name]}" in page
    assert "date: 2000-01-02T03:04:05+00:00" in page
    assert "episodes per cell: 10; seeds 100000-100009" in page
    assert "--operator.sight_steps=40" in page
    (folder / "run.json").unlink()
    with pytest.raises(ResultsFolderError, match=r"bench has no run\.json"):
        folder_page(folder)


def test_pages_join_in_order_under_the_generated_header(tmp_path, capsys):
    folders = [
        results_folder(tmp_path / "b", "AlohaTransferCube-v0", 3),
        results_folder(tmp_path / "a", "AlohaInsertion-v0", 7),
    ]
    pages = [folder_page(f) for f in folders]
    doc = joined_pages(pages)
    assert doc.startswith(HEADER) and "`make table`" in doc.splitlines()[2]
    assert doc.index(pages[0]) < doc.index(pages[1]) and doc.endswith(pages[1])
    report_main([str(f) for f in folders])
    assert capsys.readouterr().out == doc
    report_main([])
    assert capsys.readouterr().out == HEADER + "\n" + EMPTY
    with pytest.raises(SystemExit, match=r"has no results\.json, run\.json, table\.txt"):
        report_main([str(tmp_path)])


def test_a_run_and_a_merge_of_shards_write_their_results_page_beside_their_table(checkpoints, tmp_path):
    task = "AlohaTransferCube-v0"

    def shard(i: int) -> Path:
        return run_benchmark(
            BenchmarkConfig(
                tasks=[TaskCheckpoints(task, {"act": checkpoints[task]["act"]})],
                conditions=["action_offset"],
                quick=True,
                batch_size=1,
                shard=ShardConfig(i, 2),
                output_dir=str(tmp_path / f"shard{i}"),
            )
        )

    merged = merge_results([shard(0), shard(1)], tmp_path / "merged")
    for out in (tmp_path / "shard0", merged):
        page = (out / "results.md").read_text()
        assert page == folder_page(out)
        assert (out / "table.txt").read_text() in page
        assert json.loads((out / "results.json").read_text())["date"] in page
