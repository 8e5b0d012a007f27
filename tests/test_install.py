"""A wheel install (`pip install .`, not -e) has every module and config: the pipeline finds its yamls in the
package, not in a checkout."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from lerobot_orpa import configs
from lerobot_orpa.configs.__main__ import main as configs_main
from lerobot_orpa.errors import ConfigError
from lerobot_orpa.pipeline.config import TIERS, config_file

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGES = ("lerobot_orpa", "lerobot_policy_act_orpa")
# What the pipeline reads when no --*.config_path is given (stages.py).
PIPELINE_DEFAULTS = [
    *(f"policy/act_{tier}.yaml" for tier in TIERS),
    *(f"policy/act_orpa_{tier}.yaml" for tier in TIERS),
    "perturb/transfer_state.yaml",
]


def _source_files(suffixes: tuple[str, ...]) -> set[str]:
    return {
        p.relative_to(SRC).as_posix()
        for package in PACKAGES
        for p in (SRC / package).rglob("*")
        if p.suffix in suffixes and "__pycache__" not in p.parts
    }


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel built from a copy of the sources, so no build/ or egg-info of the checkout's is read or left."""
    tree = tmp_path_factory.mktemp("tree")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, tree / name)
    for package in PACKAGES:
        shutil.copytree(SRC / package, tree / "src" / package, ignore=shutil.ignore_patterns("__pycache__"))
    dist = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", dist, tree],
        check=True,
        capture_output=True,
    )
    (whl,) = dist.glob("*.whl")
    return whl


def test_wheel_holds_every_module_and_config(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert _source_files((".py",)) <= names
    packaged = _source_files((".yaml", ".json"))
    assert packaged == {f"lerobot_orpa/configs/{n}" for n in configs.names()} and packaged <= names


def test_installed_wheel_finds_the_pipeline_defaults(wheel, tmp_path):
    """Unpacked, as pip installs it, and run from a folder with no configs/: `python -m lerobot_orpa.configs`
    (the README's way to a config's path) finds each default in the installed package."""
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    out = subprocess.run(
        [sys.executable, "-m", "lerobot_orpa.configs", *PIPELINE_DEFAULTS],
        cwd=tmp_path,
        env={"PYTHONPATH": str(site)},
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert out == [str(site / "lerobot_orpa" / "configs" / n) for n in PIPELINE_DEFAULTS]


def test_config_file_falls_back_to_the_packaged_yaml(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no configs/ here
    for name in PIPELINE_DEFAULTS:
        assert config_file(None, f"configs/{name}") == str(configs.path(name))
    own = tmp_path / "configs" / "policy" / "act_state.yaml"
    own.parent.mkdir(parents=True)
    own.write_text("steps: 1\n")
    assert config_file(None, "configs/policy/act_state.yaml") == "configs/policy/act_state.yaml"  # the folder's own
    with pytest.raises(ConfigError, match="config file configs/policy/nope.yaml not found"):
        config_file(None, "configs/policy/nope.yaml")


def test_path_names_what_there_is():
    with pytest.raises(ConfigError, match=r"no packaged config 'policy/nope\.yaml'.*policy/act_state\.yaml"):
        configs.path("policy/nope.yaml")
    with pytest.raises(ConfigError, match="no packaged config '__init__.py'"):
        configs.path("__init__.py")
    with pytest.raises(SystemExit, match="python -m lerobot_orpa.configs: error: no packaged config 'nope.yaml'"):
        configs_main(["nope.yaml"])


def test_configs_main_lists_every_config(capsys):
    configs_main([])
    assert capsys.readouterr().out.split() == configs.names()


def test_checkout_configs_links_to_the_package():
    """The docs' `--config_path=configs/...` read in a checkout is the file the wheel ships."""
    assert (ROOT / "configs").resolve() == configs.root().resolve()
