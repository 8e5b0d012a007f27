"""lerobot-orpa-perturb: direction words move the gripper the right way, datasets load and batch, labels,
alignment, determinism, bad input, all-or-nothing writes."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_orpa.core.fault import Fault
from lerobot_orpa.core.feedback import (
    ARM_ID,
    DIRECTIONS,
    FEEDBACK_ARM,
    FEEDBACK_TOKEN,
    FEEDBACK_VECTOR,
    GOOD,
    PERTURBED_ACTION,
    ROTATIONS,
    TOKEN_ID,
    TRANSLATIONS,
    token_for_error,
)
from lerobot_orpa.core.tasks import PHASES, TRANSFER_CUBE, TaskError, sample_object_pose
from lerobot_orpa.data.execution import Job, run
from lerobot_orpa.data.generate import PerturbConfig, SourceConfig, perturb
from lerobot_orpa.data.perturbation import EpisodeSpec, sample_specs
from lerobot_orpa.data.source import SourceError
from lerobot_orpa.data.staging import OverlapError, PushError
from lerobot_orpa.errors import ConfigError, OutputExistsError
from lerobot_orpa.kinematics import AlohaKinematics, KinematicsError
from lerobot_orpa.shard import ShardConfig, ShardError
from lerobot_orpa.sim import AlohaSim, scripted_trajectory

TASK = TRANSFER_CUBE
GRASP = dict(PHASES[TASK])["grasp"]
MAG = 0.03


def make_demo(root, n_episodes=1, images=None, action_dim=14, state=True, env_state=True, record=True, nan=None):
    """A demo dataset as lerobot-orpa-sim-record writes one: scripted episodes replayed in the joint task,
    with the initial object pose in meta/orpa_episodes.jsonl. images: (height, width) of a top camera.
    nan: (key, frame) of the last episode whose value is NaN, a corrupt source."""
    features = {"action": {"dtype": "float32", "shape": (action_dim,), "names": None}}
    if state:
        features["observation.state"] = {"dtype": "float32", "shape": (14,), "names": None}
    if env_state:
        features["observation.environment_state"] = {"dtype": "float32", "shape": (7,), "names": None}
    if images:
        features["observation.images.top"] = {
            "dtype": "video",
            "shape": (*images, 3),
            "names": ["height", "width", "channels"],
        }
    ds = LeRobotDataset.create("test/demo", 50, features, root=root, use_videos=True)
    records = []
    for ep in range(n_episodes):
        pose = sample_object_pose(TASK, np.random.default_rng(ep))
        actions = scripted_trajectory(TASK, pose)
        sim = AlohaSim(TASK, ("top",) if images else (), *(images or (480, 640)))
        sim.reset(pose)
        for t, action in enumerate(actions):
            frame = {"action": action[:action_dim].astype(np.float32), "task": "transfer the cube"}
            if state:
                frame["observation.state"] = sim.qpos().astype(np.float32)
            if env_state:
                frame["observation.environment_state"] = sim.env_state().astype(np.float32)
            if images:
                frame["observation.images.top"] = sim.render()["top"]
            if nan is not None and (ep, t) == (n_episodes - 1, nan[1]):
                frame[nan[0]] = np.full_like(frame[nan[0]], np.nan)
            ds.add_frame(frame)
            sim.step(action)
        ds.save_episode()
        records.append({"episode_index": ep, "seed": ep, "object_pose": pose.tolist()})
    ds.finalize()
    if record:
        (root / "meta" / "orpa_episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return root


def cfg_for(demo, root, **kw):
    return PerturbConfig(source=SourceConfig("test/demo", str(demo)), repo_id="test/corrective", root=str(root), **kw)


def columns(root):
    ds = LeRobotDataset("test/corrective", root=root)
    hf = ds.hf_dataset.with_format("numpy")
    return ds, {k: np.asarray(hf[k]) for k in hf.column_names}


def records(root):
    return [json.loads(line) for line in (root / "meta" / "orpa_episodes.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    return make_demo(tmp_path_factory.mktemp("demo") / "demo")


@pytest.fixture(scope="module")
def kin():
    return AlohaKinematics()


@pytest.fixture(scope="module")
def corrective(demo, tmp_path_factory):
    """resim, 3 episodes of one demo: one `good`, two `too_left`, perception-failure env state."""
    root = tmp_path_factory.mktemp("out") / "corrective"
    perturb(
        cfg_for(
            demo,
            root,
            directions=["too_left"],
            episodes_per_demo=3,
            good_fraction=1 / 3,
            magnitude_min=0.02,
            magnitude_max=0.04,
            perceived_env_state=True,
            seed=0,
        )
    )
    return root


def grip_delta(kin, perturbed, reference, arm, t):
    return np.r_[kin.fk(perturbed[t], arm)[0] - kin.fk(reference[t], arm)[0], np.zeros(3)]


# A re-planned perturbation (perception errors) lands within 30%, not 20%: the planner's forearm-roll spring
# (sim.scripted._PLAN_ROLL_STIFFNESS) resists the wrist turn a sideways offset needs, and a 3 cm `too_far`
# lands 3.7 cm (right arm) / 3.9 cm (left) far. Shifted actions (IK) land within IK's accuracy.
REPLANNED_REL = 0.3


def assert_moved_as_word(delta, word, magnitude, rel=0.05):
    """The gripper moved along the word's axis by ~magnitude (rel), and that axis dominates."""
    along = float(delta[:3] @ DIRECTIONS[word][:3])
    assert along == pytest.approx(magnitude, rel=rel), (word, delta)
    assert token_for_error(delta, tolerance=0.2 * magnitude) == word, (word, delta)


