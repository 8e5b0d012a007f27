"""Entry point lerobot imports by distribution name (see lerobot.utils.import_utils); it registers
everything lerobot_orpa adds: the act_orpa and act_ik policies, the aloha_orpa env, the aloha_sim robot."""

import lerobot_orpa  # noqa: F401
