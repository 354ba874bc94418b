#!/usr/bin/env bash
# Peak resident set size (GNU time, Debian package `time`) of one planning cycle per predictor
# and of `evaluate` on 2,000 samples: docs/reliability.md, Memory.
#
#   scripts/memory-figures.sh [OCCPLAN_BINARY] [OUT_DIR]     (defaults: build/occplan, memory-figures)
#
# Prints one line per run: what ran, peak RSS [kB], wall time, exit status. Run from the
# repository root (it reads models/).
set -euo pipefail
bin=${1:-build/occplan}
out=${2:-memory-figures}
[[ -x $bin ]] || { echo "memory-figures.sh: $bin is not an executable (build it first)" >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "memory-figures.sh: /usr/bin/time is missing (apt-get install time)" >&2; exit 2; }
mkdir -p "$out"
measure() {  # NAME COMMAND...
  local name=$1; shift
  local status=0
  /usr/bin/time -v "$@" > "$out/$name.log" 2> "$out/$name.time" || status=$?
  printf '%-24s peak RSS %8s kB  wall %8s  exit %s\n' "$name" \
    "$(awk '/Maximum resident/ {print $6}' "$out/$name.time")" \
    "$(awk '/Elapsed/ {print $8}' "$out/$name.time")" "$status"
}
measure version "$bin" --version
for predictor in none oracle matchinformer sceneinformer; do
  model=()
  [[ $predictor == *informer ]] && model=(--model "models/$predictor-small.pt")
  for run in 1 2; do
    measure "plan-$predictor-$run" "$bin" plan generated:random:1 --predictor "$predictor" \
      "${model[@]}" --deadline-ms 10000 --out "$out/plan-$predictor-$run.json"
  done
done
measure evaluate-2000 "$bin" evaluate --model models/matchinformer-small.pt --levels 0.5 \
  --samples 2000 --threads 1 --out "$out/evaluate-2000"
