#!/usr/bin/env bash
# Scripted gym-aloha demos -> a LeRobotDataset (state tier: joints + cube pose). docs/sim.md
source "$(dirname "$0")/_common.sh"
$BIN/lerobot-orpa-sim-record --task=AlohaTransferCube-v0 --repo_id=local/example_demos --root="$OUT/demos" \
    --num_episodes=5 --seed=0 --num_workers=2
