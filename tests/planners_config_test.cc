// PlannerConfig: YAML reading, writing and its errors.
#include "occplan/planners/planner_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace occplan::planners {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::string& yaml) {
  try {
    ParsePlannerConfigYaml(yaml, "planner.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(PlannerConfigTest, AnEmptyFileIsTheDefaults) {
  const PlannerConfig config = ParsePlannerConfigYaml("", "empty.yaml");
  EXPECT_EQ(PlannerConfigToYaml(config), PlannerConfigToYaml(PlannerConfig{}));
  EXPECT_EQ(config.planner.deadline_ms, PlannerOptions{}.deadline_ms);
}

TEST(PlannerConfigTest, ReadsNestedSectionsAndLeavesTheRestAtDefaults) {
  const PlannerConfig config = ParsePlannerConfigYaml(
      "hypotheses:\n"
      "  existence_threshold: 0.6\n"
      "  class_without_class_head: pedestrian\n"
      "worst_case:\n"
      "  max_phantoms: 12\n"
      "planner:\n"
      "  refiner: nlopt\n"
      "  deadline_ms: 80\n"
      "  sampler:\n"
      "    seed: 7\n"
      "    require_stoppable: false\n"
      "    limits:\n"
      "      max_speed_mps: 12.5\n"
      "  refinement:\n"
      "    ipopt_options:\n"
      "      mu_strategy: monotone\n"
      "  world:\n"
      "    time_scale_m_per_s: 5\n",
      "planner.yaml");
  EXPECT_DOUBLE_EQ(config.hypotheses.existence_threshold, 0.6);
  EXPECT_EQ(config.hypotheses.class_without_class_head, AgentType::kPedestrian);
  EXPECT_EQ(config.worst_case.max_phantoms, 12);
  EXPECT_EQ(config.planner.refiner, "nlopt");
  EXPECT_DOUBLE_EQ(config.planner.deadline_ms, 80.0);
  EXPECT_EQ(config.planner.sampler.seed, 7u);
  EXPECT_FALSE(config.planner.sampler.require_stoppable);
  EXPECT_DOUBLE_EQ(config.planner.sampler.limits.max_speed_mps, 12.5);
  ASSERT_EQ(config.planner.refinement.ipopt_options.size(), 1u);
  EXPECT_EQ(config.planner.refinement.ipopt_options[0],
            std::make_pair(std::string("mu_strategy"), std::string("monotone")));
  EXPECT_DOUBLE_EQ(config.planner.world.time_scale_m_per_s, 5.0);
  // Untouched fields keep their defaults.
  EXPECT_DOUBLE_EQ(config.planner.sampler.horizon_s, SamplerOptions{}.horizon_s);
  EXPECT_DOUBLE_EQ(config.hypotheses.vehicle_length_m, HypothesisOptions{}.vehicle_length_m);
}

TEST(PlannerConfigTest, ASpeedLimitBelowTheDefaultCruiseSpeedLoads) {
  // The cycle sets the reference speed (the goal's 8 m/s clamped to the limits); the file does
  // not, so a 5 m/s limit must not be refused for the default reference speed.
  const PlannerConfig config = ParsePlannerConfigYaml(
      "planner:\n  sampler:\n    limits:\n      max_speed_mps: 5\n", "planner.yaml");
  EXPECT_DOUBLE_EQ(config.planner.sampler.limits.max_speed_mps, 5.0);
  EXPECT_DOUBLE_EQ(config.planner.sampler.reference_speed_mps, 5.0);
  // Inverted limits are still refused, naming them.
  EXPECT_THAT(ErrorOf("planner:\n  sampler:\n    limits:\n      min_speed_mps: 6\n"
                      "      max_speed_mps: 5\n"),
              HasSubstr("speed_mps"));
}

TEST(PlannerConfigTest, WritingAndReadingBackGivesTheSameValues) {
  PlannerConfig config;
  config.planner.deadline_ms = 60.0 + 0.1 + 0.2;  // Not a short decimal.
  config.planner.sampler.max_iterations = 123456789012LL;
  config.planner.refinement.ipopt_options = {{"mu_init", "1e-3"}, {"linear_solver", "mumps"}};
  config.hypotheses.class_without_class_head = AgentType::kCyclist;
  config.worst_case.vehicle_speed_mps = 13.9;
  const std::string yaml = PlannerConfigToYaml(config);
  const PlannerConfig back = ParsePlannerConfigYaml(yaml, "written.yaml");
  EXPECT_EQ(PlannerConfigToYaml(back), yaml);
  EXPECT_EQ(back.planner.deadline_ms, 60.0 + 0.1 + 0.2);
  EXPECT_EQ(back.planner.sampler.max_iterations, 123456789012LL);
  EXPECT_EQ(back.planner.refinement.ipopt_options, config.planner.refinement.ipopt_options);
  EXPECT_EQ(back.hypotheses.class_without_class_head, AgentType::kCyclist);
}

TEST(PlannerConfigTest, TheShippedConfigurationIsTheDefaults) {
  const std::string path = std::string(OCCPLAN_SOURCE_DIR) + "/configs/planner.yaml";
  EXPECT_EQ(PlannerConfigToYaml(LoadPlannerConfig(path)), PlannerConfigToYaml(PlannerConfig{}))
      << path << " is out of date: regenerate it from PlannerConfigToYaml(PlannerConfig{})";
}

TEST(PlannerConfigTest, BadFilesGiveOneLineErrorsNamingTheFileLineAndKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"planner:\n  deadline_ms: [1, 2]\n", "planner.yaml:2: planner.deadline_ms: expected a single value"},
      {"planner:\n  deadline_ms: fast\n", "planner.yaml:2: planner.deadline_ms: expected a number, got 'fast'"},
      {"planner:\n  deadline_ms: -5\n", "planner.yaml:2: PlannerOptions.deadline_ms"},
      {"planner:\n  swerve_when_no_stop_is_clear_m: -1\n", "planner.yaml:2: PlannerOptions.swerve_when_no_stop_is_clear_m"},
      {"planner:\n  sampler:\n    horizon: 4\n", "planner.yaml:3: planner.sampler: unknown key 'horizon'"},
      {"planner:\n  sampler:\n    step_s: 0\n", "planner.yaml:3: SamplerOptions.step_s"},
      {"planner:\n  sampler:\n    seed: -1\n", "planner.yaml:3: planner.sampler.seed: -1 is out of range"},
      {"planner:\n  max_agent_discs: 2.5\n", "planner.yaml:2: planner.max_agent_discs: expected an integer"},
      {"planner:\n  sampler:\n    quiet_ompl: yes please\n", "expected true or false"},
      {"planner:\n  refiner: newton\n", "newton"},
      {"planner:\n  deadline_ms: 1\n  deadline_ms: 2\n", "planner.yaml:3: planner.deadline_ms: repeated key (first on line 2)"},
      {"hypotheses:\n  class_without_class_head: dragon\n", "planner.yaml:2: hypotheses.class_without_class_head"},
      {"hypotheses:\n  existence_threshold: 1.5\n", "planner.yaml:2: HypothesisOptions.existence_threshold"},
      {"worst_case: 3\n", "planner.yaml:1: worst_case: expected a mapping"},
      {"- 1\n- 2\n", "planner.yaml:1: the file: expected a mapping"},
      {"planner: {deadline_ms: 1\n", "planner.yaml:2: malformed YAML"},
      {"plannr:\n  deadline_ms: 1\n", "unknown key 'plannr' (known keys: hypotheses, worst_case, planner)"},
      {"planner:\n  refinement:\n    ipopt_options: [a]\n", "planner.refinement.ipopt_options: expected a mapping"},
  };
  for (const auto& [yaml, expected] : cases) {
    SCOPED_TRACE(yaml);
    const std::string error = ErrorOf(yaml);
    EXPECT_THAT(error, HasSubstr(expected));
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
}

TEST(PlannerConfigTest, AMissingFileIsNamed) {
  try {
    LoadPlannerConfig("/nonexistent/planner.yaml");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/planner.yaml"));
  }
}

}  // namespace
}  // namespace occplan::planners
