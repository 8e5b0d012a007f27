#!/usr/bin/env bash
# The rule-based baseline: the base ACT + a fixed end-effector offset per word, through IK. Nothing is trained.
# docs/env.md
source "$(dirname "$0")/_common.sh"
$BIN/python -m lerobot_orpa.policies.act_ik.make_checkpoint \
    --base="$OUT/act/checkpoints/last/pretrained_model" --out="$OUT/act_ik_discrete" \
    --offset_size=0.02 --feedback_mode=discrete
