// Training data throughput: MakeBatch of generated samples (scene generation, observation,
// features, labels, collation) on one thread, so that the trainer's data loading can be sized
// against a training step. Reports samples per second (items_per_second) and the mean number of
// agents, anchors and map polylines per sample.
//
//   build/bench/dataset_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <cstdint>

#include "occplan/train/dataset.h"

namespace occplan::train {
namespace {

/// Batches of 16 consecutive training samples, a fresh range each iteration (no caching).
void BM_MakeBatch(benchmark::State& state) {
  torch::set_num_threads(1);
  const int batch_size = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const SampleSource source(Split::kTrain, DataOptions{});
  std::int64_t first = 0;
  std::int64_t anchors = 0, agents = 0, polylines = 0;
  for (auto _ : state) {
    Batch batch = MakeBatch(source, first, batch_size, threads);
    anchors += batch.input.anchor_mask.sum().item<std::int64_t>();
    agents += batch.input.agent_mask.sum().item<std::int64_t>();
    polylines += batch.input.map_mask.sum().item<std::int64_t>();
    benchmark::DoNotOptimize(batch);
    first += batch_size;
  }
  const double samples = static_cast<double>(first);
  state.SetItemsProcessed(first);
  state.counters["anchors/sample"] = static_cast<double>(anchors) / samples;
  state.counters["agents/sample"] = static_cast<double>(agents) / samples;
  state.counters["polylines/sample"] = static_cast<double>(polylines) / samples;
}
// One thread: samples per CPU second of the calling thread. Two threads: wall-clock time (the
// workers' CPU time is not the caller's), meaningful only on an otherwise idle machine.
BENCHMARK(BM_MakeBatch)->Args({16, 1})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MakeBatch)->Args({16, 2})->UseRealTime()->Unit(benchmark::kMillisecond);

/// The features alone: MakeSceneSample + MakeSampleTargets of one prepared observation.
void BM_MakeSceneSample(benchmark::State& state) {
  const Scene scene = GenerateScene(GeneratorOptions{}, 7);
  ObservationOptions options;
  options.occlusion_level = 0.5;
  const Observation observation = Observe(scene, options, 7);
  for (auto _ : state) {
    model::SceneSample sample = model::MakeSceneSample(scene, observation);
    model::SampleTargets targets = model::MakeSampleTargets(scene, observation, sample);
    benchmark::DoNotOptimize(sample);
    benchmark::DoNotOptimize(targets);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_MakeSceneSample)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace occplan::train
