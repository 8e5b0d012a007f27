# ORPA on a frozen state-tier ACT. The paper's Table I sizes; a larger lr than the paper's 1e-5 so that
# a CPU run converges in minutes.
# lerobot-train --config_path=configs/policy/act_orpa_state.yaml --policy.base_policy_path=<ACT ckpt>
#   --dataset.repo_id=<id> --dataset.root=<corrective dataset> --output_dir=<dir>
policy:
  type: act_orpa
  device: cpu
  push_to_hub: false
  feedback_mode: discrete
  use_arm: true
  base_chunk_source: dataset
  residual_clamp: [0.3]
  optimizer_lr: 3.0e-4
batch_size: 32
steps: 600
save_freq: 600
log_freq: 100
num_workers: 2
wandb:
  enable: false
