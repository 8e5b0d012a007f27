"""Entry point lerobot imports by distribution name (see lerobot.utils.import_utils), and the one place the
plugin registers with lerobot: the act_orpa and act_ik policies (and act_orpa's processor step), the aloha_orpa
env, the aloha_sim robot and its scripted teleoperator. Import it to use those types outside lerobot's CLIs."""

from lerobot_orpa import envs, policies, robots, teleoperators  # noqa: F401
