import os
import sys
import tempfile
from pathlib import Path

import pytest

# Nothing may reach the Hub; MuJoCo renders headless.
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("WANDB_MODE", "disabled")
# One torch thread per process, here and in every CLI a test starts (they inherit it): `make test` runs two
# workers on two cores, and two processes of two threads each ran lerobot-train 3x slower than of one each.
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).parent))

import lerobot_policy_act_orpa  # noqa: E402, F401  (the plugin registers its types, as lerobot's CLIs import it)


@pytest.fixture(scope="session", autouse=True)
def _temp_files_under_basetemp(tmp_path_factory):
    """lerobot's config loaders leave a temp .json behind per load; keep them where pytest cleans up."""
    scratch = tmp_path_factory.mktemp("tempfile")
    old_env, old_dir = os.environ.get("TMPDIR"), tempfile.tempdir
    os.environ["TMPDIR"], tempfile.tempdir = str(scratch), str(scratch)
    yield
    tempfile.tempdir = old_dir
    if old_env is None:
        os.environ.pop("TMPDIR")
    else:
        os.environ["TMPDIR"] = old_env


# The files that take longest under `make test` (measured there), longest first: the two minutes-long pipeline runs,
# then from about 2.5 min down to 10 s. pytest-xdist hands whole files to its two workers in collection order, so
# these go first and the short rest evens out the end: the workers finish together instead of one waiting.
LONGEST_FIRST = (
    "test_pipeline_vision.py",
    "test_pipeline.py",
    "test_perturb.py",
    "test_act_orpa_e2e.py",
    "test_benchmark.py",
    "test_shards.py",
    "test_env.py",
    "test_staging.py",
    "test_policy_errors.py",
    "test_sim.py",
    "test_rollout.py",
    "test_sim_record.py",
    "test_record.py",
    "test_robot.py",
)


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: each file's own order is kept
