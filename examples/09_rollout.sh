#!/usr/bin/env bash
# Deployment with live feedback to act_orpa: keys from this terminal (a: too_left, d: too_right, w/s: far/close,
# h/l: high/low, space: clear) on the simulated ALOHA. SCRIPTED=1 replays $OUT/events.jsonl (from 08) instead.
# docs/human_in_the_loop.md
source "$(dirname "$0")/_common.sh"
FEEDBACK=(--feedback.type=keyboard)
[[ -n "${SCRIPTED:-}" ]] && FEEDBACK=(--feedback.type=scripted --feedback.path="$OUT/events.jsonl")
$BIN/lerobot-orpa-rollout --policy.path="$OUT/orpa_discrete/checkpoints/last/pretrained_model" \
    --robot.type=aloha_sim --robot.cameras=[] "${FEEDBACK[@]}" --fps=50 --duration=16 \
    --return_to_initial_position=false
