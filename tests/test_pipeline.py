"""lerobot-orpa-pipeline: each stage's output is what the next reads; complete stages are skipped; failures leave
no marker."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from factories import ROW_KEYS, dataset_features, make_tiny_act, write_dataset
from lerobot_orpa.core.feedback import DIRECTIONS, ROTATIONS, TRANSLATIONS
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.pipeline.config import (
    PRESETS,
    ActConfig,
    BenchmarkConfig,
    CorrectiveConfig,
    DemosConfig,
    OrpaConfig,
    PipelineConfig,
    resolve,
)
from lerobot_orpa.pipeline.run import MARKERS, StageError, pipeline, run_pipeline
from lerobot_orpa.pipeline.stages import build


def _stage(stages, name):
    return next(s for s in stages if s.name == name)


def _toy_demos(root: Path) -> Path:
    frame = {
        "observation.state": np.zeros(14, np.float32),
        "action": np.zeros(14, np.float32),
        "observation.environment_state": np.zeros(7, np.float32),
    }
    features = {k: v for k, v in dataset_features().items() if not k.startswith("observation.feedback")}
    write_dataset(root, "local/toy_demos", features, [[frame] * 5])
    return root


def test_quick_preset_fills_only_unset_sizes():
    cfg = resolve(PipelineConfig(quick=True, act=ActConfig(steps=7)))
    quick = PRESETS[("state", True)]
    assert cfg.act.steps == 7  # the flag wins over the preset
    assert cfg.demos.num_episodes == quick.demos and cfg.orpa.steps == quick.orpa_steps
    assert cfg.benchmark.n_episodes == quick.benchmark_episodes
    full = resolve(PipelineConfig())
    assert full.act.steps == PRESETS[("state", False)].act_steps == 1000
    assert full.out == Path("outputs/pipeline/state/transfer")
    assert resolve(PipelineConfig(tier="vision", quick=True)).out == Path("outputs/pipeline/vision/transfer_quick")


@pytest.mark.parametrize(
    ("build_config", "flag"),
    [
        (lambda: PipelineConfig(tier="pixels"), "--tier"),
        (lambda: PipelineConfig(task="AlohaPeg-v0"), "--task"),
        (lambda: PipelineConfig(demos=DemosConfig(num_episodes=0)), "--demos.num_episodes"),
        (lambda: PipelineConfig(orpa=OrpaConfig(feedback_modes=["loud"])), "--orpa.feedback_modes"),
        (lambda: PipelineConfig(benchmark=BenchmarkConfig(n_episodes=0)), "--benchmark.n_episodes"),
        (lambda: PipelineConfig(benchmark=BenchmarkConfig(conditions=["sideways"])), "--benchmark.conditions"),
    ],
)
def test_bad_input_names_the_flag(build_config, flag):
    with pytest.raises(ConfigError, match=flag):
        build_config()


@pytest.mark.parametrize("flag", ["act.path", "demos.root", "corrective.root"])
def test_a_given_folder_that_is_not_there_stops_the_run_before_any_stage(tmp_path, flag):
    section, key = flag.split(".")
    given = {"act": ActConfig, "demos": DemosConfig, "corrective": CorrectiveConfig}[section](**{key: "/nonexistent/x"})
    with pytest.raises(ConfigError, match=f"--{flag}=/nonexistent/x does not exist"):
        pipeline(PipelineConfig(output_dir=str(tmp_path / "out"), **{section: given}))
    assert not (tmp_path / "out").exists()


def test_stop_after_names_a_stage(tmp_path):
    cfg = resolve(
        PipelineConfig(output_dir=str(tmp_path / "out"), stop_after="corrective_rot", orpa=OrpaConfig(rotation=False))
    )
    with pytest.raises(ConfigError, match=r"--stop_after='corrective_rot' is no stage; use one of \['demos'"):
        run_pipeline(cfg, build(cfg))


def test_insertion_trains_its_own_base_and_the_flags_still_win(tmp_path):
    ensemble = ["--policy.n_action_steps=1", "--policy.temporal_ensemble_coeff=-0.03"]
    for task, demos, steps, ensembles in (
        ("AlohaInsertion-v0", 200, 4000, True),
        ("AlohaTransferCube-v0", 100, 1000, False),
    ):
        cfg = resolve(PipelineConfig(task=task, output_dir=str(tmp_path)))
        act = _stage(build(cfg), "act").command()
        assert cfg.act.steps == steps and f"--steps={steps}" in act
        assert f"--num_episodes={demos}" in _stage(build(cfg), "demos").command()
        assert all((flag in act) == ensembles for flag in ensemble)
        orpa = _stage(build(cfg), "orpa_continuous").command()
        assert ("--policy.feedback_size_noise=[0.007,0.0]" in orpa) == ensembles  # insertion's said sizes
    mine = resolve(PipelineConfig(task="AlohaInsertion-v0", act=ActConfig(steps=9, args=["--policy.n_action_steps=5"])))
    act = _stage(build(mine), "act").command()
    assert "--steps=9" in act and act[-1] == "--policy.n_action_steps=5"  # lerobot-train: the last flag wins
    assert resolve(PipelineConfig(task="AlohaInsertion-v0", quick=True)).act.steps == PRESETS[("state", True)].act_steps


def test_commands_chain_each_stage_to_the_next(tmp_path):
    act = make_tiny_act(tmp_path / "my_act", chunk_size=10)
    cfg = resolve(PipelineConfig(quick=True, output_dir=str(tmp_path / "out"), act=ActConfig(path=str(act))))
    stages = build(cfg)
    assert [s.name for s in stages] == [
        "demos",
        "act",
        "corrective_execution",
        "corrective",
        "corrective_rot",
        "orpa_discrete",
        "orpa_continuous",
        "orpa_rot_discrete",
        "act_ik_discrete",
        "act_ik_continuous",
        "act_olaf",
        "benchmark",
    ]
    demos = _stage(stages, "demos").command()
    assert f"--root={tmp_path / 'out' / 'demos'}" in demos and "--num_episodes=3" in demos
    assert _stage(stages, "act").command is None  # a given checkpoint is used, never retrained
    corrective = _stage(stages, "corrective_execution").command()
    assert corrective[1].endswith("configs/perturb/transfer_state.yaml") and Path(corrective[1][14:]).is_file()
    assert not any(a.startswith(("--magnitude_min", "--mode")) for a in corrective)  # unset: the yaml's
    assert f"--source.root={tmp_path / 'out' / 'demos'}" in corrective
    assert "--seed=0" in corrective and "--execution_fraction=1.0" in corrective
    parts = tmp_path / "out" / "corrective_parts"
    merge = _stage(stages, "corrective").command()
    assert merge[0].endswith("lerobot-orpa-merge")
    assert f"--shards=[{parts / 'execution'}]" in merge and f"--root={tmp_path / 'out' / 'corrective'}" in merge
    kinds = CorrectiveConfig(errors=["execution", "perception", "object"])
    mixed = build(resolve(PipelineConfig(quick=True, output_dir=str(tmp_path / "out"), corrective=kinds)))
    perception = _stage(mixed, "corrective_perception").command()
    assert "--seed=1" in perception and perception[-2:] == ["--execution_fraction=0", "--perceived_env_state=true"]
    objects = _stage(mixed, "corrective_object").command()  # an object moves along the table only
    assert "--seed=2" in objects and "--object_shift=true" in objects
    assert "--directions=[too_left,too_right,too_far,too_close]" in objects
    merge = _stage(mixed, "corrective").command()
    assert f"--shards=[{parts / 'execution'},{parts / 'perception'},{parts / 'object'}]" in merge
    orpa = _stage(stages, "orpa_continuous").command()
    assert f"--policy.base_policy_path={act}" in orpa and "--policy.feedback_mode=continuous" in orpa
    assert f"--dataset.root={tmp_path / 'out' / 'corrective'}" in orpa
    rot = _stage(stages, "corrective_rot").command()  # the translation data's flags + the rotation words
    assert rot[1] == corrective[1] and "--episodes_per_demo=1" in rot
    assert f"--directions=[{','.join([*TRANSLATIONS, *ROTATIONS])}]" in rot
    assert "--rotation_magnitude_min=0.15" in rot and "--rotation_magnitude_max=0.3" in rot
    own = CorrectiveConfig(directions=["too_left", "too_cw"], magnitude_max=0.04)
    own_cfg = PipelineConfig(quick=True, output_dir=str(tmp_path / "out"), act=ActConfig(path=str(act)), corrective=own)
    words = _stage(build(resolve(own_cfg)), "corrective_rot").command()
    assert "--directions=[too_left,too_cw,too_ccw,tilted_up,tilted_down]" in words and "--magnitude_max=0.04" in words
    orpa_rot = _stage(stages, "orpa_rot_discrete").command()
    assert f"--dataset.root={tmp_path / 'out' / 'corrective_rot'}" in orpa_rot
    assert "--dataset.repo_id=local/orpa_transfer_corrective_rot" in orpa_rot
    assert "--policy.feedback_mode=discrete" in orpa_rot
    assert "--policy.residual_units=joint" in orpa_rot and "--policy.loss_weighting=relative" in orpa_rot
    assert not any(flag.startswith(("--policy.residual_units", "--policy.loss")) for flag in orpa)
    assert Path(orpa[1].split("=", 1)[1]).is_file()  # the yaml is found from any working directory
    bench = _stage(stages, "benchmark").command()
    bench_cfg = json.loads(Path(bench[1].split("=", 1)[1]).read_text())
    assert bench_cfg["tasks"][0]["checkpoints"] == {
        "act": str(act),
        "orpa_discrete": str(tmp_path / "out/orpa_discrete/checkpoints/last/pretrained_model"),
        "orpa_continuous": str(tmp_path / "out/orpa_continuous/checkpoints/last/pretrained_model"),
        "orpa_rot_discrete": str(tmp_path / "out/orpa_rot_discrete/checkpoints/last/pretrained_model"),
        "orpa_spoken": str(tmp_path / "out/orpa_discrete/checkpoints/last/pretrained_model"),  # heard as phrases
        "ik_discrete": str(tmp_path / "out/act_ik_discrete"),
        "ik_continuous": str(tmp_path / "out/act_ik_continuous"),
        "olaf": str(tmp_path / "out/act_olaf"),
    }
    assert bench_cfg["conditions"] == ["action_offset", "perception_offset", "object_shift"]
    assert bench_cfg["quick"] is True
    olaf = _stage(stages, "act_olaf").command()
    assert olaf[1:3] == ["-m", "lerobot_orpa.policies.act_olaf.make_checkpoint"]
    assert olaf[3:] == [f"--base={act}", f"--out={tmp_path / 'out' / 'act_olaf'}"]  # OLAF's own step sizes
    no_olaf = build(resolve(PipelineConfig(quick=True, output_dir=str(tmp_path / "out"), olaf=False)))
    assert "act_olaf" not in {s.name for s in no_olaf}
    no_olaf_bench = json.loads(Path(_stage(no_olaf, "benchmark").command()[1].split("=", 1)[1]).read_text())
    assert "olaf" not in no_olaf_bench["tasks"][0]["checkpoints"]
    no_rotation = PipelineConfig(quick=True, output_dir=str(tmp_path / "out"), orpa=OrpaConfig(rotation=False))
    without = build(resolve(no_rotation))
    assert not {"corrective_rot", "orpa_rot_discrete"} & {s.name for s in without}


def test_own_dataset_and_checkpoint_are_used_as_given(tmp_path):
    demos = _toy_demos(tmp_path / "my_demos")
    act = make_tiny_act(tmp_path / "my_act")
    cfg = PipelineConfig(
        output_dir=str(tmp_path / "out"),
        stop_after="act",
        demos=DemosConfig(root=str(demos), repo_id="local/toy_demos"),
        act=ActConfig(path=str(act)),
    )
    cfg = resolve(cfg)
    assert run_pipeline(cfg, build(cfg)) == {"demos": "skipped", "act": "skipped"}
    assert not (tmp_path / "out" / "demos").exists() and not (tmp_path / "out" / "act").exists()


def test_given_dataset_that_does_not_load_is_refused(tmp_path):
    (tmp_path / "broken" / "meta").mkdir(parents=True)
    (tmp_path / "broken" / "meta" / "info.json").write_text("{}")
    cfg = resolve(
        PipelineConfig(
            output_dir=str(tmp_path / "out"), stop_after="demos", demos=DemosConfig(root=str(tmp_path / "broken"))
        )
    )
    with pytest.raises(StageError, match="demos: the output you gave cannot be used"):
        run_pipeline(cfg, build(cfg))


def test_incomplete_training_output_is_not_overwritten(tmp_path):
    out = tmp_path / "out"
    _toy_demos(out / "demos")
    (out / "act" / "checkpoints").mkdir(parents=True)  # e.g. a lerobot-train killed before its checkpoint
    cfg = resolve(PipelineConfig(output_dir=str(out), stop_after="act", demos=DemosConfig(repo_id="local/toy_demos")))
    with pytest.raises(StageError, match=r"act: .*act exists but is not complete .*remove it"):
        run_pipeline(cfg, build(cfg))
    assert (out / "act" / "checkpoints").is_dir()


@pytest.mark.slow
def test_failed_stage_leaves_no_marker_and_no_output(tmp_path):
    out = tmp_path / "out"
    _toy_demos(out / "demos")
    act = make_tiny_act(tmp_path / "my_act")
    cfg = resolve(
        PipelineConfig(
            output_dir=str(out),
            stop_after="corrective_execution",
            demos=DemosConfig(repo_id="local/toy_demos"),
            act=ActConfig(path=str(act)),
            corrective=CorrectiveConfig(args=["--arm=middle"]),
        )
    )
    with pytest.raises(StageError, match=r"corrective_execution failed \(exit 1\).*logs/corrective_execution.log"):
        run_pipeline(cfg, build(cfg))
    assert "--arm='middle'" in (out / "logs" / "corrective_execution.log").read_text()  # perturb's own error
    part = out / "corrective_parts" / "execution"
    assert not part.exists() and not (out / MARKERS / "corrective_execution.json").exists()


def _snapshot(root: Path) -> dict:
    return {
        str(p.relative_to(root)): (p.stat().st_mtime_ns, p.stat().st_size)
        for p in root.rglob("*")
        if p.is_file() and "logs" not in p.parts
    }


# The quick preset with fewer demos and benchmark episodes, recorded and perturbed in the main process: the
# stages' plumbing is what these tests check (workers: the vision tier's corrective stages, test_staging).
QUICK_FLAGS = [
    "--demos.num_episodes=2",
    "--demos.num_workers=0",
    "--corrective.num_workers=0",
    "--benchmark.n_episodes=1",
]


def quick_config(out: Path) -> PipelineConfig:
    """What QUICK_FLAGS say, as the pipeline's config."""
    return PipelineConfig(
        quick=True,
        output_dir=str(out),
        demos=DemosConfig(num_episodes=2, num_workers=0),
        corrective=CorrectiveConfig(num_workers=0),
        benchmark=BenchmarkConfig(n_episodes=1),
    )


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipeline") / "state_quick"
    cmd = [
        str(Path(sys.executable).parent / "lerobot-orpa-pipeline"),
        "--quick=true",
        f"--output_dir={out}",
        *QUICK_FLAGS,
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out, proc.stdout


@pytest.mark.slow
def test_quick_pipeline_outputs_feed_the_next_stage(quick_run):
    out, stdout = quick_run
    demos = LeRobotDataset("local/orpa_transfer_demos", root=out / "demos")
    assert demos.num_episodes == 2 and demos.meta.total_frames == 400 * demos.num_episodes
    corrective = LeRobotDataset("local/orpa_transfer_corrective", root=out / "corrective")
    assert corrective.features["observation.perturbed_action"]["shape"] == (14,)  # one row a frame
    assert "observation.feedback.token" in corrective.features
    made = [json.loads(line) for line in (out / "corrective/meta/orpa_episodes.jsonl").read_text().splitlines()]
    assert {(r["perceived_env_state"], r["object_shift"]) for r in made} == {(False, False)}  # execution errors only
    records = (out / "corrective_rot/meta/orpa_episodes.jsonl").read_text().splitlines()
    rot_words = {json.loads(line)["word"] for line in records}
    assert rot_words and rot_words <= {"good", *DIRECTIONS}
    types = {}
    for name in (
        "act/checkpoints/last/pretrained_model",
        "orpa_discrete/checkpoints/last/pretrained_model",
        "orpa_continuous/checkpoints/last/pretrained_model",
        "orpa_rot_discrete/checkpoints/last/pretrained_model",
        "act_ik_discrete",
        "act_ik_continuous",
        "act_olaf",
    ):
        config = PreTrainedConfig.from_pretrained(out / name)
        types[name.split("/")[0]] = (config.type, getattr(config, "feedback_mode", None))
    assert types == {
        "act": ("act", None),
        "orpa_discrete": ("act_orpa", "discrete"),
        "orpa_continuous": ("act_orpa", "continuous"),
        "orpa_rot_discrete": ("act_orpa", "discrete"),
        "act_ik_discrete": ("act_ik", "discrete"),
        "act_ik_continuous": ("act_ik", "continuous"),
        "act_olaf": ("act_olaf", None),
    }
    results = json.loads((out / "benchmark" / "results.json").read_text())
    assert {"rows", "command", "versions"} <= set(results)
    cells = {(r["method"], r["feedback"], r["data_type"], r["condition"]) for r in results["rows"]}
    t, tr = "translation", "translation+rotation"
    assert cells == {
        (m, f, d, c)
        for m, f, d in [
            ("ACT", "none", "none"),
            ("ACT+ORPA", "discrete", t),
            ("ACT+ORPA", "continuous", t),
            ("ACT+ORPA", "discrete", tr),
            ("ACT+IK", "discrete", t),
            ("ACT+IK", "continuous", t),
            ("ACT+OLAF", "--", t),
        ]
        for c in ("none", "action_offset", "perception_offset", "object_shift")
    }
    for row in results["rows"]:
        assert set(row) >= ROW_KEYS and row["n_episodes"] == 1 and 0 <= row["success_rate"] <= 1
    assert f"results: {out / 'benchmark' / 'results.json'}" in stdout
    assert "success_vs_magnitude.png" in stdout and ".mp4" in stdout
    markers = sorted(p.stem for p in (out / MARKERS).glob("*.json"))
    assert len(markers) == 12


@pytest.mark.slow
def test_second_run_skips_every_stage_and_changes_nothing(quick_run, capsys):
    out, _ = quick_run
    before = _snapshot(out)
    done = pipeline(quick_config(out))
    assert set(done.values()) == {"skipped"} and len(done) == 12
    assert _snapshot(out) == before
    assert "ACT+ORPA" in capsys.readouterr().out  # the table is printed again from table.txt
