#!/usr/bin/env bash
# Installs the dependencies, builds occplan (warnings as errors) and runs every test, the
# LibTorch-free modules' unit tests a second time under AddressSanitizer + UndefinedBehavior-
# Sanitizer (OCCPLAN_SANITIZED_UNIT_TESTS, CTest label asan; docs/reliability.md, Sanitizers).
# The whole suite under the sanitizers is the asan preset: cmake --preset asan (not run here).
# Usage: scripts/build-and-test.sh [BUILD_DIR]   (default: build)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${1:-build}"
JOBS="$(nproc 2>/dev/null || echo 2)"

bash scripts/install-deps.sh
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DOCCPLAN_WARNINGS_AS_ERRORS=ON \
      -DOCCPLAN_SANITIZED_UNIT_TESTS=ON
cmake --build "$BUILD_DIR" -j "$JOBS"
cd "$BUILD_DIR"
ctest --output-on-failure -j "$JOBS" --timeout 900
