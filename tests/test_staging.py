"""Dataset writes never destroy what they did not make: the root's lock, a root that appears mid-run, a
killed or interrupted run (its workers, its temporaries), two runs on one root; in-process and with the
real CLIs."""

import importlib
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_orpa.data.staging import RootInUseError, staged_root
from lerobot_orpa.errors import OutputExistsError
from test_ordered_pool import alive, children, descendants, wait_for
from test_perturb import make_demo

BIN = Path(sys.executable).parent


def write(dataset: Path, text: str = "mine") -> None:
    dataset.mkdir()
    (dataset / "data.txt").write_text(text)


def kept_path(message: str) -> Path:
    return Path(re.search(r"finished dataset is kept at (\S+):", message).group(1))


@pytest.mark.parametrize("overwrite", [False, True])
def test_a_root_made_while_the_run_writes_is_left_alone_and_the_dataset_kept_beside_it(tmp_path, overwrite):
    root = tmp_path / "out"
    with pytest.raises(OutputExistsError, match=r"--root=.*out appeared while this run was writing it") as error:
        with staged_root(root, overwrite) as (dataset, _):
            write(dataset)
            root.mkdir()
            (root / "theirs.txt").write_text("theirs")
    assert [p.name for p in root.iterdir()] == ["theirs.txt"] and (root / "theirs.txt").read_text() == "theirs"
    kept = kept_path(str(error.value))
    assert kept.parent == tmp_path and (kept / "data.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["out", kept.name])  # no temp folder, no lock


def test_overwrite_replaces_only_the_root_that_was_there_at_the_start(tmp_path):
    root = tmp_path / "out"
    root.mkdir()
    (root / "old.txt").write_text("old")
    with staged_root(root, overwrite=True) as (dataset, _):
        write(dataset, "first")
    assert [p.name for p in root.iterdir()] == ["data.txt"]
    with pytest.raises(OutputExistsError, match="appeared while this run was writing it") as error:
        with staged_root(root, overwrite=True) as (dataset, _):
            write(dataset, "second")
            shutil.rmtree(root)  # another program replaces the root mid-run
            root.mkdir()
            (root / "theirs.txt").write_text("theirs")
    assert [p.name for p in root.iterdir()] == ["theirs.txt"]
    assert (kept_path(str(error.value)) / "data.txt").read_text() == "second"


def test_a_second_run_on_a_root_being_written_fails_at_once_and_leaves_the_first_alone(tmp_path):
    root = tmp_path / "out"
    with staged_root(root, overwrite=False) as (dataset, _):
        write(dataset, "first")
        with pytest.raises(RootInUseError, match=r"--root=.*out is being written by another run"):
            with staged_root(root, overwrite=True) as (other, _):
                write(other, "second")
    assert (root / "data.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_failed_session_keeps_its_saved_episodes_beside_the_root_and_names_them(tmp_path, caplog):
    """keep_failed (a person's recording): a failure after an episode was saved moves the dataset to a visible
    folder the log names; one that saved none leaves nothing; the root is never made either way."""
    root = tmp_path / "rec"
    with (
        pytest.raises(OSError, match="robot lost"),
        staged_root(root, None, "--dataset.root", keep_failed=True) as (dataset, _),
    ):
        ds = LeRobotDataset.create(
            "test/rec", 50, {"x": {"dtype": "float32", "shape": (1,), "names": None}}, root=dataset
        )
        ds.add_frame({"x": np.zeros(1, np.float32), "task": "t"})
        ds.save_episode()
        ds.finalize()
        raise OSError("robot lost")
    (kept,) = tmp_path.glob("rec.failed-*")
    assert f"its 1 saved episodes are kept at {kept}" in caplog.text
    assert LeRobotDataset("test/rec", root=kept).num_episodes == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [kept.name]
    with pytest.raises(OSError), staged_root(root, None, "--dataset.root", keep_failed=True) as (dataset, _):
        dataset.mkdir()
        raise OSError("robot lost before the first episode ended")
    assert sorted(p.name for p in tmp_path.iterdir()) == [kept.name]


def test_a_session_never_replaces_a_root(tmp_path):
    (tmp_path / "rec").mkdir()
    with pytest.raises(OutputExistsError, match=r"--dataset.root=.*rec already exists; pick another --dataset.root$"):
        with staged_root(tmp_path / "rec", None, "--dataset.root") as (dataset, _):
            write(dataset)
    assert list((tmp_path / "rec").iterdir()) == []


def test_the_next_run_removes_the_temporaries_of_a_killed_run_and_no_others(tmp_path):
    root = tmp_path / "out"
    for name in (".out.k1ll3d_x.tmp", ".out.v2.k1ll3d_x.tmp"):  # this root's; a root named `out.v2`'s
        (tmp_path / name / "dataset").mkdir(parents=True)
    (tmp_path / ".out.lock").touch()  # what a killed run leaves of its (kernel-released) lock
    with staged_root(root, overwrite=False) as (dataset, _):
        write(dataset)
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.v2.k1ll3d_x.tmp", "out"]


# The real CLIs in subprocesses: a worker each (--num_workers=1), processes seen through /proc.


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    return make_demo(tmp_path_factory.mktemp("demo") / "demo")


@pytest.fixture
def started():
    """Processes a test starts; any still running at its end are killed (by their pid), with their descendants."""
    procs: list[subprocess.Popen] = []
    yield procs
    for proc in procs:
        if proc.poll() is None:
            family = descendants(proc.pid)
            proc.kill()
            proc.wait()
            for pid in filter(alive, family):
                os.kill(pid, signal.SIGKILL)


def command(cli: str, root: Path, demo: Path, *flags: str) -> list[str]:
    if cli == "perturb":
        return [
            str(BIN / "lerobot-orpa-perturb"),
            "--source.repo_id=test/demo",
            f"--source.root={demo}",
            "--repo_id=test/corrective",
            f"--root={root}",
            "--mode=kinematic",
            *flags,
        ]
    return [str(BIN / "lerobot-orpa-sim-record"), "--repo_id=test/demos", f"--root={root}", "--num_episodes=1", *flags]


def start(started: list, cmd: list[str], **kw) -> subprocess.Popen:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    kw = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, **kw}
    proc = subprocess.Popen(cmd, env=env, text=True, **kw)
    started.append(proc)
    return proc


def worker(pid: int) -> int | None:
    """The pool's spawned worker among pid's children (the resource tracker is the other one)."""
    for kid in children(pid):
        try:
            if b"spawn_main" in Path(f"/proc/{kid}/cmdline").read_bytes():
                return kid
        except OSError:
            pass
    return None


def run_in_process(cmd: list[str], monkeypatch) -> None:
    """The command's own entry point and parser, in this process: a run that does not need to be killed or
    held (a refused run raises SystemExit with the message the command prints)."""
    module = {"lerobot-orpa-perturb": "perturb", "lerobot-orpa-sim-record": "sim_record"}[Path(cmd[0]).name]
    main = importlib.import_module(f"lerobot_orpa.scripts.{module}").main
    with monkeypatch.context() as mp:
        mp.setattr(sys, "argv", cmd)
        main()


def finish(proc: subprocess.Popen) -> tuple[int, str]:
    _, err = proc.communicate(timeout=300)
    return proc.returncode, err


def wait_gone(family: list[int], what: str) -> None:
    """Wait until none of family runs; kill the survivors if that never happens, so no test leaves orphans."""
    try:
        wait_for(lambda: not any(alive(p) for p in family), f"{what} {family} to exit", 60)
    finally:
        for pid in filter(alive, family):
            os.kill(pid, signal.SIGKILL)


@pytest.mark.slow
@pytest.mark.parametrize("cli", ["perturb", "sim-record"])
def test_a_killed_run_leaves_no_process_and_the_next_run_removes_its_temporaries(
    cli, demo, tmp_path, started, monkeypatch
):
    root = tmp_path / "out"
    many = ["--episodes_per_demo=20"] if cli == "perturb" else []
    run = start(started, command(cli, root, demo, "--num_workers=1", *many))
    wait_for(lambda: worker(run.pid), "the run's worker")
    if cli == "perturb":  # killed with its worker busy; sim-record's (1 episode) while it starts
        wait_for(lambda: list(tmp_path.glob(".out.*.tmp/dataset/data/*/*.parquet")), "the first episode")
    family = descendants(run.pid)  # the worker and multiprocessing's resource tracker
    assert len(family) >= 2 and list(tmp_path.glob(".out.*.tmp"))
    run.kill()
    run.wait()
    wait_gone(family, "the killed run's processes")
    run_in_process(command(cli, root, demo), monkeypatch)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temp folder, no lock file
    assert LeRobotDataset("test/x", root=root).num_episodes == 1


@pytest.mark.slow
def test_ctrl_c_stops_a_run_with_workers_and_leaves_nothing(demo, tmp_path, started):
    root, log = tmp_path / "w" / "out", tmp_path / "stderr.txt"
    with open(log, "w") as stderr:  # a terminal's Ctrl-C signals the whole (own) process group
        run = start(
            started,
            command("perturb", root, demo, "--num_workers=1", "--episodes_per_demo=20"),
            stderr=stderr,
            start_new_session=True,
        )
    wait_for(lambda: worker(run.pid), "the run's worker")
    family = descendants(run.pid)
    wait_for(lambda: "| 1/20" in log.read_text(), "the first episode to be written (tqdm's 1/20)")
    os.killpg(run.pid, signal.SIGINT)
    run.wait()
    assert run.returncode != 0 and "KeyboardInterrupt" in log.read_text()
    wait_gone(family, "the interrupted run's processes")
    assert list(root.parent.iterdir()) == []


@pytest.mark.slow
def test_of_two_runs_on_one_root_the_second_fails_clearly_and_the_first_writes_it_whole(
    demo, tmp_path, started, monkeypatch
):
    root = tmp_path / "out"
    first = start(started, command("perturb", root, demo, "--num_workers=1", "--episodes_per_demo=2"))
    held = wait_for(lambda: worker(first.pid), "the first run's worker")
    os.kill(held, signal.SIGSTOP)  # the first run holds the root and cannot finish until its worker goes on
    try:  # the second run in this process, the first (holding the root) in its own
        with pytest.raises(SystemExit) as second:
            run_in_process(command("perturb", root, demo, "--episodes_per_demo=3"), monkeypatch)
    finally:
        os.kill(held, signal.SIGCONT)
    err = str(second.value.code)
    assert f"--root={root} is being written by another run" in err, err[-3000:]
    rc, err = finish(first)
    assert rc == 0, err[-3000:]
    dataset = LeRobotDataset("test/corrective", root=root)
    assert dataset.num_episodes == 2 and len(dataset) == 800
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.slow
def test_a_root_made_while_a_cli_run_writes_is_kept_and_the_run_fails(demo, tmp_path, started):
    root = tmp_path / "out"
    run = start(started, command("perturb", root, demo, "--num_workers=1"))
    held = wait_for(lambda: worker(run.pid), "the run's worker")
    os.kill(held, signal.SIGSTOP)
    try:
        assert list(tmp_path.glob(".out.*.tmp"))  # the run is writing
        root.mkdir()
        (root / "theirs.txt").write_text("theirs")
    finally:
        os.kill(held, signal.SIGCONT)
    rc, err = finish(run)
    assert rc != 0 and "appeared while this run was writing it" in err, err[-3000:]
    assert [p.name for p in root.iterdir()] == ["theirs.txt"] and (root / "theirs.txt").read_text() == "theirs"
    kept = kept_path(err)
    assert LeRobotDataset("test/corrective", root=kept).num_episodes == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["out", kept.name])
