// The prediction network's speed for the four presets in configs/: inference on one scene of
// 500 anchors, 64 agents and 256 polylines of 20 points (target for the small presets: ≤ 20 ms on
// one thread), and, for the small presets, one training step's forward + backward at batch 8
// (what the ~2-hour CPU training budget is sized from). Random inputs: speed does not depend on
// the values. One intra-op thread.
//
//   taskset -c 1 build/bench/model_bench --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line)
//
// The program opts in to TuneAllocatorForModel() unless OCCPLAN_DEFAULT_ALLOCATOR is set.
// The presets are read from configs/ beside this file's source tree; OCCPLAN_CONFIG_DIR
// overrides that.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "occplan/model/batch.h"
#include "occplan/model/config.h"
#include "occplan/model/informer.h"

namespace occplan::model {
namespace {

constexpr int kAnchors = 500;
constexpr int kAgents = 64;
constexpr int kPolylines = 256;
constexpr int kPointsPerPolyline = 20;

std::string ConfigDir() {
  if (const char* dir = std::getenv("OCCPLAN_CONFIG_DIR")) return dir;
  return (std::filesystem::path(__FILE__).parent_path().parent_path() / "configs").string();
}

/// A fully real batch of `batch_size` identical-size scenes with random contents.
SceneBatch RandomBatch(int batch_size) {
  SceneBatch b;
  b.agent_features = torch::randn({batch_size, kAgents, kHistorySteps, kAgentStepFeatures});
  b.agent_type = torch::randint(0, 3, {batch_size, kAgents}, torch::kLong);
  b.agent_mask = torch::ones({batch_size, kAgents}, torch::kBool);
  b.map_features =
      torch::randn({batch_size, kPolylines, kPointsPerPolyline, kMapPointFeatures}) * 20.0;
  b.map_point_mask = torch::ones({batch_size, kPolylines, kPointsPerPolyline}, torch::kBool);
  b.map_mask = torch::ones({batch_size, kPolylines}, torch::kBool);
  b.anchors = torch::rand({batch_size, kAnchors, 2}) * 60.0 - 30.0;
  b.anchor_mask = torch::ones({batch_size, kAnchors}, torch::kBool);
  b.anchor_is_grid = torch::ones({batch_size, kAnchors}, torch::kBool);
  return b;
}

void BM_Inference(benchmark::State& state, const std::string& preset) {
  SetComputeThreads(1);
  torch::manual_seed(1);
  Informer model(LoadModelConfigYaml(ConfigDir() + "/" + preset + ".yaml"));
  model->eval();
  torch::NoGradGuard no_grad;
  const SceneBatch batch = RandomBatch(1);
  for (auto _ : state) {
    ModelOutput out = model->forward(batch);
    benchmark::DoNotOptimize(out.trajectories.data_ptr());
  }
  state.counters["parameters"] = static_cast<double>(CountParameters(*model));
}

void BM_TrainingStep(benchmark::State& state, const std::string& preset) {
  SetComputeThreads(1);
  torch::manual_seed(1);
  Informer model(LoadModelConfigYaml(ConfigDir() + "/" + preset + ".yaml"));
  model->train();
  const SceneBatch batch = RandomBatch(8);
  for (auto _ : state) {
    model->zero_grad();
    const ModelOutput out = model->forward(batch);
    // A stand-in loss touching every head, so the backward pass is the real one's size.
    const torch::Tensor loss = out.class_logits.logsumexp(-1).mean() +
                               out.trajectories.square().mean() + out.mode_logits.square().mean() +
                               out.position.square().mean();
    loss.backward();
    benchmark::DoNotOptimize(loss.data_ptr());
  }
}

const bool kRegistered = [] {
  // Programs that run the network in a loop opt in to this (docs/model.md);
  // OCCPLAN_DEFAULT_ALLOCATOR=1 measures glibc's defaults instead.
  if (std::getenv("OCCPLAN_DEFAULT_ALLOCATOR") == nullptr) TuneAllocatorForModel();
  for (const char* preset : {"matchinformer-small", "sceneinformer-small", "matchinformer-paper",
                             "sceneinformer-paper"}) {
    benchmark::RegisterBenchmark((std::string("BM_Inference/") + preset).c_str(), BM_Inference,
                                 std::string(preset))
        ->Unit(benchmark::kMillisecond)
        ->MinTime(1.0);
  }
  for (const char* preset : {"matchinformer-small", "sceneinformer-small"}) {
    benchmark::RegisterBenchmark((std::string("BM_TrainingStep/batch8/") + preset).c_str(),
                                 BM_TrainingStep, std::string(preset))
        ->Unit(benchmark::kMillisecond)
        ->Iterations(5);
  }
  return true;
}();

}  // namespace
}  // namespace occplan::model
