"""ORPA for LeRobot. Importing a module of this package registers nothing beyond what it defines itself:
everything the plugin adds to lerobot's registries is registered by `lerobot_policy_act_orpa`, the module
lerobot's CLIs import, so a worker that only computes (a perturbed episode, a demo) loads no torch or lerobot."""
