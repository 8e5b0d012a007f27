#!/usr/bin/env bash
# Table II for the checkpoints above: ACT vs ACT+ORPA vs ACT+IK, under `none` and action_offset.
# docs/benchmark.md
source "$(dirname "$0")/_common.sh"
cat > "$OUT/benchmark.json" <<JSON
{"tasks": [{"task": "AlohaTransferCube-v0", "checkpoints": {
    "act": "$OUT/act/checkpoints/last/pretrained_model",
    "orpa_discrete": "$OUT/orpa_discrete/checkpoints/last/pretrained_model",
    "ik_discrete": "$OUT/act_ik_discrete"}}],
 "conditions": ["action_offset"], "n_episodes": 2, "output_dir": "$OUT/benchmark"}
JSON
$BIN/lerobot-orpa-benchmark --config_path="$OUT/benchmark.json"
