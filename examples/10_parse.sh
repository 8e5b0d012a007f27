#!/usr/bin/env bash
# Spoken corrections -> the feedback a policy reads: one JSON line per utterance (word, arm, vector).
# docs/language.md
source "$(dirname "$0")/_common.sh"
$BIN/lerobot-orpa-parse "a bit more to the left" "right gripper 2 cm higher" "perfect"
printf 'rotate it clockwise\nflibbertigibbet\n' | $BIN/lerobot-orpa-parse
