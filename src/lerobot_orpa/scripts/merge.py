"""lerobot-orpa-merge: the folders the shards of one run wrote -> the folder the unsharded run writes.

    lerobot-orpa-merge --shards='[data/demos_0,data/demos_1]' --repo_id=local/demos --root=data/demos
    lerobot-orpa-merge --shards='[out/bench_0,out/bench_1]' --root=out/bench

The run is lerobot_orpa.merge.merge; see docs/sharding.md.
"""

from pathlib import Path

from lerobot.configs import parser

from lerobot_orpa.errors import run_cli
from lerobot_orpa.merge import MergeConfig, merge


@parser.wrap()
def _cli(cfg: MergeConfig) -> Path:
    return merge(cfg)


def main() -> None:
    run_cli("lerobot-orpa-merge", _cli)


if __name__ == "__main__":
    main()