@pytest.mark.parametrize(("mode", "replan"), [("resim", False), ("resim", True), ("kinematic", False)])
@pytest.mark.parametrize("arm", ["left", "right"])
@pytest.mark.parametrize("word", TRANSLATIONS)
def test_word_moves_gripper_that_way_at_grasp(demo, kin, mode, replan, arm, word):
    pose = sample_object_pose(TASK, np.random.default_rng(0))
    reference = LeRobotDataset("test/demo", root=demo).hf_dataset.with_format("numpy")["action"]
    reference = np.asarray(reference, dtype=np.float64)
    spec = EpisodeSpec(0, 0, Fault(word, MAG, arm), "start", 0, seed=0, mode=mode)
    execution = run(Job(spec, TASK, reference, pose, replan=replan))
    rel = REPLANNED_REL if replan else 0.05
    assert_moved_as_word(grip_delta(kin, execution.perturbed, reference, arm, GRASP), word, MAG, rel)
    other = "right" if arm == "left" else "left"
    assert np.linalg.norm(grip_delta(kin, execution.perturbed, reference, other, GRASP)) < 0.2 * MAG


def test_corrective_dataset_labels_and_alignment(corrective, demo, kin):
    ds, col = columns(corrective)
    _, src = columns_of_demo(demo)
    recs = records(corrective)
    assert ds.num_episodes == 3 and [r["word"] for r in recs].count("good") == 1
    for rec in recs:
        frames = col["episode_index"] == rec["episode_index"]
        perturbed = col[PERTURBED_ACTION][frames]
        assert perturbed.shape == (400, 14)  # one row a frame: trainers cut the chunks
        # action is the reference demo action at the same t
        np.testing.assert_array_equal(col["action"][frames], src["action"])
        tokens = col[FEEDBACK_TOKEN][frames].reshape(-1)  # lerobot stores (1,) features as scalars
        if rec["word"] == "good":
            assert (tokens == GOOD).all() and not col[FEEDBACK_VECTOR][frames].any()
            np.testing.assert_array_equal(perturbed, src["action"])
            continue
        assert (tokens == TOKEN_ID["too_left"]).all()
        np.testing.assert_allclose(
            col[FEEDBACK_VECTOR][frames], np.tile(DIRECTIONS["too_left"] * rec["magnitude"], (400, 1)), rtol=1e-6
        )
        assert (col[FEEDBACK_ARM][frames].reshape(-1) == ARM_ID[rec["arm"]]).all()
        assert 0.02 <= rec["magnitude"] <= 0.04 and rec["start_step"] == 0
        assert_moved_as_word(
            grip_delta(kin, perturbed, src["action"], rec["arm"], GRASP), "too_left", rec["magnitude"], REPLANNED_REL
        )
        # Re-simulating perturbed[t] reproduces the stored states: it is the action executed at t. The stored
        # environment_state is the perceived (displaced) cube: true position + offset.
        sim = AlohaSim(TASK)
        sim.reset(np.array(rec["object_pose"]))
        for t in range(400):
            np.testing.assert_allclose(col["observation.state"][frames][t], sim.qpos(), atol=1e-5)
            np.testing.assert_allclose(
                col["observation.environment_state"][frames][t][:3], sim.env_state()[:3] + rec["offset"][:3], atol=1e-5
            )
            sim.step(perturbed[t])


def columns_of_demo(demo):
    ds = LeRobotDataset("test/demo", root=demo)
    hf = ds.hf_dataset.with_format("numpy")
    return ds, {k: np.asarray(hf[k]) for k in hf.column_names}


def test_batches_through_dataloader_with_action_chunks(corrective):
    ds = LeRobotDataset("test/corrective", root=corrective, delta_timestamps={"action": [i / 50 for i in range(10)]})
    batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=4, shuffle=True)))
    assert batch["action"].shape == (4, 10, 14)
    assert batch[PERTURBED_ACTION].shape == (4, 14) and batch[PERTURBED_ACTION].dtype == torch.float32
    assert batch[FEEDBACK_TOKEN].numel() == 4 and batch[FEEDBACK_TOKEN].dtype == torch.int64
    assert batch[FEEDBACK_VECTOR].shape == (4, 6)


