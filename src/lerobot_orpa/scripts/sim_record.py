"""lerobot-orpa-sim-record: scripted gym-aloha demos -> a LeRobotDataset v3 of successful episodes.

    lerobot-orpa-sim-record --task=AlohaTransferCube-v0 --repo_id=local/cube_demos --root=data/cube_demos \
        --num_episodes=50 --images=true --cameras='[top]' --num_workers=2

The run is lerobot_orpa.data.demos.record_demos; see docs/sim.md and docs/sharding.md.
"""

from pathlib import Path

from lerobot.configs import parser

from lerobot_orpa.data.demos import DemosConfig, record_demos
from lerobot_orpa.errors import run_cli


@parser.wrap()
def _cli(cfg: DemosConfig) -> Path:
    return record_demos(cfg)


def main() -> None:
    run_cli("lerobot-orpa-sim-record", _cli)


if __name__ == "__main__":
    main()
