import os
import sys
import tempfile
from pathlib import Path

import pytest

# Nothing may reach the Hub; MuJoCo renders headless.
os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("WANDB_MODE", "disabled")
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


# The files that take minutes, longest first. pytest-xdist (`make test`) hands whole files to its two workers in
# collection order, so these go first and the workers finish together instead of one waiting on the other.
LONGEST_FIRST = ("test_pipeline_vision.py", "test_pipeline.py", "test_act_orpa_e2e.py", "test_benchmark.py",
                 "test_staging.py", "test_perturb.py")


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: each file's own order is kept
