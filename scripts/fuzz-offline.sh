#!/usr/bin/env bash
# An offline fuzzing campaign for one libFuzzer target of tests/fuzz/ (docs/reliability.md,
# "Fuzzing", records the figures).
#
#   scripts/fuzz-offline.sh TARGET RUNS [BUILD_DIR]
#
# TARGET is womd, commonroad, scenario, hypotheses or checkpoint; RUNS the number of inputs
# (1000000 for the documented campaigns). Builds TARGET_fuzzer in BUILD_DIR (default build/,
# configured if needed), then runs it once, as one niced process, for RUNS inputs or until the
# first failure, with a 1 s per-input timeout, a 2 GiB memory limit and leak detection. New
# inputs go to a scratch corpus; the seeds in tests/fuzz/corpus/TARGET/ are never modified.
# The log, the scratch corpus and any reproducer stay in BUILD_DIR/fuzz-offline/TARGET/.
# Prints one summary line; exits non-zero when the fuzzer found anything.
set -euo pipefail

if [ $# -lt 2 ]; then
  sed -n '2,12p' "$0" >&2
  exit 2
fi
target=$1
runs=$2
root=$(cd "$(dirname "$0")/.." && pwd)
build=${3:-$root/build}
seeds=$root/tests/fuzz/corpus/$target
if [ ! -d "$seeds" ]; then
  echo "fuzz-offline: no seed corpus $seeds" >&2
  exit 2
fi

if [ ! -f "$build/CMakeCache.txt" ]; then
  nice -n 10 cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
nice -n 10 cmake --build "$build" --target "${target}_fuzzer" -j1 >/dev/null
fuzzer=$build/tests/fuzz/${target}_fuzzer

work=$build/fuzz-offline/$target
rm -rf "$work"
mkdir -p "$work/corpus" "$work/artifacts"
log=$work/fuzz.log

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
start=$(date +%s)
set +e
nice -n 10 "$fuzzer" -runs="$runs" -timeout=1 -rss_limit_mb=2048 -max_len=262144 \
  -detect_leaks=1 -print_final_stats=1 -artifact_prefix="$work/artifacts/" \
  "$work/corpus" "$seeds" >"$log" 2>&1
rc=$?
set -e
wall=$(($(date +%s) - start))

executed=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
per_second=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
count() { find "$work/artifacts" -name "$1-*" | wc -l; }
crashes=$(($(count crash) + $(count oom) + $(count deadly)))
timeouts=$(count timeout)
leaks=$(count leak)
corpus_files=$(find "$work/corpus" -type f | wc -l)
corpus_bytes=$(find "$work/corpus" -type f -printf '%s\n' | awk '{s += $1} END {print s + 0}')
echo "fuzz-offline: $target: runs ${executed:-?} in ${wall} s (${per_second:-?} exec/s),"\
     "crashes $crashes, timeouts $timeouts, leaks $leaks, new corpus $corpus_files files"\
     "($corpus_bytes bytes), exit $rc, $(date -u +%Y-%m-%d), log $log"
[ "$rc" -eq 0 ] && [ "$crashes" -eq 0 ] && [ "$timeouts" -eq 0 ] && [ "$leaks" -eq 0 ]
