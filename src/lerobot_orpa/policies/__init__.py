"""The act_orpa, act_ik and act_olaf policies, each a frozen ACT (frozen_base.py) with the same processors
(frozen_processor.py). Importing this package registers nothing; `lerobot_policy_act_orpa` does."""
