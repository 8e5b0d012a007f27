# Base ACT, vision tier (the paper's image ACT): top camera + joint state. GPU work; ~1-6 s per step on CPU.
# Offline, the ResNet starts untrained (pretrained_backbone_weights: null); on a machine with Hub access set
# it to ResNet18_Weights.IMAGENET1K_V1.
policy:
  type: act
  push_to_hub: false
  chunk_size: 100
  n_action_steps: 100
  optimizer_lr: 1.0e-5
  optimizer_lr_backbone: 1.0e-5
  pretrained_backbone_weights: null
  normalization_mapping:
    VISUAL: MEAN_STD
    STATE: MEAN_STD
    ENV: MIN_MAX
    ACTION: MEAN_STD
batch_size: 8
steps: 100000
save_freq: 20000
log_freq: 200
num_workers: 4
wandb:
  enable: false
