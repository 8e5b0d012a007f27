"""lerobot-orpa-rollout: lerobot-rollout of an act_orpa checkpoint with live operator feedback.

lerobot-rollout's flags (--policy.path, --robot.*, --strategy.type=base|episodic, --dataset.*, --fps,
--duration, ...) plus --feedback.* (the device, lerobot_orpa.devices).

    lerobot-orpa-rollout --policy.path=outputs/orpa/checkpoints/last/pretrained_model \\
        --robot.type=aloha_sim --robot.cameras='[]' --feedback.type=keyboard --fps=50 --duration=30

The session is lerobot_orpa.session.rollout.rollout; see docs/human_in_the_loop.md.
"""

from lerobot.configs import parser
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot.utils.utils import init_logging

from lerobot_orpa.errors import run_cli
from lerobot_orpa.session.inference import FeedbackInference
from lerobot_orpa.session.rollout import OrpaRolloutConfig, rollout


@parser.wrap()
def _cli(cfg: OrpaRolloutConfig) -> FeedbackInference:
    return rollout(cfg)


def main() -> None:
    register_third_party_plugins()  # as lerobot's own main: --robot.type etc. of installed plugins
    init_logging()  # here, not in the session, which keeps a calling script's logging as it is
    run_cli("lerobot-orpa-rollout", _cli)


if __name__ == "__main__":
    main()
