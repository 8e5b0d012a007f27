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


def pytest_collection_modifyitems(items):
    """The slow end-to-end tests first (in file order), so that `make test`'s two pytest-xdist workers take the
    long files at the start and finish together rather than one waiting on the other's last long test."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
