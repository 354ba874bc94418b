// Cost of one planning cycle (PlanTrajectory: world build, sampling, refinement, verification)
// on the built-in default scene (the generator's seed 1, gen-straight-1) with the oracle's
// hypotheses, for each refiner, under the default 50 ms deadline; and of BuildCollisionWorld
// alone. Counters per cycle: collision objects and checks, refinement iterations, progress [m],
// and 1 when the cycle fell back.
//
//   taskset -c 1 build-pln/bench/planner_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "occplan/perception/observation.h"
#include "occplan/planners/planner.h"
#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/scenario/generator.h"

namespace {

using occplan::HypothesisSet;
using occplan::Scene;
using occplan::planners::PlannerOptions;
using occplan::planners::PlanResult;

struct Fixture {
  Scene scene = occplan::GenerateScene(occplan::GeneratorOptions{}, 1);
  HypothesisSet hypotheses;
  Fixture() {
    const occplan::Observation observation = occplan::Observe(scene, {}, 0);
    hypotheses = occplan::MakeHypothesisPredictor("oracle", {})->Predict(scene, observation);
  }
};

const Fixture& DefaultScene() {
  static const Fixture fixture;
  return fixture;
}

void BM_PlanningCycle(benchmark::State& state, const std::string& refiner) {
  const Fixture& fixture = DefaultScene();
  PlannerOptions options;
  options.refiner = refiner;
  if (refiner == "none") options.refinement_reserve_ms = 0.0;
  PlanResult result;
  for (auto _ : state) {
    result = occplan::planners::PlanTrajectory(fixture.scene, fixture.hypotheses, options);
    benchmark::DoNotOptimize(result.trajectory.states.data());
  }
  state.counters["objects"] = static_cast<double>(result.load.collision_objects);
  state.counters["checks"] = static_cast<double>(result.load.collision_checks);
  state.counters["refine_iters"] = result.load.refinement_iterations;
  state.counters["progress_m"] = result.progress_m;
  state.counters["fallback"] = result.status == occplan::planners::PlanStatus::kFallback;
}
BENCHMARK_CAPTURE(BM_PlanningCycle, ipopt, std::string("ipopt"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlanningCycle, nlopt, std::string("nlopt"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlanningCycle, none, std::string("none"))->Unit(benchmark::kMillisecond);

void BM_BuildCollisionWorld(benchmark::State& state) {
  const Fixture& fixture = DefaultScene();
  std::size_t objects = 0;
  for (auto _ : state) {
    const occplan::collision::CollisionWorld world =
        occplan::planners::BuildCollisionWorld(fixture.scene, fixture.hypotheses, {});
    objects = world.size();
    benchmark::DoNotOptimize(objects);
  }
  state.counters["objects"] = static_cast<double>(objects);
}
BENCHMARK(BM_BuildCollisionWorld)->Unit(benchmark::kMillisecond);

}  // namespace
