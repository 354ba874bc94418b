#!/usr/bin/env bash
# The main job on the built-in default: installs the dependencies, builds occplan, generates a
# scene, ray-casts it from the ego and writes its picture and summary to out/.
# Usage: scripts/run-default.sh [occplan run flags...]   (e.g. --layout t-junction --scene-seed 7)
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS="$(nproc 2>/dev/null || echo 2)"

bash scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build -j "$JOBS" --target occplan_cli
./build/occplan run --out out "$@"
