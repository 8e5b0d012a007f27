"""`python -m lerobot_orpa.configs NAME...` prints each installed config's path, for a `--config_path=` outside a
checkout; with no NAME, the names there are."""

from __future__ import annotations

import sys

from lerobot_orpa import configs
from lerobot_orpa.errors import run_cli


def _print(names: list[str]) -> None:
    lines = [str(configs.path(n)) for n in names] if names else configs.names()
    print(*lines, sep="\n")


def main(argv: list[str] | None = None) -> None:
    names = sys.argv[1:] if argv is None else argv
    run_cli("python -m lerobot_orpa.configs", lambda: _print(names))


if __name__ == "__main__":
    main()
