// Throughput of the WOMD scene source on the two real sample scenarios (about 1 MB each, 83 and
// 257 tracks x 91 states, 301 and 215 map features). The files are read once into memory; each
// iteration parses and converts one scenario (alternating between the two), so the figure is
// scenarios per second on one core, without disk I/O. Target: >= 200 scenarios/s.
// Run: womd_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// The samples are looked up in ../shared/data/womd/ beside the checkout, or in
// $OCCPLAN_SHARED_DIR/data/womd/.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "occplan/scene/atomic_file.h"
#include "occplan/womd/convert.h"
#include "occplan/womd/tfrecord.h"

namespace occplan {
namespace {
namespace fs = std::filesystem;

std::string SharedDir() {
  if (const char* env = std::getenv("OCCPLAN_SHARED_DIR")) return env;
  return (fs::path(__FILE__).parent_path().parent_path().parent_path() / "shared").string();
}

const char* const kSamples[] = {"motion_data_one_scenario.tfrecord",
                                "womd_scenario_input.tfrecord"};

/// The framed sample files, whole, read once; empty when the samples are absent.
const std::vector<std::string>& SampleFiles() {
  static const std::vector<std::string> files = [] {
    std::vector<std::string> out;
    for (const char* name : kSamples) {
      const std::string path = SharedDir() + "/data/womd/" + name;
      if (!fs::exists(path)) return std::vector<std::string>{};
      out.push_back(ReadWholeFile(path));
    }
    return out;
  }();
  return files;
}

/// The records (serialized Scenarios) of the sample files.
const std::vector<std::string>& SampleRecords() {
  static const std::vector<std::string> records = [] {
    std::vector<std::string> out;
    for (const std::string& file : SampleFiles()) {
      std::istringstream in(file);
      TfRecordReader reader(in, "sample");
      std::string record;
      while (reader.Next(&record)) out.push_back(record);
    }
    return out;
  }();
  return records;
}

void ParseAndConvert(benchmark::State& state, WomdConvertOptions::Frame frame) {
  const std::vector<std::string>& records = SampleRecords();
  if (records.empty()) {
    state.SkipWithError("WOMD samples not found (set OCCPLAN_SHARED_DIR)");
    return;
  }
  WomdConvertOptions options;
  options.frame = frame;
  std::size_t i = 0;
  std::int64_t bytes = 0;
  for (auto _ : state) {
    const std::string& record = records[i++ % records.size()];
    Scene scene = ScenarioToScene(record, options, "bench");
    benchmark::DoNotOptimize(scene);
    bytes += static_cast<std::int64_t>(record.size());
  }
  state.SetItemsProcessed(state.iterations());  // items/s = scenarios/s
  state.SetBytesProcessed(bytes);
}

// Framing + parse + convert from the in-memory files: what a data loader pays per scenario.
void BM_WomdReadParseConvert(benchmark::State& state) {
  const std::vector<std::string>& files = SampleFiles();
  if (files.empty()) {
    state.SkipWithError("WOMD samples not found (set OCCPLAN_SHARED_DIR)");
    return;
  }
  const WomdConvertOptions options;
  std::size_t i = 0;
  std::string record;
  for (auto _ : state) {
    std::istringstream in(files[i++ % files.size()]);
    TfRecordReader reader(in, "sample");
    while (reader.Next(&record)) {
      Scene scene = ScenarioToScene(record, options, "bench");
      benchmark::DoNotOptimize(scene);
    }
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_WomdParseConvertGlobal(benchmark::State& state) {
  ParseAndConvert(state, WomdConvertOptions::Frame::kGlobal);
}
void BM_WomdParseConvertEgoCentred(benchmark::State& state) {
  ParseAndConvert(state, WomdConvertOptions::Frame::kEgoCentred);
}
BENCHMARK(BM_WomdParseConvertGlobal)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WomdParseConvertEgoCentred)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WomdReadParseConvert)->Unit(benchmark::kMillisecond);

// CRC-32C alone over 1 MB (the framing's share of the cost).
void BM_Crc32c(benchmark::State& state) {
  const std::string data(1 << 20, '\x5a');
  for (auto _ : state) benchmark::DoNotOptimize(Crc32c(data.data(), data.size()));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(data.size()));
}
BENCHMARK(BM_Crc32c);

// Scene -> Scenario bytes (the export direction).
void BM_WomdSceneToScenario(benchmark::State& state) {
  const std::vector<std::string>& records = SampleRecords();
  if (records.empty()) {
    state.SkipWithError("WOMD samples not found (set OCCPLAN_SHARED_DIR)");
    return;
  }
  WomdConvertOptions options;
  options.frame = WomdConvertOptions::Frame::kGlobal;
  const Scene scene = ScenarioToScene(records[0], options, "bench");
  for (auto _ : state) benchmark::DoNotOptimize(SceneToScenario(scene));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_WomdSceneToScenario)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace occplan