def test_kinematic_mode_copies_observations_and_is_deterministic(demo, kin, tmp_path):
    kw = dict(mode="kinematic", episodes_per_demo=2, good_fraction=0.0, seed=3, directions=["too_far", "too_high"])
    a = perturb(cfg_for(demo, tmp_path / "a", **kw))
    b = perturb(cfg_for(demo, tmp_path / "b", **kw))
    c = perturb(cfg_for(demo, tmp_path / "c", **{**kw, "seed": 4}))
    _, ca = columns(a)
    _, cb = columns(b)
    _, src = columns_of_demo(demo)
    for key in ("action", "observation.state", "observation.environment_state", PERTURBED_ACTION, FEEDBACK_VECTOR):
        np.testing.assert_array_equal(ca[key], cb[key])
    assert records(a) == records(b) and records(a) != records(c)
    for rec in records(a):
        frames = ca["episode_index"] == rec["episode_index"]
        np.testing.assert_array_equal(ca["observation.state"][frames], src["observation.state"])
        np.testing.assert_array_equal(ca["observation.environment_state"][frames], src["observation.environment_state"])
        assert_moved_as_word(
            grip_delta(kin, ca[PERTURBED_ACTION][frames], src["action"], rec["arm"], GRASP),
            rec["word"],
            rec["magnitude"],
        )


def test_action_only_fraction_mixes_demo_observations_into_a_resim_dataset(demo, kin, tmp_path):
    kw = dict(
        episodes_per_demo=4,
        good_fraction=0.25,
        seed=2,
        directions=["too_left"],
        magnitude_min=0.03,
        magnitude_max=0.03,
        arm="right",
    )
    plain = records(perturb(cfg_for(demo, tmp_path / "plain", **kw)))
    root = perturb(cfg_for(demo, tmp_path / "mixed", action_only_fraction=2 / 3, **kw))
    mixed = records(root)
    # the same draws; 2 of the 3 perturbed episodes become action-only, the `good` one stays as it was
    strip = lambda r: {k: v for k, v in r.items() if k != "mode"}  # noqa: E731
    assert [strip(r) for r in mixed] == [strip(r) for r in plain]
    assert [r["mode"] for r in plain] == ["resim"] * 4
    assert sorted(r["mode"] for r in mixed if r["word"] != "good") == ["kinematic", "kinematic", "resim"]
    assert [r["mode"] for r in mixed if r["word"] == "good"] == ["resim"]
    _, col = columns(root)
    _, src = columns_of_demo(demo)
    for rec in mixed:
        frames = col["episode_index"] == rec["episode_index"]
        state = col["observation.state"][frames]
        if rec["mode"] == "kinematic":  # action-only: the demo's own observations
            np.testing.assert_array_equal(state, src["observation.state"])
        if rec["word"] != "good":
            if rec["mode"] == "resim":  # the offset arm's own observations, off the demo's
                assert np.abs(state - src["observation.state"]).max() > 0.01
            assert_moved_as_word(
                grip_delta(kin, col[PERTURBED_ACTION][frames], src["action"], "right", GRASP), "too_left", 0.03
            )


def test_execution_fraction_puts_the_error_in_the_execution_not_the_chunk(demo, kin, tmp_path):
    """An execution error (action_offset): the chunk is the demo's, the arm runs shifted, and the target is
    the command that, run through the same shift, puts the grip point back on the demo's."""
    from lerobot_orpa.kinematics.shift import StreamShift

    kw = dict(
        episodes_per_demo=2,
        good_fraction=0.5,
        seed=2,
        directions=["too_left"],
        magnitude_min=0.03,
        magnitude_max=0.03,
        arm="right",
        execution_fraction=1.0,
    )
    root = perturb(cfg_for(demo, tmp_path / "o", **kw))
    assert sorted((r["word"], r["execution"]) for r in records(root)) == [("good", False), ("too_left", True)]
    _, col = columns(root)
    _, src = columns_of_demo(demo)
    rec = next(r for r in records(root) if r["execution"])
    frames = col["episode_index"] == rec["episode_index"]
    np.testing.assert_array_equal(col[PERTURBED_ACTION][frames], src["action"])  # the base's own actions
    assert np.abs(col["observation.state"][frames] - src["observation.state"]).max() > 0.01  # run shifted
    target = col["action"][frames]
    assert_moved_as_word(grip_delta(kin, target, src["action"], "right", GRASP), "too_right", 0.03)
    fault = StreamShift(kin, "right", np.array(rec["offset"]))
    for t in (0, 60, GRASP, 200):
        executed = target[t] + fault.delta(target[t])
        np.testing.assert_allclose(kin.fk(executed, "right")[0], kin.fk(src["action"][t], "right")[0], atol=2e-3)
    good = col["episode_index"] == next(r["episode_index"] for r in records(root) if not r["execution"])
    np.testing.assert_array_equal(col["action"][good], src["action"])


