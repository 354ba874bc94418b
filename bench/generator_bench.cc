// Throughput of the procedural generator: whole scenes (sampling + compilation) per second, per
// layout and with a random layout, plus sampling and compilation alone to show where the time
// goes. Run: generator_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// The program opts in to TuneAllocatorForSceneGeneration(), as a data pipeline would; set
// OCCPLAN_DEFAULT_ALLOCATOR=1 to measure with glibc's default allocator settings instead.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "occplan/scenario/generator.h"
#include "occplan/scenario/layout.h"

namespace occplan {
namespace {

GeneratorOptions OptionsFor(int layout) {
  GeneratorOptions options;
  if (layout > 0) options.layout = static_cast<LayoutKind>(layout);
  return options;
}

const bool kAllocatorTuned =
    std::getenv("OCCPLAN_DEFAULT_ALLOCATOR") == nullptr && TuneAllocatorForSceneGeneration();

void SetLabel(benchmark::State& state) {
  const int layout = static_cast<int>(state.range(0));
  state.SetLabel(std::string(layout > 0 ? LayoutKindName(static_cast<LayoutKind>(layout))
                                        : "random") +
                 (kAllocatorTuned ? " (allocator tuned)" : " (default allocator)"));
}

// Sampling and compilation: what a data pipeline pays per scene.
void BM_GenerateScene(benchmark::State& state) {
  const GeneratorOptions options = OptionsFor(static_cast<int>(state.range(0)));
  std::uint64_t seed = 0;
  for (auto _ : state) {
    Scene scene = GenerateScene(options, seed++);
    benchmark::DoNotOptimize(scene);
  }
  state.SetItemsProcessed(state.iterations());
  SetLabel(state);
}
BENCHMARK(BM_GenerateScene)->Arg(1)->Arg(2)->Arg(3)->Arg(4)->Arg(0);

// Sampling only (the generator's own share).
void BM_GenerateSpec(benchmark::State& state) {
  const GeneratorOptions options = OptionsFor(static_cast<int>(state.range(0)));
  std::uint64_t seed = 0;
  for (auto _ : state) {
    ScenarioSpec spec = GenerateScenarioSpec(options, seed++);
    benchmark::DoNotOptimize(spec);
  }
  state.SetItemsProcessed(state.iterations());
  SetLabel(state);
}
BENCHMARK(BM_GenerateSpec)->Arg(1)->Arg(2)->Arg(3)->Arg(4)->Arg(0);

// Compilation only, over a fixed pool of pre-sampled specs (the compiler's share).
void BM_CompileGeneratedSpec(benchmark::State& state) {
  const GeneratorOptions options = OptionsFor(static_cast<int>(state.range(0)));
  std::vector<ScenarioSpec> specs;
  for (std::uint64_t seed = 0; seed < 256; ++seed) {
    specs.push_back(GenerateScenarioSpec(options, seed));
  }
  std::size_t next = 0;
  for (auto _ : state) {
    Scene scene = CompileScenario(specs[next]);
    benchmark::DoNotOptimize(scene);
    next = (next + 1) % specs.size();
  }
  state.SetItemsProcessed(state.iterations());
  SetLabel(state);
}
BENCHMARK(BM_CompileGeneratedSpec)->Arg(1)->Arg(2)->Arg(3)->Arg(4)->Arg(0);

}  // namespace
}  // namespace occplan
