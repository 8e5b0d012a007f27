#!/usr/bin/env bash
# ORPA on the frozen base ACT: feedback encoder + policy updater trained on the corrective dataset.
# MODE=continuous trains the continuous-feedback variant. docs/policy.md
source "$(dirname "$0")/_common.sh"
MODE=${MODE:-discrete}
$BIN/lerobot-train --config_path=configs/policy/act_orpa_state.yaml \
    --policy.base_policy_path="$OUT/act/checkpoints/last/pretrained_model" --policy.feedback_mode="$MODE" \
    --dataset.repo_id=local/example_corrective --dataset.root="$OUT/corrective" \
    --output_dir="$OUT/orpa_$MODE" --steps=100 --save_freq=100
