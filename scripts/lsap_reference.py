#!/usr/bin/python3
"""SciPy reference for occplan's linear sum assignment solver (module `matching`).

Two modes:

  scripts/lsap_reference.py generate [--seed 2024] [--out tests/data/lsap_reference.txt]
      Random cost matrices (fixed seed) solved with scipy.optimize.linear_sum_assignment;
      writes each matrix and SciPy's optimal total cost ("infeasible" where SciPy raises).
      tests/matching_test.cc reads the committed file and checks occplan's costs.

  scripts/lsap_reference.py time [--repetitions 5]
      Times SciPy on the matrices of bench/matching_bench.cc (the same uniform [0, 1) costs,
      rebuilt bit for bit from the same SplitMix64 seed; cols = 500
      anchors with rows = 1..20 agents, 500 x 20, and square 100, 300, 500) and prints the median of
      the repetitions per size (process CPU time, like Google Benchmark's CPU column), in
      microseconds.

Runs with Debian's python3-scipy (/usr/bin/python3).

File format (text): '#' lines are comments. Each problem is a line
  matrix ROWS COLS COST
followed by ROWS lines of COLS entries, each a Python float repr or 'inf' (forbidden pair).
COST is SciPy's optimal total (repr) or the word 'infeasible'.
"""

import argparse
import statistics
import sys
import time

import numpy as np
from scipy.optimize import linear_sum_assignment

# (rows, cols) of the benchmark, in the order of bench/matching_bench.cc.
BENCH_SIZES = ([(k, 500) for k in (1, 2, 5, 10, 20)] + [(500, 20)] +
               [(n, n) for n in (100, 300, 500)])


def random_problem(rng, rows, cols):
    """One matrix: integer costs with ties, or reals rounded to 6 decimals (exact in text),
    with forbidden entries at a random density."""
    kind = rng.integers(3)
    if kind == 0:
        cost = rng.integers(0, 4, size=(rows, cols)).astype(float)
    elif kind == 1:
        cost = rng.integers(-20, 21, size=(rows, cols)).astype(float)
    else:
        cost = np.round(rng.uniform(-50.0, 50.0, size=(rows, cols)), 6)
    density = rng.choice([0.0, 0.0, 0.2, 0.5, 0.85])
    cost[rng.uniform(size=(rows, cols)) < density] = np.inf
    return cost


def scipy_cost(cost):
    try:
        row_ind, col_ind = linear_sum_assignment(cost)
    except ValueError as error:
        if "infeasible" in str(error):
            return None
        raise
    return float(cost[row_ind, col_ind].sum())


def generate(args):
    rng = np.random.default_rng(args.seed)
    shapes = [(r, c) for r in range(1, 8) for c in range(1, 8)]
    shapes += [(3, 20), (20, 3), (12, 12), (8, 30), (25, 10)]
    lines = [
        "# occplan LSAP reference: scipy.optimize.linear_sum_assignment optimal costs.",
        f"# Written by scripts/lsap_reference.py generate --seed {args.seed} "
        f"(SciPy {__import__('scipy').__version__}, NumPy {np.__version__}).",
        "# Format: 'matrix ROWS COLS COST', then ROWS lines of COLS entries ('inf' = forbidden);",
        "# COST is 'infeasible' where SciPy reports no full assignment.",
    ]
    infeasible = 0
    for rows, cols in shapes:
        cost = random_problem(rng, rows, cols)
        total = scipy_cost(cost)
        infeasible += total is None
        lines.append(f"matrix {rows} {cols} {'infeasible' if total is None else repr(total)}")
        for row in cost:
            lines.append(" ".join("inf" if np.isinf(v) else repr(float(v)) for v in row))
    text = "\n".join(lines) + "\n"
    with open(args.out, "w", encoding="ascii") as out:
        out.write(text)
    print(f"wrote {len(shapes)} problems ({infeasible} infeasible), {len(text)} bytes to "
          f"{args.out}")


def time_scipy(args):
    print(f"SciPy {__import__('scipy').__version__}: median of {args.repetitions} repetitions")
    for rows, cols in BENCH_SIZES:
        cost = splitmix_uniform(rows, cols, args.seed)
        # Enough calls per repetition for about 0.2 s, like Google Benchmark's iterations.
        start = time.process_time()
        linear_sum_assignment(cost)
        once = max(time.process_time() - start, 1e-7)
        calls = max(1, int(0.2 / once))
        samples = []
        for _ in range(args.repetitions):
            start = time.process_time()
            for _ in range(calls):
                linear_sum_assignment(cost)
            samples.append((time.process_time() - start) / calls)
        row_ind, col_ind = linear_sum_assignment(cost)
        print(f"{rows}x{cols}: {statistics.median(samples) * 1e6:.1f} us ({calls} calls each), "
              f"optimal cost {cost[row_ind, col_ind].sum():.6g}")


def splitmix_uniform(rows, cols, seed):
    """The matrix bench/matching_bench.cc's UniformCosts builds: SplitMix64 draws, top 53 bits
    scaled to [0, 1), row-major."""
    mask = (1 << 64) - 1
    state = seed
    values = []
    for _ in range(rows * cols):
        state = (state + 0x9E3779B97F4A7C15) & mask
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        z ^= z >> 31
        values.append((z >> 11) * 2.0**-53)
    return np.array(values).reshape(rows, cols)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="mode", required=True)
    gen = sub.add_parser("generate", help="write the reference file")
    gen.add_argument("--seed", type=int, default=2024)
    gen.add_argument("--out", default="tests/data/lsap_reference.txt")
    tim = sub.add_parser("time", help="time SciPy on the benchmark sizes")
    tim.add_argument("--seed", type=int, default=1)
    tim.add_argument("--repetitions", type=int, default=5)
    args = parser.parse_args()
    if args.mode == "generate":
        generate(args)
    else:
        time_scipy(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
