from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig  # noqa: F401
from lerobot_orpa.policies.act_ik.configuration_act_ik import ActIkConfig  # noqa: F401
