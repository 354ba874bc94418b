// The planner-load comparison: the same episodes per predictor, thread-count invariance, the
// documented compare.json keys, and `occplan compare`'s errors.
#include "occplan/sim/compare.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "occplan/scenario/generator.h"
#include "occplan/scenario/io.h"
#include "occplan/scenario/layout.h"
#include "test_utils.h"

namespace occplan::sim {
namespace {

using ::testing::HasSubstr;

std::vector<ComparisonScene> TwoScenes() {
  const std::string file =
      std::string(OCCPLAN_SOURCE_DIR) + "/scenarios/pedestrian-behind-construction-wall.yaml";
  const ScenarioSpec spec = LoadScenarioSpecYaml(file);
  return {{"pedestrian-behind-construction-wall", CompileScenario(spec), spec.expectations},
          {"gen-5", GenerateScene(GeneratorOptions{}, 5), std::nullopt}};
}

ComparisonOptions NoneAndOracle(int threads) {
  ComparisonOptions options;
  options.predictors = {"none", "oracle"};
  options.simulation.duration_s = 1.0;
  options.threads = threads;
  return options;
}

TEST(CompareTest, SameEpisodesForEveryPredictorWhateverTheThreadCount) {
  const std::vector<ComparisonScene> scenes = TwoScenes();
  const ComparisonResult one = Compare(scenes, NoneAndOracle(1));
  const ComparisonResult two = Compare(scenes, NoneAndOracle(2));
  ASSERT_EQ(one.rows.size(), 2u);
  ASSERT_EQ(one.scenarios.size(), 4u);
  ASSERT_EQ(one.episodes.size(), 4u);
  EXPECT_EQ(one.rows[0].predictor, "none");
  EXPECT_EQ(one.rows[1].predictor, "oracle");
  EXPECT_EQ(one.scenarios[1].scenario, "pedestrian-behind-construction-wall");
  EXPECT_EQ(one.scenarios[1].predictor, "oracle");
  for (const ComparisonRow& row : one.rows) {
    EXPECT_EQ(row.episodes, 2);
    EXPECT_EQ(row.cycles, 10);  // 2 episodes × 1 s / 0.2 s
  }
  // Every figure but the measured times is the same with 2 threads.
  for (std::size_t i = 0; i < one.episodes.size(); ++i) {
    const EpisodeResult& a = one.episodes[i].result;
    const EpisodeResult& b = two.episodes[i].result;
    ASSERT_EQ(a.trajectory.states.size(), b.trajectory.states.size()) << i;
    for (std::size_t k = 0; k < a.trajectory.states.size(); ++k)
      EXPECT_EQ(a.trajectory.states[k].x_m, b.trajectory.states[k].x_m) << i << " " << k;
    EXPECT_EQ(a.min_distance_m, b.min_distance_m) << i;
  }
  for (std::size_t i = 0; i < one.rows.size(); ++i) {
    EXPECT_EQ(one.rows[i].hypotheses_mean, two.rows[i].hypotheses_mean);
    EXPECT_EQ(one.rows[i].collision_objects_mean, two.rows[i].collision_objects_mean);
    EXPECT_EQ(one.rows[i].collision_checks_mean, two.rows[i].collision_checks_mean);
    EXPECT_EQ(one.rows[i].mean_progress_m, two.rows[i].mean_progress_m);
  }
  // The oracle knows the hidden pedestrian; none sees no hidden agent.
  EXPECT_EQ(one.rows[0].hidden_hypotheses_mean, 0.0);
  EXPECT_GT(one.rows[1].hidden_hypotheses_mean, 0.0);
  // Only the scenario file declares expectations.
  EXPECT_EQ(one.rows[0].expectations_checked, 1);
}

TEST(CompareTest, JsonHoldsTheDocumentedKeys) {
  const nlohmann::json j =
      nlohmann::json::parse(ComparisonToJson(Compare({TwoScenes()[1]}, NoneAndOracle(1))));
  for (const char* key :
       {"predictor", "episodes", "collision_rate", "mean_progress_m", "hypotheses_mean",
        "hidden_hypotheses_mean", "trajectories_mean", "collision_objects_mean",
        "collision_checks_mean", "planning_ms_median", "planning_ms_p95", "prediction_ms_median",
        "fallback_rate"}) {
    EXPECT_TRUE(j["rows"][0].contains(key)) << key;
    EXPECT_TRUE(j["scenarios"][0].contains(key)) << key;
  }
  EXPECT_EQ(j["scenarios"][0]["scenario"], "gen-5");
  EXPECT_EQ(j["episodes"].size(), 2u);
}

TEST(CompareTest, BadOptionsThrow) {
  const std::vector<ComparisonScene> scenes = {TwoScenes()[1]};
  ComparisonOptions options = NoneAndOracle(0);
  EXPECT_THROW(Compare(scenes, options), std::invalid_argument);
  options = NoneAndOracle(1);
  options.predictors = {"matchinformer"};  // no checkpoint
  EXPECT_THROW(Compare(scenes, options), std::invalid_argument);
  options.predictors = {"crystal-ball"};
  EXPECT_THROW(Compare(scenes, options), std::invalid_argument);
  EXPECT_THROW(Compare({}, NoneAndOracle(1)), std::invalid_argument);
}

TEST(CompareCommandTest, WritesTablesAndPlotsAndRefusesBadFlags) {
  const std::string dir = ::testing::TempDir() + "/compare";
  std::filesystem::remove_all(dir);
  const testing::CliResult run =
      testing::RunCli({"compare", "--generated", "1", "--seed", "5", "--predictors", "none",
                       "--duration", "0.4", "--out", dir});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const char* file : {"compare.json", "compare.csv", "compare.md", "load_hypotheses.png",
                           "load_collision_objects.png", "load_planning_ms.png",
                           "collision_vs_progress.png"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + file)) << file;
  EXPECT_THAT(testing::ReadFile(dir + "/compare.md"), HasSubstr("occplan compare --generated 1"));
  const std::string bad = ::testing::TempDir() + "/compare-bad";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--predictors", "none"}, "nothing to compare"},
      {{"--generated", "1", "--predictors", "none,crystal-ball"}, "crystal-ball"},
      {{"--generated", "1", "--predictors", "none", "--threads", "0"}, "--threads"},
      {{"--generated", "1", "--predictors", "none", "--occlusion-level", "-1"}, "--occlusion-level"},
      {{"--generated", "1", "--predictors", "matchinformer", "--models", "/nonexistent"},
       "/nonexistent/matchinformer-small.pt"},
      {{"--scenarios", "/nonexistent/dir", "--predictors", "none"}, "/nonexistent/dir"},
  };
  testing::ExpectOneLineErrorsAndNoOutput({"compare", "--out", bad}, cases, bad);
}

}  // namespace
}  // namespace occplan::sim
