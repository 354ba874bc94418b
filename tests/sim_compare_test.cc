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
        "collision_checks_mean", "planning_ms_median", "planning_ms_p95", "world_build_ms_median",
        "sampling_ms_median", "refinement_ms_median", "refinement_iterations_mean",
        "prediction_ms_median", "fallback_rate", "agent_delay_mean_s"}) {
    EXPECT_TRUE(j["rows"][0].contains(key)) << key;
    EXPECT_TRUE(j["scenarios"][0].contains(key)) << key;
  }
  EXPECT_EQ(j["scenarios"][0]["scenario"], "gen-5");
  EXPECT_EQ(j["agents"], "replay");
  EXPECT_EQ(j["episodes"].size(), 2u);
  for (const auto& episode : j["episodes"])
    for (const char* key : {"scenario", "predictor", "collision", "collision_agent_type",
                            "collision_ego_face", "collision_ego_speed_mps", "progress_m",
                            "min_distance_m", "planning_ms_median", "fallback_rate",
                            "max_agent_delay_s", "expectations"})
      EXPECT_TRUE(episode.contains(key)) << key;
}

// A row's planning-time parts are the medians of its cycles' own parts, and its refiner
// iterations their mean; in every cycle the parts together are no more than the planning time.
TEST(CompareTest, PlanningTimePartsAreTheMediansOfTheCyclesParts) {
  const ComparisonResult result = Compare({TwoScenes()[1]}, NoneAndOracle(1));
  ASSERT_EQ(result.rows.size(), 2u);
  for (const ComparisonRow& row : result.rows) {
    std::vector<double> build, sampling, refinement;
    double iterations = 0.0;
    for (const ComparisonEpisode& e : result.episodes) {
      if (e.predictor != row.predictor) continue;
      for (const EpisodeCycle& c : e.result.cycles) {
        EXPECT_LE(c.load.world_build_ms + c.load.sampling_ms + c.load.refinement_ms,
                  c.planning_ms + 1e-6)
            << row.predictor;
        build.push_back(c.load.world_build_ms);
        sampling.push_back(c.load.sampling_ms);
        refinement.push_back(c.load.refinement_ms);
        iterations += c.load.refinement_iterations;
      }
    }
    ASSERT_EQ(static_cast<int>(build.size()), row.cycles) << row.predictor;
    ASSERT_GT(row.cycles, 0);
    EXPECT_GT(row.world_build_ms_median, 0.0) << row.predictor;
    EXPECT_GT(row.refinement_ms_median, 0.0) << row.predictor;
    EXPECT_DOUBLE_EQ(row.world_build_ms_median, Quantile(build, 0.5)) << row.predictor;
    EXPECT_DOUBLE_EQ(row.sampling_ms_median, Quantile(sampling, 0.5)) << row.predictor;
    EXPECT_DOUBLE_EQ(row.refinement_ms_median, Quantile(refinement, 0.5)) << row.predictor;
    EXPECT_DOUBLE_EQ(row.refinement_iterations_mean, iterations / row.cycles) << row.predictor;
  }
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

/// compare.json with the measured times (planning, prediction) taken out: what two runs of
/// the same episodes share.
nlohmann::json WithoutTimes(const std::string& compare_json) {
  nlohmann::json j = nlohmann::json::parse(compare_json);
  for (const char* table : {"rows", "scenarios", "episodes"})
    for (nlohmann::json& row : j[table])
      for (const std::string& key : MeasuredTimeKeys()) row.erase(key);
  return j;
}

ComparisonOptions Shard(ComparisonOptions options, int index, int count) {
  options.shard = {index, count};
  options.settings_label = "two predictors, 0.6 s";
  return options;
}

TEST(CompareShardTest, ReactiveAgentsAreRecordedAndReadBack) {
  ComparisonOptions options = NoneAndOracle(1);
  options.simulation.duration_s = 0.6;
  options.simulation.agents = AgentBehaviour::kReactive;
  const PartialComparison part = ComparePartial({TwoScenes()[1]}, Shard(options, 0, 1));
  const PartialComparison back = PartialComparisonFromJson(PartialComparisonToJson(part), "p.json");
  ASSERT_EQ(back.episodes.size(), part.episodes.size());
  for (const ComparisonEpisode& e : back.episodes) EXPECT_EQ(e.result.agents, AgentBehaviour::kReactive);
  EXPECT_EQ(ComparisonToJson(MergeComparisons({back})), ComparisonToJson(MergeComparisons({part})));
  EXPECT_EQ(nlohmann::json::parse(ComparisonToJson(MergeComparisons({back})))["agents"], "reactive");
  // A partial whose behaviour is not a known name is refused, naming the field.
  nlohmann::json j = nlohmann::json::parse(PartialComparisonToJson(part));
  j["episodes"][0]["agents"] = "bumper-cars";
  try {
    PartialComparisonFromJson(j.dump(), "bad.json");
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("agents"), std::string::npos) << e.what();
  }
}

