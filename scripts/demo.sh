#!/usr/bin/env bash
# Set-up command 1: install everything (system packages included) and run the main job.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
TETHER_EXTRAS="${TETHER_EXTRAS:-vision}" bash scripts/install.sh  # the detector needs torch
export MUJOCO_GL="${MUJOCO_GL:-egl}"
exec .venv/bin/tether demo "$@"
