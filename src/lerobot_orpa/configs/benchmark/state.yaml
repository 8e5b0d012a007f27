# Table II, state tier: every method x task x condition, 200 episodes per cell (docs/benchmark.md).
# A method whose checkpoint is missing from `checkpoints` is skipped and reported as such.
tasks:
  - task: AlohaTransferCube-v0
    checkpoints:
      act: outputs/train/act_cube_state/checkpoints/last/pretrained_model
      orpa_discrete: outputs/train/orpa_cube_discrete/checkpoints/last/pretrained_model
      orpa_continuous: outputs/train/orpa_cube_continuous/checkpoints/last/pretrained_model
      orpa_rot_discrete: outputs/train/orpa_cube_rot_discrete/checkpoints/last/pretrained_model
      ik_discrete: outputs/act_ik/cube_discrete
      ik_continuous: outputs/act_ik/cube_continuous
  - task: AlohaInsertion-v0
    checkpoints:
      act: outputs/train/act_insertion_state/checkpoints/last/pretrained_model
      orpa_discrete: outputs/train/orpa_insertion_discrete/checkpoints/last/pretrained_model
      orpa_continuous: outputs/train/orpa_insertion_continuous/checkpoints/last/pretrained_model
      orpa_rot_discrete: outputs/train/orpa_insertion_rot_discrete/checkpoints/last/pretrained_model
      ik_discrete: outputs/act_ik/insertion_discrete
      ik_continuous: outputs/act_ik/insertion_continuous
conditions: [action_offset, perception_offset, object_shift]
n_episodes: 200
seed: 100000
directions: [too_left, too_right, too_far, too_close]
rotation_directions: [too_cw, too_ccw, tilted_up, tilted_down]
magnitude_min: 0.02
magnitude_max: 0.03
rotation_magnitude_min: 0.15
rotation_magnitude_max: 0.3
magnitude_bins: 4
arm: any
batch_size: 10
tier: state
max_episodes_rendered: 2
output_dir: outputs/benchmark/state
