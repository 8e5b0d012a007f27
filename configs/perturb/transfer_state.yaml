# Corrective data for cube transfer, state tier: every scripted demo re-simulated with one gripper shifted
# by a Cartesian offset from the first step (the execution error of `action_offset`, through the same IK),
# labelled with the word for that offset; 10% `good` episodes. Half of the perturbed episodes are
# action-only: the demo's own observations (the arm once corrected) with the same target. The perturbed
# chunk is 50 steps, the base ACT's chunk.
# lerobot-orpa-perturb --config_path=configs/perturb/transfer_state.yaml --source.repo_id=<id> --source.root=<demos>
#   --repo_id=<id> --root=<out>
directions: [too_left, too_right, too_far, too_close, too_high, too_low]
magnitude_min: 0.01
magnitude_max: 0.05
arm: both
start_phase: start
good_fraction: 0.1
episodes_per_demo: 2
seed: 0
num_workers: 2
mode: resim
action_only_fraction: 0.5
chunk_size: 50
