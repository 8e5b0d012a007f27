"""Write an act_olaf checkpoint for `lerobot-eval --policy.path`: nothing is trained, the base is copied in.

    python -m lerobot_orpa.policies.act_olaf.make_checkpoint --base=<ACT checkpoint folder> --out=<dir> \
        [--translation_step=0.01] [--yaw_step=0.1]

The folder is written beside --out and moved into place at the end, so a failed run leaves no
half-checkpoint at --out.
"""

from dataclasses import dataclass
from pathlib import Path

import draccus

from lerobot_orpa.errors import run_cli
from lerobot_orpa.policies.act_olaf.configuration_act_olaf import TRANSLATION_STEP, YAW_STEP, ActOlafConfig
from lerobot_orpa.policies.act_olaf.modeling_act_olaf import ActOlafPolicy
from lerobot_orpa.policies.act_olaf.processor_act_olaf import make_act_olaf_pre_post_processors
from lerobot_orpa.policies.ee_correction import write_checkpoint
from lerobot_orpa.policies.frozen_base import PolicyConfigError

PROG = "python -m lerobot_orpa.policies.act_olaf.make_checkpoint"


@dataclass
class MakeCheckpointConfig:
    base: str | None = None
    out: str | None = None
    translation_step: float = TRANSLATION_STEP
    yaw_step: float = YAW_STEP

    def __post_init__(self):
        if not self.base or not self.out:
            raise PolicyConfigError("give both --base=<ACT checkpoint folder> and --out=<new folder>")


def make_checkpoint(cfg: MakeCheckpointConfig) -> Path:
    config = ActOlafConfig(
        base_policy_path=cfg.base, translation_step=cfg.translation_step, yaw_step=cfg.yaw_step, device="cpu"
    )
    return write_checkpoint(cfg.out, config, ActOlafPolicy, make_act_olaf_pre_post_processors)


@draccus.wrap()
def _cli(cfg: MakeCheckpointConfig):
    print(f"act_olaf checkpoint written to {make_checkpoint(cfg)}")


def main():
    run_cli(PROG, _cli)


if __name__ == "__main__":
    main()
