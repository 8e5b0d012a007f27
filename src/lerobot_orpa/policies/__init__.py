from lerobot_orpa.policies.act_orpa.configuration_act_orpa import ActOrpaConfig  # noqa: F401
