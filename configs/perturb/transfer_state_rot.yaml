# Corrective data for ACT+ORPA (T+R, discrete), cube transfer, state tier: configs/perturb/transfer_state.yaml
# with the four rotation words added. A rotation word turns the gripper about a world axis (too_cw / too_ccw:
# yaw; tilted_up / tilted_down: pitch) by 0.15-0.3 rad, the benchmark's rotation range; translations keep
# 2-3 cm.
# lerobot-orpa-perturb --config_path=configs/perturb/transfer_state_rot.yaml --source.repo_id=<id>
#   --source.root=<demos> --repo_id=<id> --root=<out>
directions: [too_left, too_right, too_far, too_close, too_high, too_low, too_cw, too_ccw, tilted_up, tilted_down]
magnitude_min: 0.02
magnitude_max: 0.03
rotation_magnitude_min: 0.15
rotation_magnitude_max: 0.3
arm: both
start_phase: start
good_fraction: 0.1
episodes_per_demo: 2
seed: 0
num_workers: 2
mode: resim
action_only_fraction: 0.5
execution_fraction: 1.0
chunk_size: 50
