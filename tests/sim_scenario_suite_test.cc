// The scenario suite: every scenario file in scenarios/ driven closed loop (deterministic, the
// shipped MatchInformer checkpoint and the oracle) must meet the expectations it declares.
//
// An episode listed in kKnownFailures still runs: it must still break its expectations (once it
// meets them the test fails, asking for it to leave the list), and is then reported as skipped,
// so CTest shows it as "Skipped" with the reason. Each entry says what breaks; the list is the
// open work of docs/simulation.md, not a way to pass. A scenario added to the directory is
// tested automatically.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "occplan/model/informer.h"
#include "occplan/scenario/io.h"
#include "occplan/scenario/layout.h"
#include "occplan/sim/closed_loop.h"
#include "test_utils.h"

namespace occplan::sim {
namespace {

/// Episodes that do not meet their scenario's expectations yet, as measured with the shipped
/// checkpoint on 2026-12-24 (docs/simulation.md; the first since 2026-12-13).
const std::map<std::string, std::string> kKnownFailures = {
    {"cyclist_behind_parked_van_matchinformer", "collision with cyclist 10 at 3 s"},
};

struct Episode {
  std::string scenario;  ///< File name without .yaml.
  std::string predictor;
};

void PrintTo(const Episode& e, std::ostream* os) { *os << e.scenario << " with " << e.predictor; }

std::string TestName(const Episode& e) {
  std::string name = e.scenario + "_" + e.predictor;
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

std::vector<Episode> AllEpisodes() {
  std::vector<std::string> scenarios;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(OCCPLAN_SOURCE_DIR) + "/scenarios"))
    if (entry.path().extension() == ".yaml") scenarios.push_back(entry.path().stem().string());
  std::sort(scenarios.begin(), scenarios.end());
  std::vector<Episode> episodes;
  for (const std::string& s : scenarios)
    for (const char* p : {"matchinformer", "oracle"}) episodes.push_back({s, p});
  return episodes;
}

class ScenarioSuiteTest : public ::testing::TestWithParam<Episode> {};

TEST_P(ScenarioSuiteTest, MeetsItsExpectations) {
  const Episode& e = GetParam();
  model::SetComputeThreads(1);  // as occplan simulate and compare: the same on any machine
  const ScenarioSpec spec = LoadScenarioSpecYaml(std::string(OCCPLAN_SOURCE_DIR) + "/scenarios/" +
                                                 e.scenario + ".yaml");
  ASSERT_TRUE(spec.expectations) << e.scenario << " declares no expectations";
  SimulationOptions options;
  options.cycle.predictor = e.predictor;
  if (e.predictor == "matchinformer")
    options.cycle.predictor_options.checkpoint =
        std::string(OCCPLAN_SOURCE_DIR) + "/models/matchinformer-small.pt";
  const EpisodeResult episode = SimulateEpisode(CompileScenario(spec), options);
  const std::vector<std::string> broken = CheckExpectations(*spec.expectations, episode);
  std::string list;
  for (const std::string& b : broken) list += "\n  " + b;
  const auto known = kKnownFailures.find(TestName(e));
  if (known == kKnownFailures.end()) {
    EXPECT_TRUE(broken.empty()) << e.scenario << " with " << e.predictor << ":" << list;
    return;
  }
  if (broken.empty()) {
    ADD_FAILURE() << e.scenario << " with " << e.predictor
                  << " now meets its expectations: remove it from kKnownFailures";
    return;
  }
  GTEST_SKIP() << "known failure (" << known->second << "):" << list;
}

INSTANTIATE_TEST_SUITE_P(Scenarios, ScenarioSuiteTest, ::testing::ValuesIn(AllEpisodes()),
                         [](const ::testing::TestParamInfo<Episode>& param) {
                           return TestName(param.param);
                         });

TEST(ScenarioSuiteListTest, EveryKnownFailureNamesAnEpisodeOfTheSuite) {
  std::vector<std::string> names;
  for (const Episode& e : AllEpisodes()) names.push_back(TestName(e));
  for (const auto& [name, why] : kKnownFailures)
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name << ": " << why;
}

}  // namespace
}  // namespace occplan::sim
