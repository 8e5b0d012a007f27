#!/usr/bin/env bash
# The base ACT on the demos (a short run; configs/policy/act_state.yaml trains 1000 steps).
source "$(dirname "$0")/_common.sh"
$BIN/lerobot-train --config_path=configs/policy/act_state.yaml --dataset.repo_id=local/example_demos \
    --dataset.root="$OUT/demos" --output_dir="$OUT/act" --steps=100 --save_freq=100
