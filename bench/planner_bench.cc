// Cost of one planning cycle (PlanTrajectory: world build, sampling, refinement, verification)
// on the built-in default scene (the generator's seed 1, gen-straight-1) with the oracle's
// hypotheses, for each refiner, under the default 50 ms deadline; and of BuildCollisionWorld
// alone. Counters per cycle: collision objects and checks, refinement iterations, progress [m],
// and 1 when the cycle fell back.
//
// BM_Cycle/<predictor> is the figure: one full cycle per predictor on the same scene and
// observation (occlusion level 1), with prediction (observe → predict → plan) and without it
// (plan from hypotheses made once), so the planner load of each predictor shows side by side.
// The learned predictors load the shipped checkpoints in models/.
//
//   taskset -c 1 build-pln/bench/planner_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "occplan/model/informer.h"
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

std::unique_ptr<occplan::HypothesisPredictor> PredictorByName(const std::string& name) {
  occplan::HypothesisPredictorOptions options;
  if (name == "matchinformer" || name == "sceneinformer")
    options.checkpoint = std::string(OCCPLAN_SOURCE_DIR) + "/models/" + name + "-small.pt";
  return occplan::MakeHypothesisPredictor(name, options);
}

void BM_Cycle(benchmark::State& state, const std::string& predictor_name, bool with_prediction) {
  occplan::model::SetComputeThreads(1);  // One core, as the other figures.
  occplan::model::TuneAllocatorForModel();
  const Fixture& fixture = DefaultScene();
  const std::unique_ptr<occplan::HypothesisPredictor> predictor = PredictorByName(predictor_name);
  const occplan::Observation observation = occplan::Observe(fixture.scene, {}, 0);
  const HypothesisSet once = predictor->Predict(fixture.scene, observation);
  const PlannerOptions options;
  PlanResult result;
  HypothesisSet hypotheses = once;
  double world_ms = 0.0, sampling_ms = 0.0, refinement_ms = 0.0, refine_iters = 0.0;
  double total_ms = 0.0, refined = 0.0;
  for (auto _ : state) {
    if (with_prediction) {
      const occplan::Observation seen = occplan::Observe(fixture.scene, {}, 0);
      hypotheses = predictor->Predict(fixture.scene, seen);
    }
    result = occplan::planners::PlanTrajectory(fixture.scene, hypotheses, options);
    benchmark::DoNotOptimize(result.trajectory.states.data());
    world_ms += result.load.world_build_ms;
    sampling_ms += result.load.sampling_ms;
    refinement_ms += result.load.refinement_ms;
    refine_iters += result.load.refinement_iterations;
    total_ms += result.load.total_ms;
    refined += result.cost_source == "refinement" ? 1.0 : 0.0;
  }
  // Stage times and refinement iterations: means over the benchmark's iterations.
  const auto mean = [](double total) {
    return benchmark::Counter(total, benchmark::Counter::kAvgIterations);
  };
  state.counters["world_ms"] = mean(world_ms);
  state.counters["sampling_ms"] = mean(sampling_ms);
  state.counters["refine_ms"] = mean(refinement_ms);
  state.counters["refine_iters"] = mean(refine_iters);
  state.counters["total_ms"] = mean(total_ms);  // The cycle's own figure (load.total_ms).
  state.counters["refined"] = mean(refined);     // Share of cycles returning the refined plan.
  state.counters["hypotheses"] = once.hypotheses.size();
  state.counters["hidden"] = once.HiddenCount();
  state.counters["trajectories"] = once.TrajectoryCount();
  state.counters["objects"] = static_cast<double>(result.load.collision_objects);
  state.counters["checks"] = static_cast<double>(result.load.collision_checks);
  state.counters["progress_m"] = result.progress_m;
  state.counters["fallback"] = result.status == occplan::planners::PlanStatus::kFallback;
}
BENCHMARK_CAPTURE(BM_Cycle, matchinformer_plan, std::string("matchinformer"), false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Cycle, matchinformer_full, std::string("matchinformer"), true)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Cycle, sceneinformer_plan, std::string("sceneinformer"), false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Cycle, sceneinformer_full, std::string("sceneinformer"), true)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Cycle, worst_case_plan, std::string("worst-case"), false)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Cycle, worst_case_full, std::string("worst-case"), true)
    ->Unit(benchmark::kMillisecond);

}  // namespace
