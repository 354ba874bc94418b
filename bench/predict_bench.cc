// The Predictor end to end on one real scene: Observation → features → network → Prediction in
// the scene frame (what `occplan predict` and the planner pay per scene), for the four presets.
// Target for the small presets: ≤ 20 ms on one thread. The scene is a generated intersection
// (seed 7, occlusion level 1): counters give its anchors, agents and polylines. Weights are a
// fresh initialisation saved as a checkpoint (speed does not depend on their values).
// bench/model_bench.cc times the network alone at exactly 500 anchors, 64 agents, 256 polylines.
//
//   taskset -c 1 build/bench/predict_bench --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line)
//
// The program opts in to TuneAllocatorForModel() unless OCCPLAN_DEFAULT_ALLOCATOR is set;
// presets come from configs/ (OCCPLAN_CONFIG_DIR overrides).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "occplan/model/config.h"
#include "occplan/model/features.h"
#include "occplan/model/informer.h"
#include "occplan/perception/observation.h"
#include "occplan/predict/predictor.h"
#include "occplan/scenario/generator.h"
#include "occplan/scenario/layout.h"
#include "occplan/train/checkpoint.h"

namespace occplan {
namespace {

std::string ConfigDir() {
  if (const char* dir = std::getenv("OCCPLAN_CONFIG_DIR")) return dir;
  return (std::filesystem::path(__FILE__).parent_path().parent_path() / "configs").string();
}

void BM_Predict(benchmark::State& state, const std::string& preset) {
  model::SetComputeThreads(1);
  torch::manual_seed(1);
  const model::ModelConfig config =
      model::LoadModelConfigYaml(ConfigDir() + "/" + preset + ".yaml");
  const std::string checkpoint =
      (std::filesystem::temp_directory_path() / ("occplan-predict-bench-" + preset + ".pt"))
          .string();
  {
    model::Informer network(config);
    train::SaveCheckpoint(checkpoint, config, network, nullptr, {});
  }
  LearnedPredictorOptions options;
  options.checkpoint = checkpoint;
  const LearnedPredictor predictor(options);
  std::filesystem::remove(checkpoint);

  GeneratorOptions generator;
  generator.layout = LayoutKind::kIntersection;
  const Scene scene = GenerateScene(generator, 7);
  ObservationOptions observe;
  observe.occlusion_level = 1.0;
  const Observation observation = Observe(scene, observe, 7);
  for (auto _ : state) {
    Prediction prediction = predictor.Predict(scene, observation);
    benchmark::DoNotOptimize(prediction.anchors.data());
  }
  const model::SceneSample sample = model::MakeSceneSample(scene, observation);
  state.counters["anchors"] = static_cast<double>(sample.anchors.size());
  state.counters["agents"] = static_cast<double>(sample.agents.size());
  state.counters["polylines"] = static_cast<double>(sample.polylines.size());
}

const bool kRegistered = [] {
  if (std::getenv("OCCPLAN_DEFAULT_ALLOCATOR") == nullptr) model::TuneAllocatorForModel();
  for (const char* preset : {"matchinformer-small", "sceneinformer-small", "matchinformer-paper",
                             "sceneinformer-paper"}) {
    benchmark::RegisterBenchmark((std::string("BM_Predict/") + preset).c_str(), BM_Predict,
                                 std::string(preset))
        ->Unit(benchmark::kMillisecond)
        ->MinTime(1.0);
  }
  return true;
}();

}  // namespace
}  // namespace occplan
