"""Entry point lerobot imports by distribution name (see lerobot.utils.import_utils), and the one place the
plugin registers with lerobot: the act_orpa, act_ik and act_olaf policies and their feedback processor step, the
aloha_orpa env, the aloha_sim robot and its scripted teleoperator. Import it to use those types outside lerobot's CLIs.
Each module named here registers what it defines (lerobot's decorators), and nothing else imports one for that."""

from lerobot_orpa import envs, robots, teleoperators  # noqa: F401
from lerobot_orpa.policies.act_ik.configuration_act_ik import ActIkConfig  # noqa: F401
from lerobot_orpa.policies.act_olaf.configuration_act_olaf import ActOlafConfig  # noqa: F401
from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig  # noqa: F401
from lerobot_orpa.policies.frozen_processor import FeedbackBatchStep  # noqa: F401