@pytest.mark.slow
def test_workers_give_the_same_dataset(demo, tmp_path):
    kw = dict(mode="kinematic", episodes_per_demo=2, good_fraction=0.5, seed=5, arm="left")
    _, serial = columns(perturb(cfg_for(demo, tmp_path / "serial", **kw)))
    _, parallel = columns(perturb(cfg_for(demo, tmp_path / "parallel", num_workers=2, **kw)))
    np.testing.assert_array_equal(serial[PERTURBED_ACTION], parallel[PERTURBED_ACTION])
    np.testing.assert_array_equal(serial[FEEDBACK_TOKEN], parallel[FEEDBACK_TOKEN])


def test_start_phase_starts_the_perturbation_there(demo, tmp_path):
    root = perturb(cfg_for(demo, tmp_path / "o", mode="kinematic", start_phase="lift", good_fraction=0, arm="right"))
    _, col = columns(root)
    _, src = columns_of_demo(demo)
    lift = dict(PHASES[TASK])["lift"]
    assert records(root)[0]["start_step"] == lift
    first = col[PERTURBED_ACTION]
    np.testing.assert_array_equal(first[:lift], src["action"][:lift])
    assert np.abs(first[lift:] - src["action"][lift:]).max() > 1e-3
    # the label is on every frame, also before the start (the residual target is zero there)
    assert (col[FEEDBACK_TOKEN].reshape(-1) == TOKEN_ID[records(root)[0]["word"]]).all()


@pytest.fixture(scope="module")
def bad_sources(tmp_path_factory):
    base = tmp_path_factory.mktemp("bad")
    return {
        "no_state": make_demo(base / "no_state", state=False),
        "dim7": make_demo(base / "dim7", action_dim=7),
        "no_pose": make_demo(base / "no_pose", env_state=False, record=False),
    }


@pytest.mark.parametrize(
    ("source", "kw", "error", "match"),
    [
        ("no_state", {}, SourceError, "observation.state"),
        ("dim7", {}, SourceError, "'action' has shape"),
        ("no_pose", {"mode": "resim"}, SourceError, "--mode=resim needs each episode's initial object pose"),
        (None, {"directions": ["too_sideways"]}, ConfigError, "--directions"),
        (None, {"magnitude_min": -0.01}, ConfigError, "--magnitude_min"),
        (
            None,
            {"magnitude_min": 0.05, "magnitude_max": 0.01},
            ConfigError,
            "--magnitude_min=0.05 is above --magnitude_max",
        ),
        (
            None,
            {"rotation_magnitude_min": 0.3, "rotation_magnitude_max": 0.1},
            ConfigError,
            "--rotation_magnitude_min=0.3",
        ),
        (None, {"rotation_magnitude_min": -0.1}, ConfigError, "--rotation_magnitude_min=-0.1"),
        (None, {"start_phase": "dance"}, TaskError, "--start_phase='dance'"),
        (None, {"mode": "telepathy"}, ConfigError, "--mode"),
        (None, {"task": "AlohaPushT-v0"}, ConfigError, "--task"),
        (None, {"arm": "middle"}, ConfigError, "--arm"),
        (None, {"good_fraction": 1.5}, ConfigError, "--good_fraction"),
        (None, {"mode": "kinematic", "perceived_env_state": True}, ConfigError, "--perceived_env_state"),
        (None, {"action_only_fraction": 1.5}, ConfigError, "--action_only_fraction=1.5 must be in"),
        (None, {"mode": "kinematic", "action_only_fraction": 0.5}, ConfigError, "--action_only_fraction=0.5 mixes"),
        (None, {"execution_fraction": -0.5}, ConfigError, "--execution_fraction=-0.5 must be in"),
        (None, {"execution_fraction": 0.5, "perceived_env_state": True}, ConfigError, "--perceived_env_state=true"),
        (None, {"magnitude_max": float("nan")}, ConfigError, "--magnitude_max=nan must be a finite number"),
        (None, {"magnitude_max": float("inf")}, ConfigError, "--magnitude_max=inf must be a finite number"),
        (None, {"magnitude_min": float("nan")}, ConfigError, "--magnitude_min=nan must be a finite number"),
        (
            None,
            {"rotation_magnitude_max": float("inf")},
            ConfigError,
            "--rotation_magnitude_max=inf must be a finite number",
        ),
        (
            None,
            {"rotation_magnitude_min": float("nan")},
            ConfigError,
            "--rotation_magnitude_min=nan must be a finite number",
        ),
        (None, {"good_fraction": float("nan")}, ConfigError, r"--good_fraction=nan must be in \[0, 1\]"),
        (None, {"execution_fraction": float("inf")}, ConfigError, r"--execution_fraction=inf must be in \[0, 1\]"),
        (None, {"shard": ShardConfig(0, 2)}, ShardError, "--shard.count=2 is more than the 1 corrective episodes"),
    ],
)
def test_bad_input_names_the_flag(demo, bad_sources, tmp_path, source, kw, error, match):
    src = demo if source is None else bad_sources[source]
    with pytest.raises(error, match=match):
        perturb(cfg_for(src, tmp_path / "out", **kw))
    assert sorted(tmp_path.iterdir()) == []  # no dataset, no staging folder, no lock


