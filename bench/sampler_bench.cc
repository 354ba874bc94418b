// Cost of one sampling cycle (SampleTrajectory) on a free road and on a road with about 1,000
// world objects (parked cars, predicted pedestrians and cars as 0.1 s slices), with a 30 ms
// deadline (anytime: sampling runs to the deadline) and with an iteration budget (the cycle's
// cost for a fixed amount of search). Counters per cycle: RRT iterations, validity checks,
// world queries, tree states, horizon branches, progress [m] and first-solution time [ms].
//
//   taskset -c 1 build-smp/bench/sampler_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "occplan/collision/world.h"
#include "occplan/planners/sampler.h"

namespace {

using occplan::Vec2;
using occplan::collision::CollisionWorld;
using occplan::collision::ObjectKind;
using occplan::collision::WorldObject;
using occplan::planners::EgoState;
using occplan::planners::SamplerOptions;
using occplan::planners::SamplerResult;
using occplan::planners::SampleTrajectory;

constexpr double kInf = std::numeric_limits<double>::infinity();

WorldObject Box(Vec2 center, double heading, double length, double width, double t_begin_s,
                double t_end_s, double weight, ObjectKind kind) {
  return BoxObject({center, heading, length, width}, t_begin_s, t_end_s, weight, kind);
}

/// A straight 8 m road along +x (edges at y = ±4 m).
std::vector<WorldObject> Road() {
  return {Box({90.0, 4.1}, 0.0, 220.0, 0.2, -kInf, kInf, 1.0, ObjectKind::kRoadEdge),
          Box({90.0, -4.1}, 0.0, 220.0, 0.2, -kInf, kInf, 1.0, ObjectKind::kRoadEdge)};
}

/// The road with about 1,000 objects: 40 parked cars beyond the edges, and 24 predicted agents
/// with 1 to 3 modes of 40 slices each (pedestrians on the sidewalks, a few crossing far ahead
/// or late, cars in the opposite direction), weights from 0.05 to 0.6. Fixed seed.
std::vector<WorldObject> ClutteredRoad() {
  std::vector<WorldObject> objects = Road();
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < 40; ++i) {
    const double side = i % 2 == 0 ? 1.0 : -1.0;
    objects.push_back(Box({-10.0 + 5.5 * (i / 2), side * 5.5}, 0.0, 4.5, 1.9, -kInf, kInf, 1.0,
                          ObjectKind::kStaticObstacle));
  }
  int hypothesis = 0;
  while (objects.size() < 1000) {
    const int modes = 1 + hypothesis % 3;
    const bool pedestrian = hypothesis % 4 != 3;
    const double existence = 0.3 + 0.7 * unit(rng);
    for (int mode = 0; mode < modes; ++mode) {
      const double weight = std::max(0.05, std::min(0.6, existence / modes));
      Vec2 position, velocity;
      double length = 0.6, width = 0.6;
      if (pedestrian) {
        const double side = unit(rng) < 0.5 ? 1.0 : -1.0;
        position = {5.0 + 60.0 * unit(rng), side * (5.0 + unit(rng))};
        const double heading = (unit(rng) - 0.5) * 2.0 * M_PI;
        velocity = {1.4 * std::cos(heading), 1.4 * std::sin(heading) * 0.3};
        // Some walk toward the road; they reach it only late or far ahead of the ego.
        if (mode == modes - 1 && position.x > 45.0) velocity.y = -side * 1.2;
      } else {
        position = {60.0 + 30.0 * unit(rng), 2.0};
        velocity = {-8.0 - 3.0 * unit(rng), 0.0};
        length = 4.5;
        width = 1.9;
      }
      for (int k = 0; k < 40; ++k) {
        const double t = 0.1 * k;
        WorldObject slice = Box(position + velocity * t, std::atan2(velocity.y, velocity.x), length,
                                width, t - 0.05, t + 0.05, weight, ObjectKind::kAgent);
        slice.hypothesis_index = hypothesis;
        slice.mode_index = mode;
        slice.slice_index = k;
        objects.push_back(slice);
      }
    }
    ++hypothesis;
  }
  return objects;
}

