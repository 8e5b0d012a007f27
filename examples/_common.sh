# Sourced by the examples: one folder for their outputs, headless rendering, nothing from the Hub.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
OUT=${OUT:-outputs/examples}
export MUJOCO_GL=${MUJOCO_GL:-egl} HF_HUB_OFFLINE=${HF_HUB_OFFLINE:-1}
BIN=${BIN:-.venv/bin}
mkdir -p "$OUT"