def test_refuses_existing_root_and_failed_run_leaves_nothing(demo, tmp_path):
    (tmp_path / "taken").mkdir()
    with pytest.raises(OutputExistsError, match="--overwrite=true"):
        perturb(cfg_for(demo, tmp_path / "taken", mode="kinematic"))
    # 1.5 m is out of reach: IK fails mid-run; no dataset, no temp folder is left behind
    with pytest.raises(KinematicsError, match="cannot reach"):
        perturb(
            cfg_for(demo, tmp_path / "failed", mode="kinematic", magnitude_min=1.5, magnitude_max=1.5, good_fraction=0)
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


@pytest.mark.parametrize("where", ["same", "containing", "inside"])
def test_overwrite_refuses_a_root_that_is_contains_or_is_inside_the_source(demo, tmp_path, where):
    source = tmp_path / "data" / "demos"
    shutil.copytree(demo, source)
    before = sorted((p.relative_to(source), p.stat().st_size) for p in source.rglob("*"))
    # the same folder spelled differently, its parent, one of its own folders
    root = {"same": source / ".." / "demos", "containing": tmp_path / "data", "inside": source / "meta"}[where]
    with pytest.raises(OverlapError, match=r"--root=.* is, contains or is inside --source.root=.*demos"):
        perturb(cfg_for(source, root, mode="kinematic", overwrite=True))
    assert sorted((p.relative_to(source), p.stat().st_size) for p in source.rglob("*")) == before
    assert LeRobotDataset("test/demo", root=source).num_episodes == 1


@pytest.fixture(scope="module")
def corrupt_sources(demo, tmp_path_factory):
    """Sources with one NaN: in a column (episode 1 of 2, or the only episode), or in a recorded object pose."""
    base = tmp_path_factory.mktemp("corrupt")
    sources = {
        "action": make_demo(base / "action", n_episodes=2, nan=("action", 123)),
        "observation.state": make_demo(base / "state", nan=("observation.state", 7)),
        "observation.environment_state": make_demo(base / "env", nan=("observation.environment_state", 7)),
        "object_pose": shutil.copytree(demo, base / "pose"),
    }
    record = records(demo)[0]
    record["object_pose"][1] = float("nan")
    (sources["object_pose"] / "meta" / "orpa_episodes.jsonl").write_text(json.dumps(record) + "\n")
    return sources


@pytest.mark.parametrize("mode", ["kinematic", "resim"])
@pytest.mark.parametrize(
    ("column", "match"),
    [
        ("action", r"source episode 1 frame 123 has a non-finite 'action' \(\[nan, "),
        ("observation.state", r"source episode 0 frame 7 has a non-finite 'observation.state'"),
        ("observation.environment_state", r"source episode 0 frame 7 has a non-finite 'observation.environment_state'"),
    ],
)
def test_a_source_with_non_finite_values_is_refused_naming_episode_frame_and_column(
    corrupt_sources, tmp_path, mode, column, match
):
    with pytest.raises(SourceError, match=match):
        perturb(cfg_for(corrupt_sources[column], tmp_path / "out", mode=mode))
    assert not (tmp_path / "out").exists()


def test_resim_refuses_a_non_finite_recorded_object_pose(corrupt_sources, tmp_path):
    with pytest.raises(SourceError, match=r"source episode 0 has a non-finite initial object pose \[.*nan"):
        perturb(cfg_for(corrupt_sources["object_pose"], tmp_path / "out", mode="resim"))
    assert not (tmp_path / "out").exists()


def test_push_to_hub_offline_keeps_local_dataset(demo, tmp_path, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    root = tmp_path / "o"
    with pytest.raises(PushError, match="local dataset at .* is complete"):
        perturb(cfg_for(demo, root, mode="kinematic", push_to_hub=True, hub_repo_id="nobody/corrective"))
    assert LeRobotDataset("test/corrective", root=root).num_episodes == 1


@pytest.mark.slow
def test_cli_runs_and_reports_bad_flags(demo, tmp_path, capsys):
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    exe = [
        sys.executable,
        "-m",
        "lerobot_orpa.scripts.perturb",
        "--source.repo_id=test/demo",
        f"--source.root={demo}",
        "--repo_id=test/corrective",
    ]
    from lerobot_orpa.scripts.perturb import main  # a refused run through the same entry point, in this process

    with pytest.MonkeyPatch.context() as mp, pytest.raises(SystemExit) as bad:  # refused as the flags are parsed
        mp.setattr(sys, "argv", ["lerobot-orpa-perturb", *exe[3:], f"--root={tmp_path / 'x'}", "--magnitude_min=-1"])
        main()
    assert bad.value.code == 1 and "error: --magnitude_min=-1.0 / --magnitude_max" in capsys.readouterr().err
    with pytest.MonkeyPatch.context() as mp, pytest.raises(SystemExit) as bad:  # refused once the run starts
        missing = tmp_path / "no"
        mp.setattr(
            sys,
            "argv",
            [
                "lerobot-orpa-perturb",
                "--source.repo_id=test/demo",
                f"--source.root={missing}",
                "--repo_id=test/corrective",
                f"--root={tmp_path / 'x'}",
            ],
        )
        main()
    assert str(bad.value.code).startswith(f"lerobot-orpa-perturb: error: --source.root={missing} does not exist")
    assert not (tmp_path / "x").exists()
    ok = subprocess.run(
        [
            *exe,
            f"--root={tmp_path / 'y'}",
            "--mode=kinematic",
            "--directions=[too_cw,tilted_up]",
            "--episodes_per_demo=3",
            "--good_fraction=0",
            "--rotation_magnitude_min=0.15",
            "--rotation_magnitude_max=0.3",
        ],
        env=env,
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert "episodes/s" in ok.stdout
    recs = records(tmp_path / "y")
    assert {r["word"] for r in recs} <= {"too_cw", "tilted_up"} and all(0.15 <= r["magnitude"] <= 0.3 for r in recs)


def test_rotation_words_draw_radians_from_their_own_range():
    words = ["too_left", "too_far", "too_cw", "tilted_up"]
    args = (30, 2, words, 0.02, 0.03, "both", "start", 0, 0.1, 3)
    mixed, shared = sample_specs(*args, rotation_min=0.15, rotation_max=0.3), sample_specs(*args)
    rot = [s.fault.size for s in mixed if s.fault.word in ROTATIONS]
    assert rot and all(0.15 <= m <= 0.3 for m in rot)
    assert all(0.02 <= s.fault.size <= 0.03 for s in shared if not s.fault.good)
    # the rotation range changes the rotations' sizes and nothing else that is drawn
    same = lambda s: (  # noqa: E731
        s.fault.word,
        s.fault.arm,
        s.seed,
        s.fault.size if s.fault.word not in ROTATIONS else None,
    )
    assert [same(s) for s in mixed] == [same(s) for s in shared]


@pytest.mark.slow
def test_vision_tier_resim_renders_and_kinematic_copies_images(tmp_path):
    demo = make_demo(tmp_path / "demo", images=(48, 64))
    for mode in ("resim", "kinematic"):
        root = perturb(cfg_for(demo, tmp_path / mode, mode=mode, good_fraction=1.0))
        ds = LeRobotDataset("test/corrective", root=root)
        assert ds.features["observation.images.top"]["shape"] == (48, 64, 3)
        item, src = ds[150], LeRobotDataset("test/demo", root=demo)[150]
        assert item["observation.images.top"].shape == (3, 48, 64)
        # a `good` episode re-simulated (or copied) looks like the demo (video compression aside)
        assert (item["observation.images.top"] - src["observation.images.top"]).abs().mean() < 0.03


def _mink_ik(kin, qpos14, arm, target_pos, target_quat=None):
    """The straightforward solve: AlohaKinematics._solve's loop with one mink.solve_ik call a step."""
    import mink
    import mujoco

    from lerobot_orpa.kinematics import ARM_JOINTS, aloha

    full = target_quat is not None
    weight, rot_tolerance = (aloha.FULL_ORIENTATION, kin.rot_tolerance) if full else (0.0, np.inf)
    rotation = mink.SO3(target_quat / np.linalg.norm(target_quat)) if full else mink.SO3.identity()
    target = mink.SE3.from_rotation_and_translation(rotation, np.asarray(target_pos, dtype=np.float64))
    task = mink.FrameTask(
        f"{arm}_grip", "site", position_cost=1.0, orientation_cost=weight, lm_damping=aloha.LM_DAMPING
    )
    task.set_target(target)
    config = mink.Configuration(kin.model)
    config.update(np.clip(kin._model_q(qpos14), kin.lower, kin.upper))
    limits = [mink.ConfigurationLimit(kin.model, gain=aloha.LIMIT_GAIN)]
    site = kin.model.site(f"{arm}_grip").id
    last = np.inf
    for _ in range(kin.max_iters):
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, config.data.site_xmat[site])
        pos_err = float(np.linalg.norm(config.data.site_xpos[site] - target.translation()))
        rot_err = float(np.linalg.norm((target.rotation().inverse() @ mink.SO3(quat)).log())) if full else 0.0
        if (pos_err < kin.pos_tolerance and rot_err < rot_tolerance) or last - (pos_err + 0.1 * rot_err) < 1e-7:
            break
        last = pos_err + 0.1 * rot_err
        v = mink.solve_ik(config, [task], dt=1.0, solver="daqp", damping=aloha.DAMPING, limits=limits)
        config.integrate_inplace(v * min(1.0, aloha.MAX_STEP / max(np.abs(v).max(), 1e-12)), 1.0)
    assert pos_err < aloha.ACCEPT_POS and rot_err < rot_tolerance, "pick a reachable target for this test"
    out = np.array(qpos14, dtype=np.float64)
    joints = slice(0, 6) if arm == "left" else slice(6, 12)
    out[ARM_JOINTS[arm]] = config.q[joints]
    return out


def test_ik_is_mink_solve_ik_bit_for_bit(demo, kin):
    """The IK step calls daqp itself instead of going through mink.solve_ik and qpsolvers: the same arrays
    into the same solver, so the same bits, for position-only and full-pose targets."""
    import mink

    reference = np.asarray(LeRobotDataset("test/demo", root=demo).hf_dataset.with_format("numpy")["action"], float)
    turn = mink.SO3.from_rpy_radians(0.0, 0.0, 0.1)
    for t in (0, 60, GRASP, 250, 399):
        for arm in ("left", "right"):
            pos, quat = kin.fk(reference[t], arm)
            shifted = pos + np.array([0.02, -0.015, 0.01])
            np.testing.assert_array_equal(kin.ik(reference[t], arm, shifted), _mink_ik(kin, reference[t], arm, shifted))
            turned = (turn @ mink.SO3(quat)).wxyz
            np.testing.assert_array_equal(
                kin.ik(reference[t], arm, pos, turned), _mink_ik(kin, reference[t], arm, pos, turned)
            )


@pytest.mark.parametrize("arm", ["left", "right"])
def test_a_translation_solved_for_all_frames_at_once_matches_frame_by_frame(demo, kin, arm):
    """offset_trajectory solves a translation's frames together (shift_many); frame_by_frame=True is a
    StreamShift of shift_joints calls, bit for bit (resim executes it). The two agree to 1e-9 rad."""
    from lerobot_orpa.kinematics.shift import StreamShift

    reference = np.asarray(LeRobotDataset("test/demo", root=demo).hf_dataset.with_format("numpy")["action"], float)
    for word in ("too_left", "too_close", "too_high"):
        offset = DIRECTIONS[word] * MAG
        together = kin.offset_trajectory(reference, arm, offset)
        one_by_one = kin.offset_trajectory(reference, arm, offset, frame_by_frame=True)
        stream = StreamShift(kin, arm, offset, resolve_rad=0.0)
        np.testing.assert_array_equal(one_by_one, np.stack([a + stream.delta(a) for a in reference]))
        assert np.abs(together - one_by_one).max() < 1e-9
        assert np.abs(together - reference).max() > 0.01  # it did move the arm
        solved, ok = kin.shift_many(reference, arm, offset)
        assert ok.all()
        for t in range(0, 400, 57):
            np.testing.assert_allclose(solved[t], kin.shift_joints(reference[t], arm, offset), rtol=0, atol=1e-9)


def test_shift_many_leaves_to_shift_joints_the_rows_it_cannot_stand_for(demo, kin):
    from lerobot_orpa.kinematics import KinematicsError

    reference = np.asarray(LeRobotDataset("test/demo", root=demo).hf_dataset.with_format("numpy")["action"], float)
    rows = reference[[0, GRASP, 300]].copy()
    rows[1, 3] = np.nan
    solved, ok = kin.shift_many(rows, "right", DIRECTIONS["too_far"] * MAG)
    assert ok.tolist() == [True, False, True]
    np.testing.assert_allclose(solved[2], kin.shift_joints(rows[2], "right", DIRECTIONS["too_far"] * MAG), atol=1e-9)
    at_limit = rows[0].copy()
    at_limit[7] = kin.joint_limits("right")[0][0]  # the right waist at its limit: mink's QP would cut the step
    _, ok = kin.shift_many(at_limit[None], "right", [0.03, 0, 0, 0, 0, 0])
    assert not ok[0] and kin.shift_joints(at_limit, "right", [0.03, 0, 0, 0, 0, 0]).shape == (14,)
    _, ok = kin.shift_many(rows[[0, 2]], "right", [1.5, 0, 0, 0, 0, 0])  # out of reach: shift_joints says why
    assert not ok.any()
    with pytest.raises(KinematicsError, match="cannot reach"):
        kin.shift_joints(rows[0], "right", [1.5, 0, 0, 0, 0, 0])
    with pytest.raises(KinematicsError, match="translations"):
        kin.shift_many(rows, "right", DIRECTIONS["too_cw"] * 0.2)


def test_state_tier_episodes_written_at_once_equal_add_frame_ones(demo, tmp_path):
    """Without cameras an episode goes to lerobot's save_episode as one buffer (and lerobot's per-frame image
    embedding is skipped, there being no image): the files hold what add_frame frame by frame writes."""
    from lerobot.utils.constants import DEFAULT_FEATURES

    root = perturb(
        cfg_for(
            demo,
            tmp_path / "at_once",
            mode="kinematic",
            episodes_per_demo=2,
            good_fraction=0.5,
            seed=1,
            execution_fraction=1.0,
        )
    )
    fast, col = columns(root)
    features = {k: v for k, v in fast.meta.features.items() if k not in DEFAULT_FEATURES}
    slow = LeRobotDataset.create("test/corrective", fast.fps, features, root=tmp_path / "by_frame")
    for episode in range(fast.num_episodes):
        for i in np.flatnonzero(col["episode_index"] == episode):
            slow.add_frame(
                {
                    **{k: col[k][i].reshape(features[k]["shape"]) for k in features},
                    "task": fast.meta.tasks.index[col["task_index"][i]],
                }
            )
        slow.save_episode()
    slow.finalize()
    _, expected = columns(tmp_path / "by_frame")
    assert col.keys() == expected.keys()
    for key in col:
        np.testing.assert_array_equal(col[key], expected[key], err_msg=key)
    stats = [json.loads((r / "meta" / "stats.json").read_text()) for r in (root, tmp_path / "by_frame")]
    assert stats[0] == stats[1]
    by_frame = LeRobotDataset("test/corrective", root=tmp_path / "by_frame").meta.episodes.to_pandas()
    assert fast.meta.episodes.to_pandas().equals(by_frame)


@pytest.mark.parametrize("import_main", [True, False])
def test_workers_skip_importing_the_script_unless_asked(tmp_path, import_main):
    """import_main=False: spawned workers do not re-run the parent's __main__ (perturb's imports lerobot and
    torch); results come in order either way."""
    log = tmp_path / "runs.txt"
    script = tmp_path / "script.py"
    script.write_text(
        "import math, sys\n"
        f"open({str(log)!r}, 'a').write(__name__ + '\\n')\n"
        "from lerobot_orpa.parallel import ordered_map\n"
        "if __name__ == '__main__':\n"
        f"    out = list(ordered_map(math.factorial, range(40), 2, import_main={import_main}))\n"
        "    assert out == [math.factorial(i) for i in range(40)], out\n"
    )
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert log.read_text().split() == ["__main__"] + (["__mp_main__"] * 2 if import_main else [])


def test_object_shift_moves_the_object_where_the_demo_misses_it_and_targets_the_replanned_demo(demo, kin, tmp_path):
    """The object lies 3 cm right of the demo's pose, so the demo's gripper ends too left of it: labelled
    `too_left`; the target is the demo planned for where the cube lies, and the action-only episode observes that
    plan run."""
    kw = dict(
        episodes_per_demo=3,
        good_fraction=1 / 3,
        seed=2,
        directions=["too_left"],
        magnitude_min=0.03,
        magnitude_max=0.03,
        arm="right",
        object_shift=True,
        action_only_fraction=0.5,
    )
    root = perturb(cfg_for(demo, tmp_path / "o", **kw))
    _, col = columns(root)
    _, src = columns_of_demo(demo)
    pose = np.asarray(records(root)[0]["object_pose"])
    moved = Fault("too_right", 0.03, "right").displace(pose, TASK)
    replanned = scripted_trajectory(TASK, moved)
    for rec in records(root):
        frames = col["episode_index"] == rec["episode_index"]
        if rec["word"] == "good":
            np.testing.assert_array_equal(col["action"][frames], src["action"])
            continue
        np.testing.assert_array_equal(col[PERTURBED_ACTION][frames], src["action"])  # the base's own actions
        np.testing.assert_allclose(col["action"][frames], replanned, atol=1e-6)
        np.testing.assert_allclose(col["observation.environment_state"][frames][0], moved, atol=1e-6)
        assert_moved_as_word(grip_delta(kin, src["action"], replanned, "right", GRASP), "too_left", 0.03, rel=0.3)
        run = AlohaSim(TASK)  # action-only: the re-planned demo run; else the demo's miss
        run.reset(moved)
        for t, action in enumerate(replanned if rec["mode"] == "kinematic" else src["action"]):
            if t in (0, 150, GRASP):
                np.testing.assert_allclose(col["observation.state"][frames][t], run.qpos(), atol=1e-5)
            run.step(action)


def test_object_shift_is_one_error_kind_a_dataset(demo, tmp_path):
    with pytest.raises(ConfigError, match="--object_shift=true"):
        cfg_for(demo, tmp_path / "o", object_shift=True, perceived_env_state=True)
    with pytest.raises(ConfigError, match="lerobot-orpa-merge"):
        cfg_for(demo, tmp_path / "o", object_shift=True, execution_fraction=0.5)
