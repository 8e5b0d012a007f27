#!/usr/bin/env bash
# lerobot-eval on the aloha_orpa env: an action_offset fault on the right arm, a simulated operator speaking
# discrete words. POLICY=... evaluates another checkpoint (ACT gets no feedback). docs/env.md
source "$(dirname "$0")/_common.sh"
POLICY=${POLICY:-$OUT/orpa_discrete/checkpoints/last/pretrained_model}
$BIN/lerobot-eval --config_path=configs/env/transfer_action_offset.json --policy.path="$POLICY" \
    --eval.n_episodes=4 --output_dir="$OUT/eval"
