# Corrective data for cube transfer, state tier, for the `action_offset` fault: every scripted demo
# re-simulated with one gripper shifted by a Cartesian offset from the first step (through the same IK as
# the fault), labelled with the word for that offset; 10% `good` episodes. The error lives in the execution
# (execution_fraction 1): the chunk is the demo's, as a good base commands it, and the target is the command
# that undoes the shift. Half of the perturbed episodes are action-only: the demo's own observations (the arm
# once corrected) with the same target. Sizes are the benchmark's fault range (2-3 cm): a word carries no
# size, so the residual learns the typical one.
# lerobot-orpa-perturb --config_path=configs/perturb/transfer_state.yaml --source.repo_id=<id> --source.root=<demos>
#   --repo_id=<id> --root=<out>
directions: [too_left, too_right, too_far, too_close, too_high, too_low]
magnitude_min: 0.02
magnitude_max: 0.03
arm: both
start_phase: start
good_fraction: 0.1
episodes_per_demo: 2
seed: 0
num_workers: 2
mode: resim
action_only_fraction: 0.5
execution_fraction: 1.0
