#!/usr/bin/env bash
# Teleop recording with a feedback channel, on the simulated ALOHA with a scripted teleoperator and scripted
# operator words (use --feedback.type=keyboard to type them yourself). docs/human_in_the_loop.md
source "$(dirname "$0")/_common.sh"
printf '%s\n' '{"step": 100, "token": "too_left", "magnitude": 0.02, "arm": "right"}' \
    '{"step": 250, "token": "none"}' > "$OUT/events.jsonl"
$BIN/lerobot-orpa-record --robot.type=aloha_sim --robot.cameras=[] --teleop.type=aloha_sim_scripted \
    --feedback.type=scripted --feedback.path="$OUT/events.jsonl" --dataset.repo_id=local/example_feedback \
    --dataset.root="$OUT/feedback" --dataset.fps=50 --dataset.num_episodes=2 --dataset.episode_time_s=8 \
    --dataset.single_task=transfer --dataset.push_to_hub=false --display_data=false --play_sounds=false
