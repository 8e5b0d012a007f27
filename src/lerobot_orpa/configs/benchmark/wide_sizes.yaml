# The wide-size setting (docs/benchmark.md): state.yaml's table with faults from 0.5 to 7 cm (and 0.05 to
# 0.5 rad), well on both sides of the corrective data's 2-3 cm, in 6 bins per kind of word: where each method's
# correction stops fitting the error. Success per bin is in results.json (`by_size`).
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
magnitude_min: 0.005
magnitude_max: 0.07
rotation_magnitude_min: 0.05
rotation_magnitude_max: 0.5
magnitude_bins: 6
arm: any
batch_size: 10
tier: state
max_episodes_rendered: 2
output_dir: outputs/benchmark/wide_sizes
