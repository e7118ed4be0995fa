#!/usr/bin/env bash
# Set-up command 2: install what the tests need, then lint, type-check and run the tests.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
TETHER_EXTRAS="${TETHER_EXTRAS:-dev,real,cluster,view,vision}" bash scripts/install.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
.venv/bin/ruff check .
.venv/bin/mypy
# The slowest tests are named at the end: what to look at when the suite grows long.
.venv/bin/python -m pytest -q --durations=30 "$@"
