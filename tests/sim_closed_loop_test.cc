// The closed loop: box distance, the scene a cycle sees, episode figures, determinism, the
// problem occlusion poses without prediction, and `occplan simulate`.
#include "occplan/sim/closed_loop.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "occplan/scenario/io.h"
#include "occplan/scenario/layout.h"
#include "test_utils.h"

namespace occplan::sim {
namespace {

using ::testing::HasSubstr;

Scene ScenarioScene(const std::string& name) {
  return CompileScenario(
      LoadScenarioSpecYaml(std::string(OCCPLAN_SOURCE_DIR) + "/scenarios/" + name + ".yaml"));
}

/// The ego on a straight road at 8 m/s, a parked car 3 m to the side of its lane 30 m ahead,
/// the goal 200 m ahead.
Scene StraightRoad() {
  SceneData d = testing::MakeSceneData({});
  for (AgentState& s : d.tracks[0].states) s = testing::MakeState(0, 0, 0, 4.5, 1.9, 8.0, 0);
  Track parked;
  parked.id = 7;
  parked.type = AgentType::kVehicle;
  parked.states.assign(d.timestamps_s.size(), testing::MakeState(30, 4.0, 0, 4.5, 1.9, 0, 0));
  d.tracks.push_back(parked);
  PlanningGoal goal;
  goal.position = {200, 0};
  goal.desired_speed_mps = 8.0;
  goal.route = {{-10, 0}, {200, 0}};
  d.goal = goal;
  return Scene(std::move(d));
}

TEST(BoxDistanceTest, KnownValues) {
  const OrientedBox a{{0, 0}, 0.0, 2.0, 2.0};
  EXPECT_DOUBLE_EQ(BoxDistance(a, {{5, 0}, 0.0, 2.0, 2.0}), 3.0);
  EXPECT_DOUBLE_EQ(BoxDistance(a, {{0, 4}, 0.0, 2.0, 2.0}), 2.0);
  EXPECT_NEAR(BoxDistance(a, {{4, 4}, 0.0, 2.0, 2.0}), std::sqrt(8.0), 1e-12);  // corner to corner
  EXPECT_EQ(BoxDistance(a, {{1.5, 0}, 0.3, 2.0, 2.0}), 0.0);                    // overlapping
  // A box turned by 45° whose corner points at a's side: distance from that corner.
  EXPECT_NEAR(BoxDistance(a, {{3.0, 0}, M_PI / 4, 2.0, 2.0}), 2.0 - std::sqrt(2.0), 1e-12);
}

TEST(QuantileTest, InterpolatesBetweenOrderStatistics) {
  EXPECT_DOUBLE_EQ(Quantile({4, 1, 3, 2}, 0.5), 2.5);
  std::vector<double> twenty;
  for (int i = 1; i <= 20; ++i) twenty.push_back(i);
  EXPECT_DOUBLE_EQ(Quantile(twenty, 0.95), 19.05);
  EXPECT_DOUBLE_EQ(Quantile(twenty, 1.0), 20.0);
  EXPECT_DOUBLE_EQ(Quantile({7}, 0.95), 7.0);
  EXPECT_EQ(Quantile({}, 0.5), 0.0);
}

TEST(SceneAtStepTest, ReplacesTheEgoAndHidesItsFuture) {
  const Scene scene = StraightRoad();
  const int step = scene.current_index() + 5;
  std::vector<AgentState> ego(step + 1, testing::MakeState(1.0, 2.0, 0.1, 4.5, 1.9, 3.0, 0));
  const Scene at = SceneAtStep(scene, step, ego);
  EXPECT_EQ(at.current_index(), step);
  EXPECT_DOUBLE_EQ(at.ego().states[step].x, 1.0);
  EXPECT_DOUBLE_EQ(at.ego().states[step].y, 2.0);
  for (int k = step + 1; k < at.num_steps(); ++k) EXPECT_FALSE(at.ego().states[k].valid) << k;
  // The other agents keep their logged tracks.
  EXPECT_EQ(at.track(1).states, scene.track(1).states);
  EXPECT_THROW(SceneAtStep(scene, step, std::vector<AgentState>(step, ego[0])),
               std::invalid_argument);
  EXPECT_THROW(SceneAtStep(scene, scene.num_steps(), ego), std::invalid_argument);
}

TEST(SimulationTest, BadOptionsNameTheField) {
  const Scene scene = StraightRoad();
  SimulationOptions options;
  options.cycle.predictor = "none";
  options.replan_every_s = 0.15;
  try {
    SimulateEpisode(scene, options);
    ADD_FAILURE() << "0.15 s accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("replan_every_s"));
  }
  options.replan_every_s = 5.0;  // beyond the 4 s horizon
  EXPECT_THROW(SimulateEpisode(scene, options), std::invalid_argument);
  options.replan_every_s = 0.2;
  options.cycle.predictor = "crystal-ball";
  EXPECT_THROW(SimulateEpisode(scene, options), std::invalid_argument);
}

TEST(SimulationTest, FreeRoadFiguresAreConsistent) {
  const Scene scene = StraightRoad();
  SimulationOptions options;
  options.cycle.predictor = "none";
  options.duration_s = 4.0;
  const EpisodeResult r = SimulateEpisode(scene, options);
  EXPECT_FALSE(r.collision);
  EXPECT_EQ(r.end_reason, "duration");
  EXPECT_NEAR(r.duration_s, 4.0, 1e-9);
  ASSERT_EQ(r.trajectory.states.size(), 41u);
  ASSERT_EQ(r.cycles.size(), 20u);  // every 0.2 s
  EXPECT_EQ(r.cycles[3].step, scene.current_index() + 6);
  // About 8 m/s held for 4 s.
  EXPECT_GT(r.progress_m, 0.8 * 32.0);
  EXPECT_LT(r.progress_m, 1.2 * 32.0);
  EXPECT_NEAR(r.mean_speed_mps, r.progress_m / r.duration_s, 0.5);
  // The parked car: 4 m beside the lane centre, widths 1.9 → 2.1 m between the boxes at best.
  EXPECT_GT(r.min_distance_m, 1.0);
  EXPECT_LE(r.min_distance_m, 2.1 + 1e-9);
  EXPECT_EQ(r.min_distance_agent_id, 7);
  EXPECT_LT(r.time_to_goal_s, 0.0);  // 200 m away
  EXPECT_GE(r.planning_ms_p95, r.planning_ms_median);
  EXPECT_GE(r.planning_ms_max, r.planning_ms_p95);
  // The driven trajectory keeps the bounds and the dynamics.
  EXPECT_THAT(planners::CheckTrajectory(r.trajectory, options.cycle.planner.sampler.limits),
              ::testing::IsEmpty());
  const nlohmann::json j = nlohmann::json::parse(EpisodeToJson(r));
  for (const char* key :
       {"collision", "collision_time_s", "collision_agent_id", "collision_ego_speed_mps",
        "collision_agent_speed_mps", "collision_ego_face", "min_distance_m", "progress_m",
        "time_to_goal_s", "mean_speed_mps", "max_deceleration_mps2", "max_jerk_mps3",
        "planning_ms", "fallback_rate", "agents", "max_agent_delay_s", "trajectory", "cycles"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["cycles"].size(), 20u);
  EXPECT_TRUE(j["cycles"][0]["load"].contains("collision_objects"));
}

TEST(SimulationTest, EpisodesAreReproducible) {
  const Scene scene = ScenarioScene("pedestrian-between-parked-cars");
  SimulationOptions options;
  options.cycle.predictor = "oracle";
  options.duration_s = 3.0;
  const EpisodeResult a = SimulateEpisode(scene, options);
  const EpisodeResult b = SimulateEpisode(scene, options);
  ASSERT_EQ(a.trajectory.states.size(), b.trajectory.states.size());
  for (std::size_t k = 0; k < a.trajectory.states.size(); ++k) {
    EXPECT_EQ(a.trajectory.states[k].x_m, b.trajectory.states[k].x_m) << k;
    EXPECT_EQ(a.trajectory.states[k].speed_mps, b.trajectory.states[k].speed_mps) << k;
  }
  EXPECT_EQ(a.min_distance_m, b.min_distance_m);
}

// The problem occlusion poses: planning only around what it sees, the ego hits the pedestrian
// who steps out from behind the construction wall; knowing the hidden agents, it does not.
TEST(SimulationTest, WithoutPredictionTheEgoHitsTheHiddenPedestrian) {
  const Scene scene = ScenarioScene("pedestrian-behind-construction-wall");
  SimulationOptions options;
  options.cycle.predictor = "none";
  const EpisodeResult blind = SimulateEpisode(scene, options);
  EXPECT_TRUE(blind.collision);
  EXPECT_EQ(blind.collision_agent_type, "pedestrian");
  EXPECT_EQ(blind.end_reason, "collision");
  EXPECT_EQ(blind.min_distance_m, 0.0);
  // The ego drove into the pedestrian: the speeds are the driven state's and the log's at the
  // collision step, and the contact is not at the ego's rear.
  const auto step = static_cast<std::size_t>(std::lround(blind.collision_time_s / 0.1));
  ASSERT_LT(step, blind.trajectory.states.size());
  EXPECT_EQ(blind.collision_ego_speed_mps, blind.trajectory.states[step].speed_mps);
  EXPECT_GT(blind.collision_ego_speed_mps, 1.0);
  const Track* pedestrian = nullptr;
  for (const Track& t : scene.tracks())
    if (t.id == blind.collision_agent_id) pedestrian = &t;
  ASSERT_NE(pedestrian, nullptr);
  const AgentState& at = pedestrian->states[scene.current_index() + step];
  EXPECT_DOUBLE_EQ(blind.collision_agent_speed_mps, std::hypot(at.vx, at.vy));
  EXPECT_THAT(blind.collision_ego_face, ::testing::AnyOf("front", "side"));
  options.cycle.predictor = "oracle";
  const EpisodeResult knowing = SimulateEpisode(scene, options);
  EXPECT_FALSE(knowing.collision);
  EXPECT_GT(knowing.min_distance_m, 0.0);
}

TEST(SimulationTest, CollisionFaceIsTheEgosFaceNearestTheAgent) {
  // A 4.5 × 1.9 m ego at the origin heading +x, and agents touching it from each side.
  const OrientedBox ego{{0, 0}, 0.0, 4.5, 1.9};
  EXPECT_EQ(CollisionFace(ego, {{3.0, 0.3}, M_PI_2, 4.5, 1.8}), "front");  // crossing the bumper
  EXPECT_EQ(CollisionFace(ego, {{-4.3, 0.1}, 0.05, 4.5, 1.9}), "rear");    // closing from behind
  EXPECT_EQ(CollisionFace(ego, {{0.5, 1.7}, 0.0, 4.5, 1.9}), "side");      // alongside, left
  EXPECT_EQ(CollisionFace(ego, {{-0.5, -1.1}, 0.0, 0.6, 0.6}), "side");    // pedestrian, right
  // The same in a turned frame: the ego heading +y, a car crossing ahead, a car behind.
  const OrientedBox north{{10, 5}, M_PI_2, 4.5, 1.9};
  EXPECT_EQ(CollisionFace(north, {{10.2, 8.0}, 0.0, 4.5, 1.8}), "front");
  EXPECT_EQ(CollisionFace(north, {{10.0, 0.8}, M_PI_2, 4.5, 1.9}), "rear");
  // Each of these touches the ego (a collision), and none is deep inside it.
  for (const OrientedBox& agent :
       {OrientedBox{{3.0, 0.3}, M_PI_2, 4.5, 1.8}, OrientedBox{{-4.3, 0.1}, 0.05, 4.5, 1.9},
        OrientedBox{{0.5, 1.7}, 0.0, 4.5, 1.9}, OrientedBox{{-0.5, -1.1}, 0.0, 0.6, 0.6}})
    EXPECT_TRUE(BoxesOverlap(ego, agent));
}

TEST(ExpectationsTest, BrokenOnesAreNamedAndOthersPass) {
  EpisodeResult r;
  r.predictor = "matchinformer";
  r.progress_m = 18.7;
  r.min_distance_m = 0.2;
  ExpectationsSpec e;
  e.min_progress_m = 20.0;
  EXPECT_EQ(CheckExpectations(e, r), std::vector<std::string>{"progress 18.7 m < 20 m"});
  e.min_progress_m = 10.0;
  EXPECT_TRUE(CheckExpectations(e, r).empty());
  r.collision = true;
  r.collision_agent_type = "pedestrian";
  r.collision_agent_id = 10;
  r.collision_time_s = 3.5;
  e.min_clearance_m = 0.5;
  e.max_time_to_goal_s = 9.0;
  EXPECT_EQ(CheckExpectations(e, r),
            (std::vector<std::string>{"collision with pedestrian 10 at 3.5 s",
                                      "goal not reached within 9 s", "min distance 0.2 m < 0.5 m"}));
  e.no_collision = false;
  r.time_to_goal_s = 8.0;
  r.min_distance_m = 0.6;
  EXPECT_TRUE(CheckExpectations(e, r).empty());
  // Expectations for other predictors do not apply.
  e.no_collision = true;
  e.predictors = {"oracle"};
  EXPECT_TRUE(CheckExpectations(e, r).empty());
}

TEST(SimulateCommandTest, WritesTheEpisodePictureAndFrames) {
  const std::string dir = occplan::testing::TempDir() + "/simulate";
  const std::string out = dir + "/episode.json", picture = dir + "/episode.png",
                    frames = dir + "/frames";
  std::filesystem::create_directories(dir);
  const testing::CliResult run = testing::RunCli(
      {"simulate", "generated:straight:3", "--predictor", "worst-case", "--duration", "1",
       "--out", out, "--picture", picture, "--frames", frames});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(testing::ReadFile(out));
  EXPECT_EQ(j["predictor"], "worst-case");
  EXPECT_EQ(j["cycles"].size(), 5u);
  EXPECT_TRUE(std::filesystem::exists(picture));
  for (int i = 0; i < 5; ++i)
    EXPECT_TRUE(std::filesystem::exists(frames + "/frame_00" + std::to_string(i) + ".png")) << i;
  EXPECT_THAT(testing::ReadFile(frames + "/index.html"), HasSubstr("frame_004.png"));
  EXPECT_THAT(run.out, HasSubstr("re-plans"));
}

TEST(SimulateCommandTest, ReactiveAgentsAreRecordedAndDrawn) {
  const std::string dir = occplan::testing::TempDir() + "/simulate-reactive";
  std::filesystem::create_directories(dir);
  const std::string out = dir + "/episode.json", picture = dir + "/episode.png",
                    frames = dir + "/frames";
  const testing::CliResult run = testing::RunCli(
      {"simulate", "generated:straight:3", "--predictor", "none", "--duration", "1", "--agents",
       "reactive", "--out", out, "--picture", picture, "--frames", frames});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(testing::ReadFile(out));
  EXPECT_EQ(j["agents"], "reactive");
  EXPECT_GE(j["max_agent_delay_s"].get<double>(), 0.0);
  EXPECT_TRUE(std::filesystem::exists(picture));
  EXPECT_TRUE(std::filesystem::exists(frames + "/frame_004.png"));
  EXPECT_THAT(run.out, HasSubstr("reactive agents: the most any agent fell behind its log"));
}

TEST(SimulateCommandTest, BadFlagsGiveOneLineErrorsAndNoOutput) {
  const std::string out = occplan::testing::TempDir() + "/simulate-bad.json";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--predictor", "crystal-ball"}, "crystal-ball"},
      {{"--predictor", "sceneinformer"}, "--model"},
      {{"--predictor", "none", "--replan-every", "0"}, "--replan-every"},
      {{"--predictor", "none", "--replan-every", "0.15"}, "replan_every_s"},
      {{"--predictor", "none", "--duration", "-1"}, "--duration"},
      {{"--predictor", "none", "--occlusion-level", "2"}, "--occlusion-level"},
      {{"--predictor", "none", "--agents", "bumper-cars"}, "--agents"},
  };
  testing::ExpectOneLineErrorsAndNoOutput({"simulate", "generated:straight:3", "--out", out}, cases, out);
}

}  // namespace
}  // namespace occplan::sim
