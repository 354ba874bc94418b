// Linear sum assignment at the sizes occplan meets: Hungarian matching in training (k agents
// × 500 anchors, k = 1..20; also 500 × 20, transposed inside) and square 100/300/500 problems;
// uniform [0, 1) costs, the distribution scripts/lsap_reference.py times SciPy on. Also the
// maximum-cardinality variant on a distance-gated matrix as in the MCC@d evaluation (most pairs
// forbidden).
//
//   taskset -c 1 build/bench/matching_bench --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line)
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "occplan/matching/assignment.h"

namespace occplan::matching {
namespace {

/// Uniform [0, 1) costs from SplitMix64, entry by entry in row-major order: a generator
/// simple enough that scripts/lsap_reference.py rebuilds the very same matrices for SciPy.
CostMatrix UniformCosts(int rows, int cols, std::uint64_t seed) {
  std::uint64_t state = seed;
  CostMatrix cost(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      state += 0x9E3779B97F4A7C15ULL;
      std::uint64_t z = state;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      z ^= z >> 31;
      cost(r, c) = static_cast<double>(z >> 11) * 0x1.0p-53;
    }
  }
  return cost;
}

/// rows = range(0), cols = range(1).
void BM_SolveAssignment(benchmark::State& state) {
  const CostMatrix cost =
      UniformCosts(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1);
  for (auto _ : state) {
    AssignmentResult result = SolveAssignment(cost);
    benchmark::DoNotOptimize(result.row_to_col.data());
  }
  // The optimum, to compare with the cost scripts/lsap_reference.py prints for SciPy.
  state.counters["cost"] = SolveAssignment(cost).total_cost;
}
BENCHMARK(BM_SolveAssignment)
    ->Args({1, 500})
    ->Args({2, 500})
    ->Args({5, 500})
    ->Args({10, 500})
    ->Args({20, 500})
    ->Args({500, 20})  // anchors × agents: the same problem, transposed inside
    ->Args({500, 10})  // bench/lsap_vs_scipy.py compares these three with SciPy
    ->Args({500, 30})
    ->Args({500, 100})
    ->Args({100, 100})
    ->Args({300, 300})
    ->Args({500, 500})
    ->Unit(benchmark::kMicrosecond);

/// Evaluation-like: k hidden agents × 500 anchors, each agent admissible to the anchors
/// within 3 m of it on a 1.5 m grid (about 13 of 500); rows = range(0).
void BM_SolveMaxCardinalityGated(benchmark::State& state) {
  const int rows = static_cast<int>(state.range(0));
  const int cols = 500;
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> position(0.0, 1.5 * 25.0);  // 25 × 20 anchor grid
  CostMatrix cost(rows, cols, std::numeric_limits<double>::infinity());
  for (int r = 0; r < rows; ++r) {
    const double x = position(rng), y = position(rng) * 0.8;
    for (int c = 0; c < cols; ++c) {
      const double distance = std::hypot(1.5 * (c % 25) - x, 1.5 * (c / 25) - y);
      if (distance <= 3.0) cost(r, c) = distance;
    }
  }
  for (auto _ : state) {
    AssignmentResult result = SolveMaxCardinalityAssignment(cost);
    benchmark::DoNotOptimize(result.row_to_col.data());
  }
}
BENCHMARK(BM_SolveMaxCardinalityGated)->Arg(5)->Arg(20)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace occplan::matching