const std::vector<Vec2> kRoute = {{-10.0, 0.0}, {200.0, 0.0}};

void RunCycles(benchmark::State& state, const CollisionWorld& world,
               const SamplerOptions& options) {
  EgoState start;
  start.speed_mps = 8.0;
  double iterations = 0, checks = 0, queries = 0, tree = 0, solutions = 0, progress = 0;
  double first_ms = 0, exact = 0, cycles = 0;
  for (auto _ : state) {
    const SamplerResult result = SampleTrajectory(start, kRoute, world, options);
    benchmark::DoNotOptimize(result.trajectory.states.back().x_m);
    iterations += result.iterations;
    checks += static_cast<double>(result.validity_checks);
    queries += static_cast<double>(result.world_queries);
    tree += result.tree_states;
    solutions += result.solutions;
    progress += result.progress_m;
    first_ms += result.first_solution_ms;
    exact += result.status == occplan::planners::SamplerStatus::kExactSolution ? 1 : 0;
    cycles += 1;
  }
  state.counters["iterations"] = iterations / cycles;
  state.counters["validity_checks"] = checks / cycles;
  state.counters["world_queries"] = queries / cycles;
  state.counters["tree_states"] = tree / cycles;
  state.counters["horizon_branches"] = solutions / cycles;
  state.counters["progress_m"] = progress / cycles;
  state.counters["first_solution_ms"] = first_ms / cycles;
  state.counters["exact_fraction"] = exact / cycles;
  state.counters["objects"] = static_cast<double>(world.size());
}

/// The default options with a 30 ms deadline: sampling stops when the best solution stalls.
SamplerOptions Default30ms() {
  SamplerOptions options;
  options.deadline_ms = 30.0;
  options.max_iterations = std::int64_t{1} << 40;
  return options;
}

/// Sampling for the whole 30 ms (no stall stop): the search's cost per iteration.
SamplerOptions Deadline30ms() {
  SamplerOptions options = Default30ms();
  options.stall_solutions = 0;
  return options;
}

/// Exactly `iterations` RRT iterations (no stall stop, no deadline in practice).
SamplerOptions Budget(std::int64_t iterations) {
  SamplerOptions options;
  options.deadline_ms = 60000.0;
  options.max_iterations = iterations;
  options.stall_solutions = 0;
  return options;
}

void BM_SamplerFreeRoadDefault(benchmark::State& state) {
  static const CollisionWorld world(Road());
  RunCycles(state, world, Default30ms());
}
BENCHMARK(BM_SamplerFreeRoadDefault)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SamplerClutteredDefault(benchmark::State& state) {
  static const CollisionWorld world(ClutteredRoad());
  RunCycles(state, world, Default30ms());
}
BENCHMARK(BM_SamplerClutteredDefault)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SamplerFreeRoadDeadline30ms(benchmark::State& state) {
  static const CollisionWorld world(Road());
  RunCycles(state, world, Deadline30ms());
}
BENCHMARK(BM_SamplerFreeRoadDeadline30ms)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SamplerFreeRoadBudget(benchmark::State& state) {
  static const CollisionWorld world(Road());
  RunCycles(state, world, Budget(state.range(0)));
}
BENCHMARK(BM_SamplerFreeRoadBudget)
    ->Arg(500)
    ->Arg(2000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_SamplerClutteredDeadline30ms(benchmark::State& state) {
  static const CollisionWorld world(ClutteredRoad());
  RunCycles(state, world, Deadline30ms());
}
BENCHMARK(BM_SamplerClutteredDeadline30ms)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SamplerClutteredBudget(benchmark::State& state) {
  static const CollisionWorld world(ClutteredRoad());
  RunCycles(state, world, Budget(state.range(0)));
}
BENCHMARK(BM_SamplerClutteredBudget)
    ->Arg(500)
    ->Arg(2000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
