# Base ACT, state tier: joint state + object pose, no images. 1000 steps on 100 demos: 398 s on a 2-core CPU,
# 96% under `none` (docs/design.md, "The base ACT of cube transfer").
# OMP_NUM_THREADS=1 lerobot-train --config_path=configs/policy/act_state.yaml --dataset.repo_id=<id> \
#   --dataset.root=<dir> --output_dir=<dir>
# No VAE: on scripted demos its latent collapses to zero anyway, and it is 4 of ACT's layers run on 50
# action tokens. lerobot-train logged updt_s 1.18 s per batch of 32 with it (2 threads, 2 workers) and
# 0.25-0.29 s without it (OMP_NUM_THREADS=1, 1 worker); docs/design.md has the runs.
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
  use_vae: false
  normalization_mapping:
    VISUAL: MEAN_STD
    STATE: MEAN_STD
    ENV: MIN_MAX
    ACTION: MEAN_STD
batch_size: 32
steps: 1000
save_freq: 1000
log_freq: 100
num_workers: 1
wandb:
  enable: false
