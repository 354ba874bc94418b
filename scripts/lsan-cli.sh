#!/usr/bin/env bash
# Runs every occplan command on a small happy-path input with the sanitizer build (the `asan`
# preset: AddressSanitizer + UndefinedBehaviorSanitizer, LeakSanitizer on at exit) and reports,
# per command, whether it exited 0 with no leak and no sanitizer report (docs/reliability.md,
# Memory). Exits non-zero when any command did not.
#
# Usage: scripts/lsan-cli.sh [OCCPLAN_BINARY]   (default: build-asan/occplan)
#   cmake --preset asan && cmake --build --preset asan --target occplan_cli  (first)
# Each command's stderr is kept in $LSAN_CLI_WORK (default: a fresh temporary directory).
#
# LSAN_CLI_PRELOAD=1 scripts/lsan-cli.sh build/occplan checks an uninstrumented (Release) binary
# instead, with the stand-alone LeakSanitizer runtime preloaded (gcc's liblsan.so.0): leaks only,
# no AddressSanitizer or UBSan checks, and stacks only as deep as the code's frame pointers go.
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT="$PWD"
BIN="${1:-build-asan/occplan}"
if [ ! -x "$BIN" ]; then
  echo "lsan-cli: $BIN: not an executable (build the asan preset first)" >&2
  exit 2
fi
BIN="$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")"
PRELOAD=""
if [ -n "${LSAN_CLI_PRELOAD:-}" ]; then
  PRELOAD="$(gcc -print-file-name=liblsan.so.0 2>/dev/null)"
  [ -f "$PRELOAD" ] || PRELOAD="/usr/lib/x86_64-linux-gnu/liblsan.so.0"
  if [ ! -f "$PRELOAD" ]; then
    echo "lsan-cli: liblsan.so.0 not found (Debian package liblsan0)" >&2
    exit 2
  fi
elif ! ldd "$BIN" | grep -q libasan; then
  echo "lsan-cli: $BIN: not built with AddressSanitizer (use the asan preset, or LSAN_CLI_PRELOAD=1)" >&2
  exit 2
fi
W="${LSAN_CLI_WORK:-$(mktemp -d /tmp/occplan-lsan-cli.XXXXXX)}"
mkdir -p "$W"

# The asan preset's runtime options (CMakePresets.json) with leak detection at exit.
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:strict_string_checks=1"
export LSAN_OPTIONS="suppressions=$ROOT/tests/sanitizers/lsan.supp:print_suppressions=0:detect_leaks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$ROOT/tests/sanitizers/ubsan.supp"

MODEL="$ROOT/models/matchinformer-small.pt"
failures=0
printf '%-26s %-8s %7s  %s\n' "command" "result" "seconds" "detail"

# check NAME ARGS...: runs occplan ARGS in $W, records NAME's stderr in $W/NAME.err.
check() {
  local name="$1"; shift
  local err="$W/$name.err" start end rc result detail
  start=$(date +%s%N)
  if [ -n "$PRELOAD" ]; then
    (cd "$W" && LD_PRELOAD="$PRELOAD" "$BIN" "$@" >"$W/$name.out" 2>"$err")
  else
    (cd "$W" && "$BIN" "$@" >"$W/$name.out" 2>"$err")
  fi
  rc=$?
  end=$(date +%s%N)
  result=clean; detail=""
  if grep -q "ERROR: LeakSanitizer" "$err"; then
    result=LEAK
    detail="$(grep -m1 -E '^SUMMARY: (Address|Leak)Sanitizer: [0-9]+ byte' "$err" | sed -E 's/^SUMMARY: [A-Za-z]+: //')"
  elif grep -q -E "ERROR: AddressSanitizer|runtime error:" "$err"; then
    result=REPORT
    detail="$(grep -m1 -E 'ERROR: AddressSanitizer|runtime error:' "$err")"
  elif [ "$rc" -ne 0 ]; then
    result="exit $rc"
    detail="$(tail -n1 "$err")"
  fi
  [ "$result" = clean ] || failures=$((failures + 1))
  printf '%-26s %-8s %7s  %s\n' "$name" "$result" "$(( (end - start) / 1000000000 ))" "$detail"
}

check help                 --help
check version              --version
check scene-generate       scene generate --layout t-junction --seed 3 --out scene.yaml
check scene-info           scene info scene.yaml --json
check scene-render         scene render scene.yaml --out scene.png
check scene-convert        scene convert scene.yaml --out scene.tfrecord
check scene-convert-back   scene convert scene.tfrecord --out back.yaml
check model-info           model info "$ROOT/configs/matchinformer-small.yaml" "$MODEL"
check predict              predict scene.yaml --model "$MODEL" --out predict.json --picture predict.png
check plan                 plan scene.yaml --predictor matchinformer --model "$MODEL" --out plan.json --picture plan.png
# Real-data readers, where the shared sample data sits beside the checkout (../shared).
SHARED="$ROOT/../shared/data"
if [ -d "$SHARED" ]; then
  check info-womd          scene info "$SHARED/womd/motion_data_one_scenario.tfrecord"
  check plan-commonroad    plan "$SHARED/commonroad/USA_Peach-4_8_T-1.xml" --predictor oracle --out plan-cr.json
else
  echo "lsan-cli: ../shared/data is absent: the WOMD and CommonRoad inputs are not run"
fi
check simulate             simulate scene.yaml --predictor matchinformer --model "$MODEL" --duration 1 --out sim.json --picture sim.png
check compare              compare --generated 2 --predictors none,matchinformer --duration 1 --models "$ROOT/models" --out compare
check compare-shard-0      compare --generated 2 --predictors none,oracle --duration 1 --shard 0/2 --out cshard0
check compare-shard-1      compare --generated 2 --predictors none,oracle --duration 1 --shard 1/2 --out cshard1
check merge-compare        merge cshard0 cshard1 --out cmerged
check evaluate             evaluate --model "$MODEL" --levels 0.5 --samples 8 --out evaluate
check evaluate-shard-0     evaluate --model "$MODEL" --levels 0.5 --samples 8 --shard 0/2 --out eshard0
check evaluate-shard-1     evaluate --model "$MODEL" --levels 0.5 --samples 8 --shard 1/2 --out eshard1
check merge-evaluate       merge eshard0 eshard1 --out emerged
check train                train --config "$ROOT/configs/matchinformer-small.yaml" --steps 2 --validation-samples 2 --out train
check train-resume         train --config "$ROOT/configs/matchinformer-small.yaml" --steps 3 --validation-samples 2 --out train --resume
check run                  run --layout t-junction --scene-seed 3 --predictors matchinformer --models "$ROOT/models" --duration 1 --out run

echo "lsan-cli: $failures command(s) not clean; stderr of each in $W"
[ "$failures" -eq 0 ]
