#!/usr/bin/env bash
# All of the above in one command (docs/pipeline.md). QUICK=false runs the full CPU demo (make demo).
source "$(dirname "$0")/_common.sh"
$BIN/lerobot-orpa-pipeline --quick="${QUICK:-true}" --output_dir="$OUT/pipeline" "$@"
