from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig  # noqa: F401
from lerobot_orpa.policies.act_ik.configuration_act_ik import ActIkConfig  # noqa: F401
# Registers act_orpa's processor step, which lerobot needs by name when it loads a checkpoint's processors.
from lerobot_orpa.policies.act_orpa import processor_act_orpa  # noqa: F401, E402
