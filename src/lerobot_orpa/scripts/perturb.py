"""lerobot-orpa-perturb: demos -> a corrective LeRobotDataset of perturbed episodes with feedback labels.

    lerobot-orpa-perturb --source.repo_id=local/demos --source.root=data/demos \
        --repo_id=local/corrective --root=data/corrective --episodes_per_demo=4 --mode=resim

The run is lerobot_orpa.data.generate.perturb; see docs/perturb.md for the flags, the frame layout and the
time alignment.
"""

from pathlib import Path

from lerobot.configs import parser

from lerobot_orpa.data.generate import PerturbConfig, perturb
from lerobot_orpa.errors import run_cli


@parser.wrap()
def _cli(cfg: PerturbConfig) -> Path:
    return perturb(cfg)


def main() -> None:
    run_cli("lerobot-orpa-perturb", _cli)


if __name__ == "__main__":
    main()
