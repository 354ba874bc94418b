// The hand-written scenarios in scenarios/*.yaml: every file loads, compiles and validates, and
// each one shows the situation it is written for — an agent the ego cannot see at the current
// step that would hit the ego if the ego kept its speed along its route — without a collision in
// the recorded (logged) motion itself.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "occplan/perception/observation.h"
#include "occplan/scenario/io.h"
#include "occplan/scene/geometry.h"
#include "test_utils.h"

namespace occplan {
namespace {
namespace fs = std::filesystem;

using testing::ScenarioFiles;

/// Track indices of agents that move at some step (speed above 0.05 m/s).
bool Moves(const Track& track) {
  for (const AgentState& s : track.states)
    if (s.valid && std::hypot(s.vx, s.vy) > 0.05) return true;
  return false;
}

/// The first step after the current one at which `track` overlaps an ego that keeps driving
/// along its route at its desired speed from where it is at the current step; -1 if never.
int ConstantSpeedConflictStep(const Scene& scene, const Track& track) {
  const PlanningGoal& goal = *scene.goal();
  const ArcLengthPath route(goal.route);
  const AgentState& ego_now = scene.ego().states[scene.current_index()];
  double s_now = 0.0, lateral = 0.0;
  route.Project(ego_now.position(), &s_now, &lateral);
  const double t_now = scene.timestamps_s()[scene.current_index()];
  for (int k = scene.current_index() + 1; k < scene.num_steps(); ++k) {
    const AgentState& other = track.states[k];
    if (!other.valid) continue;
    const double s = s_now + goal.desired_speed_mps * (scene.timestamps_s()[k] - t_now);
    const OrientedBox ego{route.PointAt(s), route.HeadingAt(s), ego_now.length, ego_now.width};
    if (BoxesOverlap(ego, other.box())) return k;
  }
  return -1;
}

TEST(ScenarioFilesTest, ThereAreAtLeastTwelveWithUniqueNames) {
  const std::vector<std::string> files = ScenarioFiles();
  EXPECT_GE(files.size(), 12u);
  std::set<std::string> names;
  for (const std::string& file : files) {
    const ScenarioSpec spec = LoadScenarioSpecYaml(file);
    EXPECT_TRUE(names.insert(spec.name).second)
        << file << ": name '" << spec.name << "' is used twice";
    EXPECT_EQ(spec.name, fs::path(file).stem().string()) << file << ": name and file differ";
  }
}

TEST(ScenarioFilesTest, EveryFileLoadsValidatesAndHasAgentsAndExpectations) {
  for (const std::string& file : ScenarioFiles()) {
    SCOPED_TRACE(file);
    ScenarioSpec spec;
    ASSERT_NO_THROW(spec = LoadScenarioSpecYaml(file));
    EXPECT_FALSE(spec.description.empty());
    EXPECT_EQ(spec.description.find('\n'), std::string::npos) << "description is not one line";
    EXPECT_GE(spec.agents.size(), 1u);
    ASSERT_TRUE(spec.expectations.has_value());
    // The file reads back from its own canonical form.
    EXPECT_TRUE(ParseScenarioSpecYaml(ScenarioSpecToYaml(spec), file) == spec);

    Scene scene = LoadSceneFile(file);
    EXPECT_NO_THROW(Scene::Validate(scene.data()));
    EXPECT_EQ(scene.scenario_id(), spec.name);
    EXPECT_EQ(scene.tracks().size(), spec.agents.size() + 1);
    EXPECT_EQ(scene.ego().id, spec.ego.id);
    ASSERT_TRUE(scene.goal().has_value());
  }
}

TEST(ScenarioFilesTest, RecordedMotionIsFreeOfCollisionsWithTheEgo) {
  for (const std::string& file : ScenarioFiles()) {
    SCOPED_TRACE(file);
    const Scene scene = LoadSceneFile(file);
    for (int k = 0; k < scene.num_steps(); ++k) {
      const OrientedBox ego = scene.ego().states[k].box();
      for (int t = 0; t < static_cast<int>(scene.tracks().size()); ++t) {
        if (t == scene.sdc_index() || !scene.track(t).states[k].valid) continue;
        EXPECT_FALSE(BoxesOverlap(ego, scene.track(t).states[k].box()))
            << "the logged ego touches track " << t << " (id " << scene.track(t).id << ") at step "
            << k;
      }
    }
  }
}

// A scenario with a time limit to the goal tests over-caution: nobody may be in the ego's way.
// Every other scenario must hide, at the current step, a moving agent that would hit an ego
// that does not slow down.
TEST(ScenarioFilesTest, HazardsAreHiddenAtTheCurrentStepAndOnTheEgosWay) {
  ObservationOptions options;
  options.occlusion_level = 1.0;  // every agent occludes
  for (const std::string& file : ScenarioFiles()) {
    SCOPED_TRACE(file);
    const ScenarioSpec spec = LoadScenarioSpecYaml(file);
    const Scene scene = LoadSceneFile(file);
    const Observation obs = Observe(scene, options, 0);
    int hidden_conflicts = 0, conflicts = 0;
    for (int t = 0; t < static_cast<int>(scene.tracks().size()); ++t) {
      if (t == scene.sdc_index() || !Moves(scene.track(t))) continue;
      if (ConstantSpeedConflictStep(scene, scene.track(t)) < 0) continue;
      ++conflicts;
      const bool hidden = std::any_of(obs.hidden_agents.begin(), obs.hidden_agents.end(),
                                      [&](const HiddenAgent& h) { return h.track_index == t; });
      hidden_conflicts += hidden;
    }
    if (spec.expectations->max_time_to_goal_s) {
      EXPECT_EQ(conflicts, 0) << "an over-caution scenario has an agent in the ego's way";
      EXPECT_FALSE(obs.current_shadows.empty()) << "an over-caution scenario needs an occlusion";
    } else {
      EXPECT_GE(hidden_conflicts, 1) << "no hidden agent crosses the ego's way";
    }
  }
}

TEST(ScenarioFilesTest, SeveralHiddenAgentsScenarioHidesSeveral) {
  const Scene scene = LoadSceneFile(testing::SourceDir() + "/scenarios/several-hidden-agents.yaml");
  const Observation obs = Observe(scene, ObservationOptions{}, 0);
  int hidden_movers_in_the_way = 0;
  for (const HiddenAgent& h : obs.hidden_agents) {
    const Track& track = scene.track(h.track_index);
    if (Moves(track) && ConstantSpeedConflictStep(scene, track) >= 0) ++hidden_movers_in_the_way;
  }
  EXPECT_GE(hidden_movers_in_the_way, 3);
}

}  // namespace
}  // namespace occplan
