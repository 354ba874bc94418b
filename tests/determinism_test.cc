// Determinism of the commands' outputs (docs/reliability.md, "Determinism"): the same inputs
// and seeds give the same plan whatever LibTorch's thread count, and the same comparison and
// evaluation files whatever --threads, apart from the measured times and the command line. The library-level invariances are
// tested beside their modules (eval_evaluator_test, sim_compare_test, train_dataset_test).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "occplan/sim/compare.h"
#include "test_utils.h"

namespace occplan {
namespace {

/// Runs the CLI with OMP_NUM_THREADS (LibTorch's intra-op thread count when a command does
/// not set one) at `threads`.
testing::CliResult RunCliWithLibTorchThreads(const std::vector<std::string>& args,
                                             int threads) {
  const char* before = std::getenv("OMP_NUM_THREADS");
  const std::string saved = before != nullptr ? before : "";
  ::setenv("OMP_NUM_THREADS", std::to_string(threads).c_str(), 1);
  testing::CliResult result = testing::RunCli(args);
  if (before != nullptr)
    ::setenv("OMP_NUM_THREADS", saved.c_str(), 1);
  else
    ::unsetenv("OMP_NUM_THREADS");
  return result;
}

/// A plan's JSON without its measured stage times (load.times_ms).
nlohmann::json WithoutTimes(const std::string& plan_json) {
  nlohmann::json j = nlohmann::json::parse(plan_json);
  EXPECT_TRUE(j["load"].contains("times_ms"));
  j["load"].erase("times_ms");
  return j;
}

// `occplan plan --deterministic` with a learned predictor (the iteration budgets end every
// stage, as in the closed loop's deterministic cycles): the plan must be the same in every run
// and must not depend on how many threads LibTorch runs on.
TEST(DeterminismTest, PlanWithALearnedPredictorIsTheSameWhateverLibTorchsThreadCount) {
  const std::string dir = testing::TempDir();
  const std::string model = testing::SourceDir() + "/models/matchinformer-small.pt";
  const auto plan = [&](int threads, const std::string& name) {
    const std::string out = dir + "/" + name + ".json";
    const testing::CliResult run = RunCliWithLibTorchThreads(
        {"plan", "generated:straight:3", "--predictor", "matchinformer", "--model", model,
         "--refiner", "ipopt", "--deterministic", "--out", out},
        threads);
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return testing::ReadFile(out);
  };
  const std::string one = plan(1, "one"), two = plan(2, "two"), again = plan(1, "again");
  ASSERT_FALSE(one.empty());
  ASSERT_FALSE(two.empty());
  const nlohmann::json a = WithoutTimes(one);
  EXPECT_GT(a["load"]["hidden_hypotheses"].get<int>(), 0);  // the model's output is used
  EXPECT_EQ(a, WithoutTimes(again));
  EXPECT_EQ(a, WithoutTimes(two));
}

TEST(DeterminismTest, DeterministicAndADeadlineExcludeEachOther) {
  const std::string out = testing::TempDir() + "/plan.json";
  testing::ExpectOneLineErrorsAndNoOutput(
      {"plan", "generated:straight:3", "--predictor", "none", "--out", out},
      {{{"--deterministic", "--deadline-ms", "50"},
        "--deterministic and --deadline-ms exclude each other"}},
      out);
}

/// compare.json without the measured times (sim::MeasuredTimeKeys()) of every row and
/// scenario, and the planning_ms_median of every episode.
nlohmann::json CompareWithoutTimes(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text);
  for (const char* table : {"rows", "scenarios", "episodes"})
    for (nlohmann::json& row : j[table])
      for (const std::string& key : sim::MeasuredTimeKeys()) {
        // Episodes record the median planning time only.
        EXPECT_TRUE(row.contains(key) || std::string(table) == "episodes") << key;
        row.erase(key);
      }
  return j;
}

/// compare.csv without the same columns.
std::string CsvWithoutTimes(const std::string& text) {
  std::string kept;
  std::vector<bool> drop;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    const std::string line = text.substr(start, end - start);
    start = end == std::string::npos ? text.size() : end + 1;
    std::vector<std::string> cells;
    std::size_t from = 0;
    for (;;) {
      const std::size_t comma = line.find(',', from);
      cells.push_back(line.substr(from, comma - from));
      if (comma == std::string::npos) break;
      from = comma + 1;
    }
    if (drop.empty()) {
      const std::vector<std::string>& times = sim::MeasuredTimeKeys();
      for (const std::string& c : cells)
        drop.push_back(std::find(times.begin(), times.end(), c) != times.end());
    }
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (i >= drop.size() || !drop[i]) kept += cells[i] + ",";
    kept += "\n";
  }
  return kept;
}

