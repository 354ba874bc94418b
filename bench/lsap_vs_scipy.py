#!/usr/bin/python3
"""occplan's linear sum assignment against SciPy's, side by side, on the same matrices.

  bench/lsap_vs_scipy.py [--bench build/bench/matching_bench] [--repetitions 5] [--cpu 1]

Runs bench/matching_bench.cc's BM_SolveAssignment at 500x10, 500x30 and 500x100 (500
predictions x k targets; uniform [0, 1) costs from SplitMix64 seed 1) and times
scipy.optimize.linear_sum_assignment on the very same matrices (rebuilt bit for bit by
scripts/lsap_reference.py), in this one run. Both are CPU time per solve, median of the
repetitions. Prints one row per size with the ratio SciPy / occplan (> 1: occplan is faster) and
checks that both found the same optimal cost. Pins itself and the benchmark to one core with
--cpu (default 1; -1 leaves scheduling alone). Needs Debian's python3-scipy.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
from lsap_reference import splitmix_uniform  # noqa: E402  (the matrices of the benchmark)
from scipy.optimize import linear_sum_assignment  # noqa: E402

SIZES = [(500, 10), (500, 30), (500, 100)]


def time_scipy(cost, repetitions):
    start = time.process_time()
    linear_sum_assignment(cost)
    once = max(time.process_time() - start, 1e-7)
    calls = max(1, int(0.2 / once))
    samples = []
    for _ in range(repetitions):
        start = time.process_time()
        for _ in range(calls):
            linear_sum_assignment(cost)
        samples.append((time.process_time() - start) / calls)
    rows, cols = linear_sum_assignment(cost)
    return statistics.median(samples), float(cost[rows, cols].sum())


def time_occplan(bench, repetitions):
    pattern = "|".join(f"BM_SolveAssignment/{r}/{c}$" for r, c in SIZES)
    out = subprocess.run(
        [bench, f"--benchmark_filter={pattern}", f"--benchmark_repetitions={repetitions}",
         "--benchmark_format=json"], check=True, capture_output=True, text=True).stdout
    results = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("run_type") == "iteration":
            _, rows, cols = b["run_name"].split("/")
            key = (int(rows), int(cols))
            scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
            results.setdefault(key, {"times": [], "cost": b["cost"]})["times"].append(
                b["cpu_time"] * scale)
    return {k: (statistics.median(v["times"]), v["cost"]) for k, v in results.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bench", default="build/bench/matching_bench")
    parser.add_argument("--repetitions", type=int, default=5)
    parser.add_argument("--cpu", type=int, default=1)
    args = parser.parse_args()
    if not os.path.exists(args.bench):
        sys.exit(f"lsap_vs_scipy: {args.bench} not found (build with -DOCCPLAN_BUILD_BENCHMARKS=ON)")
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})  # inherited by the benchmark process
    ours = time_occplan(args.bench, args.repetitions)
    print(f"{'size':>8} {'occplan':>12} {'SciPy':>12} {'SciPy/occplan':>14}  same optimum")
    worst = float("inf")
    for rows, cols in SIZES:
        scipy_s, scipy_cost = time_scipy(splitmix_uniform(rows, cols, 1), args.repetitions)
        our_s, our_cost = ours[(rows, cols)]
        ratio = scipy_s / our_s
        worst = min(worst, ratio)
        same = abs(scipy_cost - our_cost) <= 1e-9 * max(1.0, abs(scipy_cost))
        print(f"{rows}x{cols:<4} {our_s * 1e6:>9.1f} us {scipy_s * 1e6:>9.1f} us {ratio:>13.2f}x  "
              f"{'yes' if same else 'NO'} ({our_cost:.6f})")
        if not same:
            sys.exit("lsap_vs_scipy: the optimal costs differ")
    print(f"occplan is {'at least as fast as' if worst >= 1 else 'slower than'} SciPy at every "
          f"size (smallest ratio {worst:.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
