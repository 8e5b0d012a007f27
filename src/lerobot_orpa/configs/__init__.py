"""The project's yaml/json configs, shipped inside the package so that a wheel install has them too.

A checkout's top-level `configs/` links here, so `--config_path=configs/policy/act_state.yaml` works in one;
anywhere else, `path("policy/act_state.yaml")` gives the installed file.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from lerobot_orpa.errors import ConfigError

SUFFIXES = (".yaml", ".json")


def root() -> Path:
    """The folder holding the configs (a regular package: always a real folder)."""
    return Path(str(files(__name__)))


def names() -> list[str]:
    """Every config, as `path` takes it ("policy/act_state.yaml")."""
    base = root()
    return sorted(p.relative_to(base).as_posix() for p in base.rglob("*") if p.suffix in SUFFIXES)


def path(name: str) -> Path:
    """The installed config `name` ("policy/act_orpa_state.yaml"); a ConfigError lists the ones there are."""
    p = root() / name
    if p.suffix not in SUFFIXES or not p.is_file():
        raise ConfigError(f"no packaged config {name!r}; the package has: {', '.join(names())}")
    return p
