"""The act_orpa and act_ik policies, both a frozen ACT (frozen_base.py) with the same processors
(frozen_processor.py). Importing this package registers nothing; `lerobot_policy_act_orpa` does."""