TEST(CompareShardTest, ShardsInAnyOrderThroughJsonMergeIntoTheWholeComparison) {
  std::vector<ComparisonScene> scenes = TwoScenes();
  scenes.push_back({"gen-6", GenerateScene(GeneratorOptions{}, 6), std::nullopt});
  ComparisonOptions options = NoneAndOracle(1);
  options.simulation.duration_s = 0.6;
  const ComparisonResult whole = Compare(scenes, Shard(options, 0, 1));

  // A whole run is the merge of its one part, so the part through JSON gives it bit for bit,
  // measured times included.
  const PartialComparison one_part = ComparePartial(scenes, Shard(options, 0, 1));
  const PartialComparison read_back =
      PartialComparisonFromJson(PartialComparisonToJson(one_part), "whole.json");
  EXPECT_EQ(ComparisonToJson(MergeComparisons({read_back})),
            ComparisonToJson(MergeComparisons({one_part})));
  EXPECT_EQ(ComparisonToCsv(MergeComparisons({read_back})),
            ComparisonToCsv(MergeComparisons({one_part})));

  // Two shards (scenes 0 and 2, and scene 1), merged in reverse order through JSON: the same
  // episodes, so every figure but the measured times equals the whole run's.
  const PartialComparison first = ComparePartial(scenes, Shard(options, 0, 2));
  const PartialComparison second = ComparePartial(scenes, Shard(options, 1, 2));
  EXPECT_EQ(first.episodes.size(), 4u);
  EXPECT_EQ(second.episodes.size(), 2u);
  const ComparisonResult merged =
      MergeComparisons({PartialComparisonFromJson(PartialComparisonToJson(second), "1.json"),
                        PartialComparisonFromJson(PartialComparisonToJson(first), "0.json")});
  EXPECT_EQ(WithoutTimes(ComparisonToJson(merged)), WithoutTimes(ComparisonToJson(whole)));
  ASSERT_EQ(merged.rows.size(), 2u);
  EXPECT_EQ(merged.rows[1].cycles, whole.rows[1].cycles);
  EXPECT_GT(merged.rows[1].hidden_hypotheses_mean, 0.0);
  // More shards than scenes: the empty shard merges too.
  std::vector<PartialComparison> four;
  for (int i = 0; i < 4; ++i) four.push_back(ComparePartial(scenes, Shard(options, i, 4)));
  EXPECT_TRUE(four[3].episodes.empty());
  EXPECT_EQ(WithoutTimes(ComparisonToJson(MergeComparisons(four))),
            WithoutTimes(ComparisonToJson(whole)));
}

TEST(CompareShardTest, MergeRefusesPartsThatDoNotMakeOneComparison) {
  const std::vector<ComparisonScene> scenes = TwoScenes();
  ComparisonOptions options = NoneAndOracle(1);
  options.simulation.duration_s = 0.2;
  const PartialComparison a = ComparePartial(scenes, Shard(options, 0, 2));
  const PartialComparison b = ComparePartial(scenes, Shard(options, 1, 2));
  auto refuses = [](const std::vector<PartialComparison>& parts, const std::string& text) {
    try {
      MergeComparisons(parts);
      ADD_FAILURE() << "merged; expected: " << text;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(text));
    }
  };
  refuses({}, "no partial comparison");
  refuses({a}, "shard 1/2 is missing");
  refuses({a, a}, "is given twice");
  PartialComparison other = b;
  other.settings = "other";
  refuses({a, other}, "other settings");
  other = b;
  other.predictors = {"none"};
  refuses({a, other}, "other predictors");
  other = b;
  other.scenes[0] = "renamed";
  refuses({a, other}, "other scenes");
  other = b;
  other.shard.count = 3;
  refuses({a, other}, "not one of 2 shards");
  other = b;
  other.episodes.pop_back();
  refuses({a, other}, "lacks the episode of gen-5 with oracle");
  other = b;
  other.episodes.push_back(b.episodes.front());
  refuses({a, other}, "1 episodes outside its part");
  EXPECT_THROW(ComparePartial(scenes, Shard(options, 2, 2)), std::invalid_argument);
  EXPECT_THROW(Compare(scenes, Shard(options, 0, 2)), std::invalid_argument);

  // The reader names the file and what is wrong.
  auto unreadable = [](const std::string& text, const std::string& what) {
    try {
      PartialComparisonFromJson(text, "part.json");
      ADD_FAILURE() << "read; expected: " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("part.json: " + what));
    }
  };
  unreadable("{", "not JSON");
  unreadable(R"({"kind": "occplan partial evaluation"})", "not an occplan partial comparison");
  nlohmann::json j = nlohmann::json::parse(PartialComparisonToJson(b));
  j["episodes"][0]["cycles"][0].erase(0);
  unreadable(j.dump(), ".episodes[0].cycles[0] does not hold one value per cycle column");
  j = nlohmann::json::parse(PartialComparisonToJson(b));
  j["episodes"][1].erase("progress_m");
  unreadable(j.dump(), ".episodes[1].progress_m is missing");
  j = nlohmann::json::parse(PartialComparisonToJson(b));
  j["shard"]["index"] = 5;
  unreadable(j.dump(), ".shard is not I/N");
}

