# ORPA on a frozen vision-tier ACT: the paper's setting (Table I: lr 1e-5, batch 8). The updater reads the
# base's own ResNet features, so no second backbone is trained or run.
policy:
  type: act_orpa
  push_to_hub: false
  feedback_mode: discrete
  use_arm: true
  base_chunk_source: policy
  residual_clamp: [0.3]
  optimizer_lr: 1.0e-5
batch_size: 8
steps: 50000
save_freq: 10000
log_freq: 200
num_workers: 4
wandb:
  enable: false
