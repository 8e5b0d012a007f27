"""lerobot-orpa-record: lerobot-record with an operator-feedback channel.

Same flags as lerobot-record (--robot.*, --teleop.*, --dataset.*, --display_data, ...) plus --feedback.*
(the device, lerobot_orpa.devices). Every frame also gets observation.feedback.token / .vector / .arm.
Keys: lerobot's n/right, r/left, q/esc keep their meaning; the feedback keys are in devices/keymap.py.

    lerobot-orpa-record --robot.type=aloha_sim --teleop.type=aloha_sim_scripted \\
        --feedback.type=keyboard --dataset.repo_id=local/orpa_feedback --dataset.root=data/orpa_feedback \\
        --dataset.fps=50 --dataset.num_episodes=2 --dataset.episode_time_s=8 --dataset.single_task=transfer \\
        --dataset.push_to_hub=false --display_data=false

The session is lerobot_orpa.session.record.record; see docs/human_in_the_loop.md.
"""

from pathlib import Path

from lerobot.configs import parser
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot.utils.utils import init_logging

from lerobot_orpa.errors import run_cli
from lerobot_orpa.session.record import OrpaRecordConfig, record


@parser.wrap()
def _cli(cfg: OrpaRecordConfig) -> Path:
    return record(cfg)


def main() -> None:
    register_third_party_plugins()  # as lerobot's own main: --robot.type etc. of installed plugins
    init_logging()  # here, not in the session, which keeps a calling script's logging as it is
    run_cli("lerobot-orpa-record", _cli)


if __name__ == "__main__":
    main()
