#!/usr/bin/env bash
# The main job on the built-in default: installs the dependencies, builds occplan, generates the
# default scene, drives it closed loop with MatchInformer and with SceneInformer (the shipped
# checkpoints in models/), prints their planner load side by side and writes the pictures to out/.
# Usage: scripts/run-default.sh [occplan run flags...]   (e.g. --layout t-junction --scene-seed 7)
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS="$(nproc 2>/dev/null || echo 2)"

bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build -j "$JOBS" --target occplan_cli
./build/occplan run --out out "$@"
