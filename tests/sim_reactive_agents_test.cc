// Reactive agents: unhindered agents replay their log exactly, blocked ones brake and wait
// without touching what blocks them, held-up traffic holds up the agents behind it, an agent
// that cannot see the ego does not yield to it, and the closed loop with reactive agents.
#include "occplan/sim/reactive_agents.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "occplan/sim/closed_loop.h"
#include "test_utils.h"

namespace occplan::sim {
namespace {

/// A vehicle driving along +x on y = 0 at `speed` m/s, at x = x0 at step 0.
Track StraightCar(std::int64_t id, double x0, double speed, int steps = kWomdNumSteps) {
  Track t;
  t.id = id;
  t.type = AgentType::kVehicle;
  for (int k = 0; k < steps; ++k)
    t.states.push_back(testing::MakeState(x0 + speed * 0.1 * k, 0.0, 0.0, 4.5, 1.9, speed, 0.0));
  return t;
}

/// A scene of the given agents (the ego's track is the test helper's: at the origin, at rest).
Scene SceneOf(const std::vector<Track>& agents, const std::vector<MapFeature>& features = {}) {
  SceneData d = testing::MakeSceneData({});
  for (const Track& t : agents) d.tracks.push_back(t);
  for (const MapFeature& f : features) d.map_features.push_back(f);
  return Scene(std::move(d));
}

/// Index of the track with `id`.
int IndexOf(const Scene& scene, std::int64_t id) {
  for (int i = 0; i < static_cast<int>(scene.tracks().size()); ++i)
    if (scene.track(i).id == id) return i;
  return -1;
}

TEST(ReactiveAgentsTest, UnhinderedAgentsReplayTheirLogExactly) {
  // A car 20 m ahead of the ego, driving away; the ego stands far behind it.
  const Scene scene = SceneOf({StraightCar(5, 20.0 - 10.0 * 1.0, 10.0)});
  ReactiveAgents agents(scene, ReactiveAgentOptions{});
  const int car = IndexOf(scene, 5);
  const OrientedBox ego{{0, 0}, 0.0, 4.5, 1.9};
  for (int k = scene.current_index() + 1; k < scene.num_steps(); ++k) {
    agents.Advance(ego, {0, 0});
    ASSERT_EQ(agents.step(), k);
    EXPECT_TRUE(agents.StateNow(car) == scene.track(car).states[k]) << k;
    EXPECT_EQ(agents.DelayS(car), 0.0);
  }
  EXPECT_EQ(agents.max_delay_s(), 0.0);
  EXPECT_THROW(agents.Advance(ego, {0, 0}), std::out_of_range);  // Past the log's end.
}

TEST(ReactiveAgentsTest, ACarStopsBehindAnEgoStandingInItsLane) {
  // The car comes from 40 m behind the standing ego at 10 m/s: its log drives through it.
  const Scene scene = SceneOf({StraightCar(5, -40.0 - 10.0 * 1.0, 10.0)});
  const int car = IndexOf(scene, 5);
  const OrientedBox ego{{0, 0}, 0.0, 4.5, 1.9};
  bool logged_overlap = false;
  for (int k = scene.current_index(); k < scene.num_steps(); ++k)
    logged_overlap = logged_overlap || BoxesOverlap(ego, scene.track(car).states[k].box());
  ASSERT_TRUE(logged_overlap);  // In replay it runs into the ego.

  ReactiveAgents agents(scene, ReactiveAgentOptions{});
  double least_gap = 1e9;
  while (agents.step() + 1 < scene.num_steps()) {
    agents.Advance(ego, {0, 0});
    const AgentState& s = agents.StateNow(car);
    ASSERT_TRUE(s.valid);
    EXPECT_FALSE(BoxesOverlap(ego, s.box())) << agents.step();
    EXPECT_NEAR(s.y, 0.0, 1e-9);  // On its path.
    least_gap = std::min(least_gap, BoxDistance(ego, s.box()));
  }
  // It waits behind the ego, at rest, a little over a metre from its bumper.
  const AgentState& last = agents.StateNow(car);
  EXPECT_LT(std::hypot(last.vx, last.vy), 0.1);
  EXPECT_GT(least_gap, 0.5);
  EXPECT_LT(least_gap, 4.0);
  EXPECT_GT(agents.DelayS(car), 3.0);
  EXPECT_EQ(agents.max_delay_s(), agents.DelayS(car));
}

TEST(ReactiveAgentsTest, HeldUpTrafficHoldsUpTheAgentsBehindIt) {
  // Two cars in one lane, 15 m apart at 10 m/s, towards the standing ego.
  const Scene scene =
      SceneOf({StraightCar(5, -30.0 - 10.0, 10.0), StraightCar(6, -45.0 - 10.0, 10.0)});
  const int lead = IndexOf(scene, 5), follower = IndexOf(scene, 6);
  const OrientedBox ego{{0, 0}, 0.0, 4.5, 1.9};
  ReactiveAgents agents(scene, ReactiveAgentOptions{});
  while (agents.step() + 1 < scene.num_steps()) {
    agents.Advance(ego, {0, 0});
    EXPECT_FALSE(BoxesOverlap(ego, agents.StateNow(lead).box())) << agents.step();
    EXPECT_FALSE(BoxesOverlap(agents.StateNow(lead).box(), agents.StateNow(follower).box()))
        << agents.step();
  }
  EXPECT_GT(agents.DelayS(follower), 2.0);
  EXPECT_LT(agents.StateNow(follower).x, agents.StateNow(lead).x - 4.5);
}

TEST(ReactiveAgentsTest, AnAgentThatCannotSeeTheEgoDoesNotYieldToIt) {
  // The car drives +x on y = 0 to the corner at the origin, then turns north up x = 0; the
  // ego stands on the north leg at (0, 15). A building fills the inside of the corner.
  Track car;
  car.id = 5;
  car.type = AgentType::kVehicle;
  for (int k = 0; k < kWomdNumSteps; ++k) {
    const double s = -40.0 + 8.0 * 0.1 * k;  // Arc length from the corner [m].
    car.states.push_back(s < 0 ? testing::MakeState(s, 0.0, 0.0, 4.5, 1.9, 8.0, 0.0)
                               : testing::MakeState(0.0, s, M_PI_2, 4.5, 1.9, 0.0, 8.0));
  }
  MapFeature building;
  building.id = 900;
  building.type = MapFeatureType::kStaticObstacle;
  building.points = {{-30, 3}, {-3, 3}, {-3, 40}, {-30, 40}};
  SceneData d = testing::MakeSceneData({});
  d.tracks[0].states.assign(d.timestamps_s.size(), testing::MakeState(0, 15, M_PI_2));
  d.tracks.push_back(car);
  d.map_features.push_back(building);
  const Scene scene(std::move(d));
  const int i = IndexOf(scene, 5);
  const OrientedBox ego{{0, 15}, M_PI_2, 4.5, 1.9};

  ReactiveAgentOptions seeing;
  ReactiveAgentOptions all_seeing;
  all_seeing.yield_only_when_seen = false;
  ReactiveAgents a(scene, seeing), b(scene, all_seeing);
  // 1 s on (the car 23 m before the corner, the ego 38 m ahead along its path: within its
  // 5 s look-ahead and its IDM's braking distance, but behind the building).
  for (int k = 0; k < 10; ++k) {
    a.Advance(ego, {0, 0});
    b.Advance(ego, {0, 0});
  }
  EXPECT_EQ(a.DelayS(i), 0.0);
  EXPECT_TRUE(a.StateNow(i) == scene.track(i).states[a.step()]);
  EXPECT_GT(b.DelayS(i), 0.0);
  // Once past the building it sees the ego and brakes too.
  while (a.step() + 1 < scene.num_steps()) a.Advance(ego, {0, 0});
  EXPECT_GT(a.DelayS(i), 0.0);
}

TEST(ReactiveAgentsTest, SceneNowHasTheDrivenPastAndTheLogContinuedFromEachClock) {
  const Scene scene = SceneOf({StraightCar(5, -40.0 - 10.0, 10.0)});
  const int car = IndexOf(scene, 5);
  const OrientedBox ego{{0, 0}, 0.0, 4.5, 1.9};
  ReactiveAgents agents(scene, ReactiveAgentOptions{});
  std::vector<AgentState> driven;
  for (int k = 0; k < 40; ++k) {
    agents.Advance(ego, {0, 0});
    driven.push_back(agents.StateNow(car));
  }
  const Scene now = agents.SceneNow();
  EXPECT_EQ(now.current_index(), agents.step());
  for (int k = 0; k < 40; ++k)
    EXPECT_TRUE(now.track(car).states[scene.current_index() + 1 + k] == driven[k]) << k;
  // After now: the log from the car's clock on, one logged step per step.
  const double delay_steps = agents.DelayS(car) / 0.1;
  ASSERT_GT(delay_steps, 1.0);
  const int k = agents.step() + 5;
  const double clock = k - delay_steps;
  const int below = static_cast<int>(std::floor(clock));
  const double f = clock - below;
  const double expected_x =
      (1 - f) * scene.track(car).states[below].x + f * scene.track(car).states[below + 1].x;
  EXPECT_NEAR(now.track(car).states[k].x, expected_x, 1e-6);
  // The ego's track is the scene's.
  EXPECT_TRUE(now.ego() == scene.ego());
}

TEST(ReactiveAgentsTest, BadOptionsNameTheField) {
  const Scene scene = SceneOf({StraightCar(5, 0.0, 10.0)});
  ReactiveAgentOptions o;
  o.pedestrian.min_gap_m = 0.0;
  try {
    ReactiveAgents agents(scene, o);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pedestrian.min_gap_m"), std::string::npos) << e.what();
  }
  o = ReactiveAgentOptions{};
  o.lookahead_s = -1.0;
  EXPECT_THROW(ValidateReactiveAgentOptions(o), std::invalid_argument);
  EXPECT_EQ(AgentBehaviourFromName("reactive"), AgentBehaviour::kReactive);
  EXPECT_EQ(AgentBehaviourName(AgentBehaviour::kReplay), "replay");
  EXPECT_THROW(AgentBehaviourFromName("bumper-cars"), std::invalid_argument);
}

// The closed loop: the ego waits before a wall across its road; a car comes up behind it. In
// replay the car runs into the ego's rear; reactive, it stops behind it.
TEST(ReactiveAgentsTest, InTheClosedLoopAFollowerDoesNotRunIntoAWaitingEgo) {
  SceneData d = testing::MakeSceneData({});
  d.tracks.push_back(StraightCar(5, -40.0 - 10.0, 10.0));
  MapFeature wall;
  wall.id = 900;
  wall.type = MapFeatureType::kStaticObstacle;
  wall.points = {{6, -30}, {7, -30}, {7, 30}, {6, 30}};
  d.map_features.push_back(wall);
  PlanningGoal goal;
  goal.position = {100, 0};
  goal.route = {{-10, 0}, {100, 0}};
  d.goal = goal;
  const Scene scene(std::move(d));
  SimulationOptions options;
  options.cycle.predictor = "none";
  options.duration_s = 6.0;
  const EpisodeResult replay = SimulateEpisode(scene, options);
  ASSERT_TRUE(replay.collision);
  EXPECT_EQ(replay.collision_agent_id, 5);
  EXPECT_EQ(replay.collision_ego_face, "rear");
  EXPECT_EQ(replay.max_agent_delay_s, 0.0);
  EXPECT_TRUE(replay.driven_tracks.empty());

  options.agents = AgentBehaviour::kReactive;
  const EpisodeResult reactive = SimulateEpisode(scene, options);
  EXPECT_FALSE(reactive.collision);
  EXPECT_GT(reactive.min_distance_m, 0.3);
  EXPECT_GT(reactive.max_agent_delay_s, 1.0);
  EXPECT_EQ(reactive.agents, AgentBehaviour::kReactive);
  ASSERT_EQ(reactive.driven_tracks.size(), scene.tracks().size());
  const Scene driven = DrivenScene(scene, reactive);
  EXPECT_TRUE(driven.ego() == scene.ego());
  const nlohmann::json j = nlohmann::json::parse(EpisodeToJson(reactive));
  EXPECT_EQ(j["agents"], "reactive");
  EXPECT_DOUBLE_EQ(j["max_agent_delay_s"].get<double>(), reactive.max_agent_delay_s);
}

}  // namespace
}  // namespace occplan::sim