// `occplan compare --threads 1` and `--threads 2` (episodes in parallel), with a learned
// predictor, under OMP_NUM_THREADS=2: the same compare.json and compare.csv apart from the
// measured times.
TEST(DeterminismTest, CompareFilesAreTheSameWhateverTheThreadCountApartFromMeasuredTimes) {
  const std::string dir = testing::TempDir();
  const auto compare = [&](int threads) {
    const std::string out = dir + "/threads-" + std::to_string(threads);
    const testing::CliResult run = RunCliWithLibTorchThreads(
        {"compare", "--scenarios",
         testing::SourceDir() + "/scenarios/pedestrian-behind-construction-wall.yaml",
         "--generated", "1", "--seed", "5", "--predictors", "none,matchinformer", "--models",
         testing::SourceDir() + "/models", "--duration", "0.6", "--threads",
         std::to_string(threads), "--out", out},
        2);
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return out;
  };
  const std::string one = compare(1), two = compare(2);
  const std::string json_one = testing::ReadFile(one + "/compare.json");
  ASSERT_FALSE(json_one.empty());
  const nlohmann::json a = CompareWithoutTimes(json_one);
  EXPECT_EQ(a["episodes"].size(), 4u);
  EXPECT_EQ(a, CompareWithoutTimes(testing::ReadFile(two + "/compare.json")));
  EXPECT_EQ(CsvWithoutTimes(testing::ReadFile(one + "/compare.csv")),
            CsvWithoutTimes(testing::ReadFile(two + "/compare.csv")));
  // The plots that draw no measured time are the same bytes.
  for (const char* plot :
       {"load_hypotheses.png", "load_collision_objects.png", "collision_vs_progress.png"})
    EXPECT_EQ(testing::ReadFile(one + "/" + plot), testing::ReadFile(two + "/" + plot)) << plot;
}

// `occplan evaluate --threads 1` and `--threads 2` under OMP_NUM_THREADS=2: the same
// results.json apart from "command" (the command line, which records --threads and --out),
// and the same results.csv and plots byte for byte.
TEST(DeterminismTest, EvaluateFilesAreTheSameWhateverTheThreadCount) {
  const std::string dir = testing::TempDir();
  const std::string model =
      testing::SaveFreshCheckpoint("matchinformer-small", dir + "/model.pt", 3);
  const auto evaluate = [&](int threads) {
    const std::string out = dir + "/threads-" + std::to_string(threads);
    const testing::CliResult run = RunCliWithLibTorchThreads(
        {"evaluate", "--model", model, "--levels", "0.5,1", "--samples", "6", "--threads",
         std::to_string(threads), "--out", out},
        2);
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return out;
  };
  const std::string one = evaluate(1), two = evaluate(2);
  const std::string json_one = testing::ReadFile(one + "/results.json");
  ASSERT_FALSE(json_one.empty());
  nlohmann::json a = nlohmann::json::parse(json_one);
  nlohmann::json b = nlohmann::json::parse(testing::ReadFile(two + "/results.json"));
  EXPECT_NE(a["command"], b["command"]);
  a.erase("command");
  b.erase("command");
  EXPECT_EQ(a["rows"].size(), 2u);
  EXPECT_EQ(a, b);
  for (const char* file : {"results.csv", "mcc_2m_by_level.png", "mcc_by_distance.png",
                           "positives_per_hidden.png"})
    EXPECT_EQ(testing::ReadFile(one + "/" + file), testing::ReadFile(two + "/" + file)) << file;
}

}  // namespace
}  // namespace occplan
