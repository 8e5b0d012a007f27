"""Write an act_ik checkpoint for `lerobot-eval --policy.path`: nothing is trained, the base is copied in.

    python -m lerobot_orpa.policies.act_ik.make_checkpoint --base=<ACT checkpoint folder> --out=<dir> \
        [--offset_size=0.02] [--rotation_size=0.1] [--feedback_mode=discrete|continuous] \
        [--joint_offset=fixed|tracking]

The folder is written beside --out and moved into place at the end, so a failed run leaves no
half-checkpoint at --out.
"""

from dataclasses import dataclass
from pathlib import Path

import draccus

from lerobot_orpa.errors import run_cli
from lerobot_orpa.policies.act_ik.configuration_act_ik import ActIkConfig
from lerobot_orpa.policies.act_ik.modeling_act_ik import ActIkPolicy
from lerobot_orpa.policies.act_ik.processor_act_ik import make_act_ik_pre_post_processors
from lerobot_orpa.policies.ee_correction import write_checkpoint
from lerobot_orpa.policies.frozen_base import PolicyConfigError

PROG = "python -m lerobot_orpa.policies.act_ik.make_checkpoint"


@dataclass
class MakeCheckpointConfig:
    base: str | None = None
    out: str | None = None
    offset_size: float = 0.02
    rotation_size: float = 0.1
    feedback_mode: str = "discrete"
    joint_offset: str = "fixed"

    def __post_init__(self):
        if not self.base or not self.out:
            raise PolicyConfigError("give both --base=<ACT checkpoint folder> and --out=<new folder>")


def make_checkpoint(cfg: MakeCheckpointConfig) -> Path:
    config = ActIkConfig(
        base_policy_path=cfg.base,
        offset_size=cfg.offset_size,
        rotation_size=cfg.rotation_size,
        feedback_mode=cfg.feedback_mode,
        joint_offset=cfg.joint_offset,
        device="cpu",
    )
    return write_checkpoint(cfg.out, config, ActIkPolicy, make_act_ik_pre_post_processors)


@draccus.wrap()
def _cli(cfg: MakeCheckpointConfig):
    print(f"act_ik checkpoint written to {make_checkpoint(cfg)}")


def main():
    run_cli(PROG, _cli)


if __name__ == "__main__":
    main()
