# ORPA on a frozen state-tier ACT. The paper's Table I sizes; a larger lr than the paper's 1e-5 so that
# a CPU run converges in minutes. 1800 steps: at 600 the continuous residual had learned half of what the
# vector tells it (tools/residual_fit.py: 1.9% of the perturbation's error left at 600, 0.9% at 1800), and
# cube transfer under action_offset went from 92% / 90% (discrete / continuous) to 96% / 94% (docs/design.md, "ORPA trains 1800 steps").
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
steps: 1800
save_freq: 1800
log_freq: 100
num_workers: 1
wandb:
  enable: false
