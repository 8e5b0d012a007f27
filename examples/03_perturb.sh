#!/usr/bin/env bash
# Demos -> corrective dataset: each demo re-simulated with a gripper aimed off, labelled with the word for it.
# docs/perturb.md
source "$(dirname "$0")/_common.sh"
$BIN/lerobot-orpa-perturb --source.repo_id=local/example_demos --source.root="$OUT/demos" \
    --repo_id=local/example_corrective --root="$OUT/corrective" --mode=resim \
    --magnitude_min=0.01 --magnitude_max=0.05 --arm=both --good_fraction=0.1 --episodes_per_demo=2 \
    --images=false --num_workers=2
