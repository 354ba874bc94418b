// Solve time of the trajectory refinement, Ipopt against NLopt's SLSQP, on a 40-step problem:
// a free straight road, and the same road with 10 hard and 50 soft obstacles.
//   taskset -c 1 build-ref/bench/refinement_bench --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line)
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "occplan/planners/refinement.h"

namespace occplan::planners {
namespace {

constexpr int kSteps = 40;

/// Straight road along +x, warm start at a constant 8 m/s, reference speed 10 m/s.
RefinementProblem FreeRoad() {
  RefinementProblem problem;
  problem.start.speed_mps = 8.0;
  problem.reference_speed_mps = 10.0;
  problem.reference_path = {{-10.0, 0.0}, {200.0, 0.0}};
  problem.warm_start =
      RolloutTrajectory(problem.start, std::vector<EgoControl>(kSteps), 0.1, problem.limits);
  return problem;
}

/// The free road with 10 hard discs beside the path (three of them close enough to make the ego
/// swerve) and 50 soft ones scattered within 4 m of it (fixed seed).
RefinementProblem ClutteredRoad() {
  RefinementProblem problem = FreeRoad();
  const double lateral[10] = {3.0, -2.5, 1.2, -3.0, 2.0, -1.5, 3.0, -2.5, 1.6, -3.0};
  for (int i = 0; i < 10; ++i) {
    const int step = 4 * (i + 1);
    const EgoState& s = problem.warm_start.states[step];
    problem.obstacles.push_back(
        {step, {s.x_m, s.y_m + lateral[i]}, 0.5, 1.0, true, "hypothesis " + std::to_string(i)});
  }
  std::mt19937 random(11);
  std::uniform_int_distribution<int> step(1, kSteps);
  std::uniform_real_distribution<double> side(-4.0, 4.0), weight(0.1, 0.5);
  for (int i = 0; i < 50; ++i) {
    const int k = step(random);
    const EgoState& s = problem.warm_start.states[k];
    problem.obstacles.push_back({k,
                                 {s.x_m, s.y_m + side(random)},
                                 0.4,
                                 weight(random),
                                 false,
                                 "soft " + std::to_string(i)});
  }
  return problem;
}

void Refine(benchmark::State& state, const std::string& backend, const RefinementProblem& problem,
            const RefinementOptions& options = RefinementOptions{}) {
  const std::unique_ptr<Refiner> refiner = MakeRefiner(backend);
  RefinementResult result;
  for (auto _ : state) {
    result = refiner->Refine(problem, options);
    benchmark::DoNotOptimize(result.cost);
  }
  state.counters["iterations"] = result.iterations;
  state.counters["solved"] =
      result.status == RefinementStatus::kSolved || result.status == RefinementStatus::kAcceptable;
  state.SetLabel(RefinementStatusName(result.status));
}

void BM_IpoptFreeRoad(benchmark::State& state) {
  Refine(state, "ipopt", FreeRoad());
}
void BM_NloptFreeRoad(benchmark::State& state) {
  Refine(state, "nlopt", FreeRoad());
}
void BM_IpoptCluttered(benchmark::State& state) {
  Refine(state, "ipopt", ClutteredRoad());
}
/// The same problem with one clearance row per hard obstacle and ego disc (the soft-minimum
/// rows are exact here: one hard obstacle per step), to compare the two forms' cost.
void BM_IpoptClutteredPerObstacleRows(benchmark::State& state) {
  RefinementOptions options;
  options.clearance_softmin_sharpness_per_m = 0.0;
  Refine(state, "ipopt", ClutteredRoad(), options);
}
void BM_NloptCluttered(benchmark::State& state) {
  Refine(state, "nlopt", ClutteredRoad());
}

/// SLSQP does not converge within the default 0.1 s: how long it takes without the limit.
RefinementOptions Unlimited() {
  RefinementOptions options;
  options.max_wall_time_s = 60.0;
  options.max_evaluations = 5000;
  return options;
}
void BM_NloptFreeRoadUnlimited(benchmark::State& state) {
  Refine(state, "nlopt", FreeRoad(), Unlimited());
}
void BM_NloptClutteredUnlimited(benchmark::State& state) {
  Refine(state, "nlopt", ClutteredRoad(), Unlimited());
}

BENCHMARK(BM_IpoptFreeRoad)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NloptFreeRoad)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IpoptCluttered)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_IpoptClutteredPerObstacleRows)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NloptCluttered)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NloptFreeRoadUnlimited)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_NloptClutteredUnlimited)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace occplan::planners
