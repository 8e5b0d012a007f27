# Base ACT, state tier: joint state + object pose, no images. Trains on a 2-core CPU in minutes.
# lerobot-train --config_path=configs/policy/act_state.yaml --dataset.repo_id=<id> --dataset.root=<dir> --output_dir=<dir>
policy:
  type: act
  device: cpu
  push_to_hub: false
  dim_model: 256
  dim_feedforward: 1024
  n_encoder_layers: 2
  chunk_size: 50
  n_action_steps: 50
  optimizer_lr: 1.0e-4
  optimizer_lr_backbone: 1.0e-4
  pretrained_backbone_weights: null
  normalization_mapping:
    VISUAL: MEAN_STD
    STATE: MEAN_STD
    ENV: MIN_MAX
    ACTION: MEAN_STD
batch_size: 32
steps: 3300
save_freq: 3300
log_freq: 100
num_workers: 2
wandb:
  enable: false