TEST(CompareShardTest, CliShardsMergeIntoTheWholeRunsTables) {
  const std::string dir = occplan::testing::TempDir() + "/compare-shards";
  auto run = [&](std::vector<std::string> extra, const std::string& seed = "5") {
    std::vector<std::string> args = {"compare", "--generated", "3", "--seed", seed,
                                     "--predictors", "none", "--duration", "0.4"};
    args.insert(args.end(), extra.begin(), extra.end());
    const testing::CliResult r = testing::RunCli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
  };
  run({"--out", dir + "/whole"});
  run({"--shard", "0/2", "--out", dir + "/s0"});
  run({"--shard", "1/2", "--out", dir + "/s1"});
  EXPECT_TRUE(std::filesystem::exists(dir + "/s0/partial.json"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/s0/compare.json"));
  const testing::CliResult merge =
      testing::RunCli({"merge", dir + "/s1", dir + "/s0/partial.json", "--out", dir + "/merged"});
  ASSERT_EQ(merge.exit_code, 0) << merge.err;
  EXPECT_EQ(WithoutTimes(testing::ReadFile(dir + "/merged/compare.json")),
            WithoutTimes(testing::ReadFile(dir + "/whole/compare.json")));
  EXPECT_THAT(testing::ReadFile(dir + "/merged/compare.md"), HasSubstr("Merged from 2 shards"));
  // A shard of another comparison is refused, naming it.
  run({"--shard", "1/2", "--out", dir + "/other"}, "6");
  const std::string out = dir + "/refused";
  testing::ExpectOneLineErrorsAndNoOutput(
      {"merge", "--out", out},
      {{{dir + "/s0", dir + "/other"}, "other scenes"},
       {{dir + "/s0"}, "shard 1/2 is missing"},
       {{dir + "/s0", dir + "/whole/compare.json"}, "not a partial result"}},
      out);
  testing::ExpectOneLineErrorsAndNoOutput({"compare", "--out", out},
                                          {{{"--generated", "1", "--predictors", "none",
                                             "--shard", "2/2"},
                                            "--shard '2/2'"}},
                                          out);
}

TEST(CompareCommandTest, WritesTablesAndPlotsAndRefusesBadFlags) {
  const std::string dir = occplan::testing::TempDir() + "/compare";
  const testing::CliResult run =
      testing::RunCli({"compare", "--generated", "1", "--seed", "5", "--predictors", "none",
                       "--duration", "0.4", "--out", dir});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const char* file : {"compare.json", "compare.csv", "compare.md", "load_hypotheses.png",
                           "load_collision_objects.png", "load_planning_ms.png",
                           "collision_vs_progress.png"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + file)) << file;
  EXPECT_THAT(testing::ReadFile(dir + "/compare.md"), HasSubstr("occplan compare --generated 1"));
  // With reactive agents the command line says so, and compare.json records it.
  const std::string reactive = occplan::testing::TempDir() + "/compare-reactive";
  const testing::CliResult run_reactive =
      testing::RunCli({"compare", "--generated", "1", "--seed", "5", "--predictors", "none",
                       "--duration", "0.4", "--agents", "reactive", "--out", reactive});
  ASSERT_EQ(run_reactive.exit_code, 0) << run_reactive.err;
  EXPECT_THAT(testing::ReadFile(reactive + "/compare.md"), HasSubstr("--agents reactive"));
  EXPECT_EQ(nlohmann::json::parse(testing::ReadFile(reactive + "/compare.json"))["agents"],
            "reactive");
  const std::string bad = occplan::testing::TempDir() + "/compare-bad";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--predictors", "none"}, "nothing to compare"},
      {{"--generated", "1", "--predictors", "none,crystal-ball"}, "crystal-ball"},
      {{"--generated", "1", "--predictors", "none", "--threads", "0"}, "--threads"},
      {{"--generated", "1", "--predictors", "none", "--occlusion-level", "-1"}, "--occlusion-level"},
      {{"--generated", "1", "--predictors", "matchinformer", "--models", "/nonexistent"},
       "/nonexistent/matchinformer-small.pt"},
      {{"--scenarios", "/nonexistent/dir", "--predictors", "none"}, "/nonexistent/dir"},
      {{"--generated", "1", "--predictors", "none", "--agents", "bumper-cars"}, "--agents"},
  };
  testing::ExpectOneLineErrorsAndNoOutput({"compare", "--out", bad}, cases, bad);
}

}  // namespace
}  // namespace occplan::sim
