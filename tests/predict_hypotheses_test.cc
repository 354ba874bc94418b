// The HypothesisSet and the planner-facing predictors: known answers of none, oracle and
// worst-case on hand-built scenes, the floor and threshold rules of HypothesesFromPrediction on a
// hand-built Prediction, the learned wrappers' structure, and the strict JSON round trip.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/model/informer.h"
#include "occplan/perception/observation.h"
#include "occplan/predict/hypotheses.h"
#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/predict/predictor.h"
#include "occplan/scenario/generator.h"
#include "occplan/scenario/layout.h"
#include "test_utils.h"

namespace occplan {
namespace {

using ::testing::HasSubstr;
using testing::MakeSceneData;
using testing::MakeState;
using testing::MakeStaticTrack;

constexpr int kNow = kWomdCurrentIndex;
constexpr double kDt = kWomdStepSeconds;

ObservationOptions Level(double level) {
  ObservationOptions o;
  o.occlusion_level = level;
  return o;
}

/// A track moving at constant velocity (vx, vy) through (x, y) at the current step; the state's
/// velocity fields are set only when `with_velocity`.
Track Moving(std::int64_t id, AgentType type, double x, double y, double vx, double vy,
             bool with_velocity = true, double length = 4.5, double width = 1.9) {
  Track t;
  t.id = id;
  t.type = type;
  const double heading = std::atan2(vy, vx);
  for (int s = 0; s < kWomdNumSteps; ++s) {
    const double dt = (s - kNow) * kDt;
    t.states.push_back(MakeState(x + vx * dt, y + vy * dt, heading, length, width,
                                 with_velocity ? vx : 0.0, with_velocity ? vy : 0.0));
  }
  return t;
}

/// Ego at the origin heading +x; a parked van at (10, 0) hides a pedestrian at (20, 0) walking
/// +y at 1 m/s, whose track ends 20 steps after now; a car at (10, 10) drives +x at 10 m/s.
Scene HiddenPedestrianScene() {
  Track van = MakeStaticTrack(1, AgentType::kVehicle, MakeState(10, 0));
  Track walker = Moving(2, AgentType::kPedestrian, 20, 0, 0.0, 1.0, true, 0.6, 0.6);
  for (int s = kNow + 20; s < kWomdNumSteps; ++s) walker.states[s].valid = false;
  Track car = Moving(3, AgentType::kVehicle, 10, 10, 10.0, 0.0);
  return Scene(MakeSceneData({van, walker, car}));
}

const Hypothesis* FindTrack(const HypothesisSet& set, int track) {
  for (const Hypothesis& h : set.hypotheses)
    if (h.track_index == track) return &h;
  return nullptr;
}

void ExpectWellFormed(const HypothesisSet& set) {
  EXPECT_NO_THROW(ValidateHypothesisSet(set));
  for (const Hypothesis& h : set.hypotheses) {
    ASSERT_FALSE(h.modes.empty());
    double total = 0.0;
    for (const HypothesisMode& m : h.modes) {
      total += m.probability;
      EXPECT_EQ(m.positions.size(), static_cast<std::size_t>(kHypothesisSteps));
      EXPECT_EQ(m.headings.size(), static_cast<std::size_t>(kHypothesisSteps));
    }
    EXPECT_NEAR(total, 1.0, 1e-9);
  }
}

HypothesisSet PredictWith(const std::string& name, const Scene& scene, const Observation& obs,
                          const HypothesisPredictorOptions& options = {}) {
  const auto predictor = MakeHypothesisPredictor(name, options);
  EXPECT_EQ(predictor->name(), name);
  HypothesisSet set = predictor->Predict(scene, obs);
  EXPECT_EQ(set.predictor, name);
  EXPECT_EQ(set.scenario_id, scene.scenario_id());
  EXPECT_EQ(set.current_step, scene.current_index());
  EXPECT_DOUBLE_EQ(set.step_duration_s, 0.1);
  ExpectWellFormed(set);
  return set;
}

// ---------------------------------------------------------------- helpers of the rules

TEST(HypothesisRulesTest, HeadingsFollowDisplacementsAndHoldWhenStill) {
  const std::vector<Vec2> points{{1, 0}, {1, 0}, {1, 1}, {1, 1.005}, {0, 1.005}};
  const std::vector<double> headings = HeadingsFromDisplacements({0, 0}, 2.0, points, 0.01);
  ASSERT_EQ(headings.size(), points.size());
  EXPECT_DOUBLE_EQ(headings[0], 0.0);
  EXPECT_DOUBLE_EQ(headings[1], 0.0);  // no move: the previous heading
  EXPECT_DOUBLE_EQ(headings[2], M_PI_2);
  EXPECT_DOUBLE_EQ(headings[3], M_PI_2);  // 5 mm is below the 1 cm rule
  // Measured from the last turning point (1, 1), not from the 5 mm step before.
  EXPECT_DOUBLE_EQ(headings[4], std::atan2(0.005, -1.0));
  // Never moving at all: the start heading, wrapped.
  EXPECT_EQ(HeadingsFromDisplacements({3, 3}, 3 * M_PI, {{3, 3}}, 0.01), std::vector<double>{M_PI});
}

TEST(HypothesisRulesTest, JitterSmallerThanTheRuleNeverTurnsTheHeading) {
  // A standstill predicted with 4 cm of jitter per step in every direction: each step is longer
  // than 1 cm, but the points never leave the 0.5 m disc around the start.
  std::vector<Vec2> points;
  for (int k = 0; k < 40; ++k) {
    const double angle = 2.1 * k;
    points.push_back({5.0 + 0.04 * std::cos(angle), -4.7 + 0.04 * std::sin(angle)});
  }
  const std::vector<double> headings = HeadingsFromDisplacements({5.0, -4.7}, 0.0, points, 0.5);
  for (double h : headings) EXPECT_DOUBLE_EQ(h, 0.0);
  // The same jitter under a 1 cm rule turns the box every step.
  const std::vector<double> jittery = HeadingsFromDisplacements({5.0, -4.7}, 0.0, points, 0.01);
  EXPECT_GT(*std::max_element(jittery.begin(), jittery.end()), 1.0);
  // A slow drift of 0.2 m per step turns every third step at 0.5 m.
  std::vector<Vec2> drift;
  for (int k = 1; k <= 6; ++k) drift.push_back({0.2 * k, 0.0});
  const std::vector<double> slow = HeadingsFromDisplacements({0, 0}, M_PI_2, drift, 0.5);
  EXPECT_DOUBLE_EQ(slow[0], M_PI_2);
  EXPECT_DOUBLE_EQ(slow[1], M_PI_2);
  EXPECT_DOUBLE_EQ(slow[2], 0.0);  // 0.6 m from the start
  EXPECT_DOUBLE_EQ(slow[4], 0.0);
}

TEST(HypothesisRulesTest, ConstantVelocityModeMovesAtItsSpeed) {
  const HypothesisMode mode = ConstantVelocityMode({1, 2}, 0.3, {10, 0}, HypothesisOptions{});
  EXPECT_EQ(mode.probability, 1.0);
  ASSERT_EQ(mode.positions.size(), 40u);
  EXPECT_NEAR(mode.positions[0].x, 2.0, 1e-12);  // 0.1 s
  EXPECT_NEAR(mode.positions[3].x, 5.0, 1e-12);  // 0.4 s: 4.0 m further
  EXPECT_NEAR(mode.positions[39].x, 41.0, 1e-12);
  for (int k = 0; k < 40; ++k) {
    EXPECT_DOUBLE_EQ(mode.positions[k].y, 2.0);
    EXPECT_DOUBLE_EQ(mode.headings[k], 0.0);
  }
  const HypothesisMode still = ConstantVelocityMode({1, 2}, 0.3, {0, 0}, HypothesisOptions{});
  for (int k = 0; k < 40; ++k) {
    EXPECT_EQ(still.positions[k], (Vec2{1, 2}));
    EXPECT_DOUBLE_EQ(still.headings[k], 0.3);
  }
}

TEST(HypothesisRulesTest, CountsAndOptionValidation) {
  HypothesisSet set;
  Hypothesis a, b;
  a.modes.resize(3);
  b.modes.resize(2);
  b.hidden = true;
  set.hypotheses = {a, b, b};
  EXPECT_EQ(set.HiddenCount(), 2);
  EXPECT_EQ(set.TrajectoryCount(), 7);

  HypothesisOptions options;
  options.existence_threshold = 1.5;
  try {
    ValidateHypothesisOptions(options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("existence_threshold = 1.5"));
  }
  options = {};
  options.pedestrian_width_m = -0.6;
  EXPECT_THROW(ValidateHypothesisOptions(options), std::invalid_argument);
  options = {};
  options.mode_probability_floor = std::nan("");
  EXPECT_THROW(ValidateHypothesisOptions(options), std::invalid_argument);
  WorstCaseOptions worst;
  worst.route_spacing_m = 0.0;
  try {
    ValidateWorstCaseOptions(worst);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("route_spacing_m"));
  }
}

// ---------------------------------------------------------------- none

TEST(NonePredictorTest, ObservedAgentsOnlyAtConstantVelocity) {
  const Scene scene = HiddenPedestrianScene();
  const Observation obs = Observe(scene, Level(1.0), 3);
  ASSERT_EQ(obs.observed_agents, (std::vector<int>{1, 3}));
  ASSERT_EQ(obs.hidden_agents.size(), 1u);

  const HypothesisSet set = PredictWith("none", scene, obs);
  ASSERT_EQ(set.hypotheses.size(), 2u);
  EXPECT_EQ(set.HiddenCount(), 0);
  EXPECT_EQ(set.TrajectoryCount(), 2);
  EXPECT_EQ(set.hypotheses[0].track_index, 1);
  EXPECT_EQ(set.hypotheses[1].track_index, 3);
  const Hypothesis& car = set.hypotheses[1];
  EXPECT_EQ(car.type, AgentType::kVehicle);
  EXPECT_EQ(car.existence_probability, 1.0);
  EXPECT_FALSE(car.hidden);
  EXPECT_EQ(car.position, (Vec2{10, 10}));
  EXPECT_DOUBLE_EQ(car.length_m, 4.5);
  EXPECT_DOUBLE_EQ(car.width_m, 1.9);
  // 10 m/s: 4.0 m further after 0.4 s.
  EXPECT_NEAR(car.modes[0].positions[3].x, 14.0, 1e-9);
  EXPECT_NEAR(car.modes[0].positions[3].y, 10.0, 1e-9);
  const Hypothesis& van = set.hypotheses[0];
  for (const Vec2& p : van.modes[0].positions) EXPECT_EQ(p, (Vec2{10, 0}));
}

TEST(NonePredictorTest, VelocityFromTheLastTwoObservedStatesWhenTheFieldIsZero) {
  // A cyclist whose source gives no velocities, moving at (5, -2) m/s.
  const Scene scene(MakeSceneData(
      {Moving(4, AgentType::kCyclist, 10, 10, 5.0, -2.0, /*with_velocity=*/false, 1.8, 0.6)}));
  const Observation obs = Observe(scene, Level(1.0), 0);
  EXPECT_NEAR(ObservedVelocity(scene, obs, 1).x, 5.0, 1e-9);
  EXPECT_NEAR(ObservedVelocity(scene, obs, 1).y, -2.0, 1e-9);
  const HypothesisSet set = PredictWith("none", scene, obs);
  ASSERT_EQ(set.hypotheses.size(), 1u);
  EXPECT_EQ(set.hypotheses[0].type, AgentType::kCyclist);
  EXPECT_DOUBLE_EQ(set.hypotheses[0].length_m, 1.8);
  EXPECT_NEAR(set.hypotheses[0].modes[0].positions[9].x, 15.0, 1e-9);  // 1 s
  EXPECT_NEAR(set.hypotheses[0].modes[0].positions[9].y, 8.0, 1e-9);
  EXPECT_NEAR(set.hypotheses[0].modes[0].headings[9], std::atan2(-2.0, 5.0), 1e-12);
}

TEST(NonePredictorTest, ObservationOfAnotherSceneIsRejected) {
  const Scene scene = HiddenPedestrianScene();
  const Scene other(MakeSceneData({}));
  const Observation obs = Observe(other, Level(1.0), 0);
  EXPECT_THROW(MakeHypothesisPredictor("none", {})->Predict(scene, obs), std::invalid_argument);
  EXPECT_THROW(MakeHypothesisPredictor("oracle", {})->Predict(scene, obs), std::invalid_argument);
}

// ---------------------------------------------------------------- oracle

TEST(OraclePredictorTest, HiddenAgentsWithTheirTrueFutures) {
  const Scene scene = HiddenPedestrianScene();
  const Observation obs = Observe(scene, Level(1.0), 3);
  const HypothesisSet set = PredictWith("oracle", scene, obs);
  ASSERT_EQ(set.hypotheses.size(), 3u);
  EXPECT_EQ(set.HiddenCount(), 1);

  std::set<int> hidden_tracks, expected;
  for (const Hypothesis& h : set.hypotheses)
    if (h.hidden) hidden_tracks.insert(h.track_index);
  for (const HiddenAgent& h : obs.hidden_agents) expected.insert(h.track_index);
  EXPECT_EQ(hidden_tracks, expected);

  const Hypothesis* walker = FindTrack(set, 2);
  ASSERT_NE(walker, nullptr);
  EXPECT_TRUE(walker->hidden);
  EXPECT_EQ(walker->type, AgentType::kPedestrian);
  EXPECT_EQ(walker->existence_probability, 1.0);
  EXPECT_EQ(walker->position, (Vec2{20, 0}));
  EXPECT_DOUBLE_EQ(walker->length_m, 0.6);
  ASSERT_EQ(walker->modes.size(), 1u);
  const HypothesisMode& future = walker->modes[0];
  // The true position at t = 0.1 s, and the last valid one (step now + 19, 1.9 s) held after.
  EXPECT_NEAR(future.positions[0].x, 20.0, 1e-12);
  EXPECT_NEAR(future.positions[0].y, 0.1, 1e-12);
  EXPECT_NEAR(future.positions[18].y, 1.9, 1e-12);
  for (int k = 19; k < kHypothesisSteps; ++k) {
    EXPECT_EQ(future.positions[k], future.positions[18]) << k;
    EXPECT_DOUBLE_EQ(future.headings[k], M_PI_2) << k;
  }
  // Observed agents: not hidden, their true futures too.
  const Hypothesis* car = FindTrack(set, 3);
  ASSERT_NE(car, nullptr);
  EXPECT_FALSE(car->hidden);
  EXPECT_NEAR(car->modes[0].positions[3].x, 14.0, 1e-12);
}

TEST(OraclePredictorTest, FutureBeyondTheSceneEndHoldsTheLastState) {
  // Only 15 steps: 4 future steps after now, then the scene ends.
  SceneData data = MakeSceneData({}, 15);
  Track walker;
  walker.id = 2;
  walker.type = AgentType::kPedestrian;
  for (int s = 0; s < 15; ++s) walker.states.push_back(MakeState(20, s - 10.0, 0.0, 0.6, 0.6));
  data.tracks.push_back(walker);
  data.tracks.push_back(MakeStaticTrack(1, AgentType::kVehicle, MakeState(10, 0), 15));
  const Scene scene(std::move(data));
  const Observation obs = Observe(scene, Level(1.0), 0);
  ASSERT_EQ(obs.hidden_agents.size(), 1u);
  const HypothesisSet set = PredictWith("oracle", scene, obs);
  const Hypothesis* h = FindTrack(set, 1);
  ASSERT_NE(h, nullptr);
  EXPECT_EQ(h->modes[0].positions[3], (Vec2{20, 4}));
  EXPECT_EQ(h->modes[0].positions[39], (Vec2{20, 4}));
}

// ---------------------------------------------------------------- worst-case

/// Ego at the origin heading +x with a route along y = 0 to x = 60, and a parked van at
/// (10, 5): its shadow lies left of the route, its lower edge the ray through the van's
/// near-right corner (12.25, 4.05).
SceneData VanBesideTheRoute() {
  SceneData data = MakeSceneData({MakeStaticTrack(1, AgentType::kVehicle, MakeState(10, 5))});
  PlanningGoal goal;
  goal.position = {60, 0};
  goal.route = {{0, 0}, {60, 0}};
  data.goal = goal;
  return data;
}

TEST(WorstCasePredictorTest, PhantomsStandOnTheShadowBoundaryFacingTheRoute) {
  const Scene scene(VanBesideTheRoute());
  const Observation obs = Observe(scene, Level(1.0), 0);
  const HypothesisSet set = PredictWith("worst-case", scene, obs);
  ASSERT_GE(set.hypotheses.size(), 1u);
  EXPECT_EQ(set.hypotheses[0].track_index, 1);
  EXPECT_FALSE(set.hypotheses[0].hidden);
  EXPECT_GT(set.HiddenCount(), 0);

  const WorstCaseOptions defaults;
  const OrientedBox van = scene.track(1).states[kNow].box();
  const double slope = 4.05 / 12.25;
  // The point of the shadow edge nearest to the route point (20, 0).
  const Vec2 foot{20.0 / (1 + slope * slope), 20.0 * slope / (1 + slope * slope)};
  bool pedestrian_near_foot = false;
  std::set<AgentType> classes;
  for (const Hypothesis& h : set.hypotheses) {
    if (!h.hidden) continue;
    classes.insert(h.type);
    EXPECT_EQ(h.track_index, -1);
    EXPECT_EQ(h.existence_probability, 1.0);
    ASSERT_EQ(h.modes.size(), 1u);
    // Hidden, but a step toward the route is in sight: the boundary.
    EXPECT_TRUE(obs.IsOccludedNow(h.position));
    // (A phantom can also stand where the way toward the route runs into the van.)
    const Vec2 ahead{h.position.x + 0.1 * std::cos(h.heading),
                     h.position.y + 0.1 * std::sin(h.heading)};
    EXPECT_TRUE(!obs.IsOccludedNow(ahead) || van.Contains(ahead));
    EXPECT_LT(std::sin(h.heading), 0.0);  // toward y = 0
    EXPECT_LE(h.position.y, 20.0);        // within the lateral range of the route
    const double speed = h.type == AgentType::kPedestrian ? defaults.pedestrian_speed_mps
                         : h.type == AgentType::kCyclist  ? defaults.cyclist_speed_mps
                                                          : defaults.vehicle_speed_mps;
    EXPECT_NEAR(Distance(h.modes[0].positions[9], h.position), speed, 1e-9);  // after 1 s
    double length = 0, width = 0;
    DefaultBoxSize(HypothesisOptions{}, h.type, &length, &width);
    EXPECT_EQ(h.length_m, length);
    EXPECT_EQ(h.width_m, width);
    if (h.type == AgentType::kPedestrian && Distance(h.position, foot) < 2.0) {
      pedestrian_near_foot = true;
      // On the shadow edge line y = slope x, to the bisection's precision.
      EXPECT_LT(std::abs(h.position.y - slope * h.position.x) / std::hypot(1.0, slope), 0.05);
    }
  }
  EXPECT_TRUE(pedestrian_near_foot);
  EXPECT_EQ(classes, (std::set<AgentType>{AgentType::kVehicle, AgentType::kPedestrian,
                                          AgentType::kCyclist}));
  // No two phantoms of one class closer than the separation.
  for (std::size_t i = 0; i < set.hypotheses.size(); ++i) {
    for (std::size_t j = i + 1; j < set.hypotheses.size(); ++j) {
      const Hypothesis &a = set.hypotheses[i], &b = set.hypotheses[j];
      if (a.hidden && b.hidden && a.type == b.type) {
        EXPECT_GE(Distance(a.position, b.position), defaults.min_phantom_separation_m);
      }
    }
  }
  // Deterministic.
  EXPECT_EQ(HypothesisSetToJson(set), HypothesisSetToJson(PredictWith("worst-case", scene, obs)));
}

TEST(WorstCasePredictorTest, NoPhantomsWhenNothingIsOccluded) {
  SceneData data = VanBesideTheRoute();
  data.tracks.pop_back();
  const Scene scene(std::move(data));
  const Observation obs = Observe(scene, Level(1.0), 0);
  ASSERT_EQ(obs.num_grid_anchors, 0);
  const HypothesisSet set = PredictWith("worst-case", scene, obs);
  EXPECT_TRUE(set.hypotheses.empty());
}

TEST(WorstCasePredictorTest, VehiclesOnlyNearLanesAndTheCapHolds) {
  SceneData data = VanBesideTheRoute();
  MapFeature lane;  // the ego's lane: 4 m and more from every shadow point
  lane.id = 1;
  lane.type = MapFeatureType::kLaneCenter;
  lane.points = {{-10, 0}, {70, 0}};
  data.map_features.push_back(lane);
  const Scene scene(std::move(data));
  const Observation obs = Observe(scene, Level(1.0), 0);
  const HypothesisSet set = PredictWith("worst-case", scene, obs);
  int pedestrians = 0;
  for (const Hypothesis& h : set.hypotheses) {
    if (!h.hidden) continue;
    EXPECT_NE(h.type, AgentType::kVehicle);
    pedestrians += h.type == AgentType::kPedestrian;
  }
  EXPECT_GT(pedestrians, 0);

  HypothesisPredictorOptions capped;
  capped.worst_case.max_phantoms = 2;
  EXPECT_EQ(PredictWith("worst-case", scene, obs, capped).HiddenCount(), 2);
  capped.worst_case.max_phantoms = 0;
  EXPECT_EQ(PredictWith("worst-case", scene, obs, capped).HiddenCount(), 0);
}

TEST(WorstCasePredictorTest, WithoutARouteTheEgoHeadingIsTheRoute) {
  SceneData data = VanBesideTheRoute();
  data.goal.reset();  // the static ego gives no logged path either
  const Scene scene(std::move(data));
  const std::vector<Vec2> path = EgoReferencePath(scene, 50.0);
  ASSERT_EQ(path.size(), 2u);
  EXPECT_EQ(path[0], (Vec2{0, 0}));
  EXPECT_NEAR(path[1].x, 50.0, 1e-12);
  EXPECT_NEAR(path[1].y, 0.0, 1e-12);
  const Observation obs = Observe(scene, Level(1.0), 0);
  EXPECT_GT(PredictWith("worst-case", scene, obs).HiddenCount(), 0);
}

// ---------------------------------------------------------------- emergence modes

/// A hidden hypothesis of `type` standing still at `at` with heading `heading`.
Hypothesis StandingHidden(AgentType type, const Vec2& at, double heading) {
  Hypothesis h;
  h.type = type;
  h.existence_probability = 0.7;
  h.position = at;
  h.heading = heading;
  h.hidden = true;
  h.track_index = -1;
  DefaultBoxSize(HypothesisOptions{}, type, &h.length_m, &h.width_m);
  HypothesisMode still;
  still.positions.assign(kHypothesisSteps, at);
  still.headings.assign(kHypothesisSteps, heading);
  h.modes = {still};
  return h;
}

TEST(EmergenceModeTest, HiddenAgentsThatCanReachThePathAheadCrossIt) {
  const Scene scene(VanBesideTheRoute());  // route y = 0 from the ego at the origin to x = 60
  HypothesisSet set;
  set.scenario_id = scene.scenario_id();
  set.hypotheses = {
      StandingHidden(AgentType::kPedestrian, {20, 5}, 0.0),        // 0: steps out southwards
      StandingHidden(AgentType::kPedestrian, {1, 5}, 0.0),         // 1: beside the ego
      StandingHidden(AgentType::kVehicle, {30, 10}, -M_PI_2),      // 2: drives across
      StandingHidden(AgentType::kVehicle, {30, 4}, 0.0),           // 3: along the route
      StandingHidden(AgentType::kCyclist, {30, 2}, -0.3),          // 4: merges at 17°
      StandingHidden(AgentType::kPedestrian, {20, 50}, 0.0),       // 5: 50 m away: too far
  };
  Hypothesis observed = StandingHidden(AgentType::kPedestrian, {20, 5}, 0.0);
  observed.hidden = false;
  observed.track_index = 1;
  set.hypotheses.push_back(observed);  // 6: observed: its future is the predictor's
  HypothesisPredictorOptions options;
  EXPECT_DOUBLE_EQ(options.hypotheses.emergence_probability, 0.0);  // off by default
  options.hypotheses.emergence_probability = 0.6;
  const HypothesisSet before = set;
  AddEmergenceModes(scene, options, &set);
  ValidateHypothesisSet(set);

  const Hypothesis& pedestrian = set.hypotheses[0];
  ASSERT_EQ(pedestrian.modes.size(), 2u);
  EXPECT_DOUBLE_EQ(pedestrian.modes[0].probability, 0.6);  // first: the most likely
  EXPECT_DOUBLE_EQ(pedestrian.modes[1].probability, 0.4);
  const double v = options.worst_case.pedestrian_speed_mps;
  for (int k = 0; k < kHypothesisSteps; ++k) {
    EXPECT_NEAR(pedestrian.modes[0].positions[k].x, 20.0, 1e-9);
    EXPECT_NEAR(pedestrian.modes[0].positions[k].y, 5.0 - v * 0.1 * (k + 1), 1e-9);
    EXPECT_NEAR(pedestrian.modes[0].headings[k], -M_PI_2, 1e-12);
  }
  EXPECT_LT(pedestrian.modes[0].positions.back().y, 0.0);  // it crosses, it does not stop

  const Hypothesis& vehicle = set.hypotheses[2];
  ASSERT_EQ(vehicle.modes.size(), 2u);
  EXPECT_NEAR(vehicle.modes[0].positions[0].y, 10.0 - options.worst_case.vehicle_speed_mps * 0.1,
              1e-9);
  EXPECT_NEAR(vehicle.modes[0].positions[0].x, 30.0, 1e-9);

  for (int unchanged : {1, 3, 4, 5, 6}) {
    EXPECT_EQ(set.hypotheses[unchanged].modes.size(), 1u) << unchanged;
    EXPECT_DOUBLE_EQ(set.hypotheses[unchanged].modes[0].probability, 1.0) << unchanged;
  }

  // Probability 0: nothing changes.
  HypothesisSet untouched = before;
  options.hypotheses.emergence_probability = 0.0;
  AddEmergenceModes(scene, options, &untouched);
  for (std::size_t i = 0; i < untouched.hypotheses.size(); ++i)
    EXPECT_EQ(untouched.hypotheses[i].modes.size(), 1u);
  options.hypotheses.emergence_probability = 1.0;
  EXPECT_THROW(ValidateHypothesisOptions(options.hypotheses), std::invalid_argument);
}

TEST(EmergenceModeTest, TheGateKeepsItToHypothesesWhoseModesEnterTheEgosLane) {
  const Scene scene(VanBesideTheRoute());  // route y = 0 from the ego at the origin to x = 60
  HypothesisSet set;
  set.scenario_id = scene.scenario_id();
  Hypothesis stays = StandingHidden(AgentType::kPedestrian, {20, 5}, 0.0);  // 5 m off: stays
  Hypothesis steps = StandingHidden(AgentType::kPedestrian, {30, 5}, 0.0);
  HypothesisMode walk_out;  // one of its modes walks to 1.5 m from the route
  for (int k = 1; k <= kHypothesisSteps; ++k) {
    walk_out.positions.push_back({30.0, 5.0 - 3.5 * k / kHypothesisSteps});
    walk_out.headings.push_back(-M_PI_2);
  }
  steps.modes[0].probability = 0.9;
  walk_out.probability = 0.1;
  steps.modes.push_back(walk_out);
  Hypothesis behind = StandingHidden(AgentType::kPedestrian, {-10, 5}, 0.0);
  behind.modes[0].positions.assign(kHypothesisSteps, Vec2{-10, 0});  // on the route, behind
  set.hypotheses = {stays, steps, behind};

  HypothesisPredictorOptions options;
  EXPECT_DOUBLE_EQ(options.hypotheses.emergence_gate_m, 0.0);  // ungated by default
  options.hypotheses.emergence_probability = 0.6;
  options.hypotheses.emergence_gate_m = 2.0;
  AddEmergenceModes(scene, options, &set);
  ValidateHypothesisSet(set);
  EXPECT_EQ(set.hypotheses[0].modes.size(), 1u);  // its only mode keeps 5 m off the route
  ASSERT_EQ(set.hypotheses[1].modes.size(), 3u);  // a mode of its own comes within 1.5 m
  EXPECT_DOUBLE_EQ(set.hypotheses[1].modes[0].probability, 0.6);
  EXPECT_NEAR(set.hypotheses[1].modes[2].probability, 0.04, 1e-12);
  EXPECT_EQ(set.hypotheses[2].modes.size(), 1u);  // behind the ego's front: no entry ahead

  // A gate narrower than the walk's 1.5 m leaves every hypothesis as it was.
  set.hypotheses = {stays, steps, behind};
  options.hypotheses.emergence_gate_m = 1.0;
  AddEmergenceModes(scene, options, &set);
  EXPECT_EQ(set.hypotheses[0].modes.size(), 1u);
  EXPECT_EQ(set.hypotheses[1].modes.size(), 2u);
  EXPECT_EQ(set.hypotheses[2].modes.size(), 1u);

  options.hypotheses.emergence_gate_m = -1.0;
  EXPECT_THROW(ValidateHypothesisOptions(options.hypotheses), std::invalid_argument);
}

// ---------------------------------------------------------------- from a Prediction

PredictedMode Line(double probability, const Vec2& from, const Vec2& step) {
  PredictedMode m;
  m.probability = probability;
  for (int k = 1; k <= kHypothesisSteps; ++k) m.points.push_back(from + step * k);
  return m;
}

AnchorPrediction Grid(const Vec2& anchor, double occupancy) {
  AnchorPrediction a;
  a.anchor = anchor;
  a.position = anchor;
  a.is_grid = true;
  a.occupancy = occupancy;
  a.modes = {Line(0.96, anchor, {0, 0.1}), Line(0.04, anchor, {0.1, 0})};
  return a;
}

/// A hand-built Prediction of HiddenPedestrianScene: the car's anchor with three modes (one
/// below the floor), no anchor for the van, and four grid anchors around the threshold.
Prediction HandBuiltPrediction() {
  Prediction p;
  p.model = "matchinformer";
  p.scenario_id = "test";
  p.current_step = kNow;
  AnchorPrediction car;
  car.anchor = {10, 10};
  car.track_index = 3;
  car.occupancy = 1.0;
  car.modes = {Line(0.03, {10, 10}, {0, -1}), Line(0.6, {10, 10}, {1, 0}),
               Line(0.37, {10, 10}, {1, 0.1})};
  p.anchors.push_back(car);
  p.anchors.push_back(Grid({30, 0}, 0.5));  // not above tau = 0.5
  AnchorPrediction pedestrian = Grid({21, 0}, 0.51);
  pedestrian.class_given_occupied = std::array<double, 3>{0.2, 0.7, 0.1};
  pedestrian.has_pose = true;
  pedestrian.position = {21.2, 0.3};
  pedestrian.heading = 1.0;
  p.anchors.push_back(pedestrian);
  AnchorPrediction vehicle = Grid({24, 0}, 0.9);
  vehicle.class_given_occupied = std::array<double, 3>{0.6, 0.3, 0.1};
  vehicle.has_pose = true;
  vehicle.position = {24, -0.5};
  vehicle.heading = -3.0;
  p.anchors.push_back(vehicle);
  AnchorPrediction unclassed = Grid({27, 0}, 0.8);  // SceneInformer-like: no class, no pose
  unclassed.modes[0].points[0] = {27.004, 0};       // a first move below 1 cm
  for (int k = 1; k < kHypothesisSteps; ++k) unclassed.modes[0].points[k] = {27.0 - k, 1.0 * k};
  p.anchors.push_back(unclassed);
  return p;
}

TEST(HypothesesFromPredictionTest, ObservedAgentsThenOccupiedAnchorsWithTheFloorRule) {
  const Scene scene = HiddenPedestrianScene();
  const Observation obs = Observe(scene, Level(1.0), 3);
  HypothesisOptions model_modes_only;
  model_modes_only.observed_constant_velocity_probability = 0.0;
  const HypothesisSet set =
      HypothesesFromPrediction(HandBuiltPrediction(), scene, obs, model_modes_only);
  ExpectWellFormed(set);
  EXPECT_EQ(set.predictor, "matchinformer");
  ASSERT_EQ(set.hypotheses.size(), 5u);
  EXPECT_EQ(set.HiddenCount(), 3);

  // The van has no anchor: constant velocity (standing still).
  const Hypothesis& van = set.hypotheses[0];
  EXPECT_EQ(van.track_index, 1);
  ASSERT_EQ(van.modes.size(), 1u);
  EXPECT_EQ(van.modes[0].positions[39], (Vec2{10, 0}));
  // The car: the 0.03 mode dropped, the others renormalised, most likely first.
  const Hypothesis& car = set.hypotheses[1];
  EXPECT_EQ(car.track_index, 3);
  EXPECT_EQ(car.existence_probability, 1.0);
  EXPECT_FALSE(car.hidden);
  ASSERT_EQ(car.modes.size(), 2u);
  EXPECT_NEAR(car.modes[0].probability, 0.6 / 0.97, 1e-12);
  EXPECT_NEAR(car.modes[1].probability, 0.37 / 0.97, 1e-12);
  EXPECT_EQ(car.modes[0].positions[0], (Vec2{11, 10}));
  EXPECT_DOUBLE_EQ(car.modes[0].headings[0], 0.0);
  EXPECT_NEAR(car.modes[1].headings[5], std::atan2(0.1, 1.0), 1e-12);

  // Hidden: by occupancy, 0.9, 0.8, 0.51; the 0.5 anchor is not above tau.
  const Hypothesis& vehicle = set.hypotheses[2];
  EXPECT_TRUE(vehicle.hidden);
  EXPECT_EQ(vehicle.track_index, -1);
  EXPECT_EQ(vehicle.existence_probability, 0.9);
  EXPECT_EQ(vehicle.type, AgentType::kVehicle);
  EXPECT_EQ(vehicle.position, (Vec2{24, -0.5}));
  EXPECT_DOUBLE_EQ(vehicle.heading, -3.0);
  EXPECT_DOUBLE_EQ(vehicle.length_m, 4.5);
  ASSERT_EQ(vehicle.modes.size(), 1u);  // 0.04 < 0.05
  EXPECT_EQ(vehicle.modes[0].probability, 1.0);

  const Hypothesis& unclassed = set.hypotheses[3];
  EXPECT_EQ(unclassed.existence_probability, 0.8);
  EXPECT_EQ(unclassed.type, AgentType::kVehicle);  // no class head: the conservative class
  EXPECT_EQ(unclassed.position, (Vec2{27, 0}));
  // Its heading: toward the first point at least 1 cm away, (26, 1).
  EXPECT_DOUBLE_EQ(unclassed.heading, 3 * M_PI_4);
  EXPECT_DOUBLE_EQ(unclassed.modes[0].headings[0], 3 * M_PI_4);  // the 4 mm step keeps it

  const Hypothesis& pedestrian = set.hypotheses[4];
  EXPECT_EQ(pedestrian.type, AgentType::kPedestrian);
  EXPECT_EQ(pedestrian.position, (Vec2{21.2, 0.3}));
  EXPECT_DOUBLE_EQ(pedestrian.length_m, 0.6);
  EXPECT_DOUBLE_EQ(pedestrian.width_m, 0.6);
}

TEST(HypothesesFromPredictionTest, ObservedAgentsKeepAConstantVelocityModeBesideTheModel) {
  const Scene scene = HiddenPedestrianScene();
  const Observation obs = Observe(scene, Level(1.0), 3);
  HypothesisOptions options;
  ASSERT_DOUBLE_EQ(options.observed_constant_velocity_probability, 0.5);
  const HypothesisSet set = HypothesesFromPrediction(HandBuiltPrediction(), scene, obs, options);
  ExpectWellFormed(set);
  const Hypothesis& car = set.hypotheses[1];
  ASSERT_EQ(car.track_index, 3);
  ASSERT_EQ(car.modes.size(), 3u);
  // Most likely first: the kinematic mode (0.5), then the model's two scaled by 0.5.
  EXPECT_DOUBLE_EQ(car.modes[0].probability, 0.5);
  EXPECT_NEAR(car.modes[1].probability, 0.5 * 0.6 / 0.97, 1e-12);
  EXPECT_NEAR(car.modes[2].probability, 0.5 * 0.37 / 0.97, 1e-12);
  const HypothesisMode kinematic =
      ConstantVelocityMode(car.position, car.heading, ObservedVelocity(scene, obs, 3), options);
  EXPECT_EQ(car.modes[0].positions, kinematic.positions);
  // The van had no anchor: its constant-velocity mode alone, as before.
  EXPECT_EQ(set.hypotheses[0].modes.size(), 1u);
  // Hidden hypotheses are the model's alone.
  EXPECT_EQ(set.hypotheses[2].modes.size(), 1u);
  options.observed_constant_velocity_probability = 1.0;
  EXPECT_THROW(ValidateHypothesisOptions(options), std::invalid_argument);
}

TEST(HypothesisRulesTest, ClipToReachKeepsModesWithinWhatTheAccelerationAllows) {
  // An agent standing at the origin; a learned mode that is 1 m east from the first step on.
  const std::vector<Vec2> standing(kHypothesisSteps, Vec2{0, 0});
  PredictedMode jump;
  jump.points.assign(kHypothesisSteps, Vec2{1, 0});
  ClipToReach(standing, 8.0, &jump);
  // Within ½·8·t² of the constant-velocity position: 0.04 m at 0.1 s, 0.64 m at 0.4 s, and
  // the whole metre from 0.5 s (reach 1.0 m) on.
  EXPECT_NEAR(jump.points[0].x, 0.04, 1e-12);
  EXPECT_NEAR(jump.points[3].x, 0.64, 1e-12);
  EXPECT_DOUBLE_EQ(jump.points[4].x, 1.0);
  EXPECT_DOUBLE_EQ(jump.points[39].x, 1.0);
  for (const Vec2& p : jump.points) EXPECT_DOUBLE_EQ(p.y, 0.0);
  // Measured from where the observed velocity takes the agent, not from the start.
  std::vector<Vec2> moving;
  for (int k = 1; k <= kHypothesisSteps; ++k) moving.push_back({1.0 * k, 0.0});  // 10 m/s
  PredictedMode along = Line(1.0, {0, 0}, {1, 0});
  const PredictedMode before = along;
  ClipToReach(moving, 8.0, &along);
  EXPECT_EQ(along.points, before.points);
  // No limit: unchanged.
  PredictedMode free = Line(1.0, {0, 0}, {0, 5});
  const PredictedMode unclipped = free;
  ClipToReach(standing, std::numeric_limits<double>::infinity(), &free);
  EXPECT_EQ(free.points, unclipped.points);
}

TEST(HypothesisRulesTest, BoundedCurvatureTurnsTheBoxGradually) {
  // Facing north, moving east 0.6 m per step: at most 0.25 rad per metre, 0.15 per step.
  std::vector<Vec2> east;
  for (int k = 1; k <= 20; ++k) east.push_back({0.6 * k, 0.0});
  const std::vector<double> bounded = HeadingsFromDisplacements({0, 0}, M_PI_2, east, 0.5, 0.25);
  EXPECT_NEAR(bounded[0], M_PI_2 - 0.15, 1e-12);
  EXPECT_NEAR(bounded[1], M_PI_2 - 0.30, 1e-12);
  // It reaches the direction of motion and then holds it.
  EXPECT_NEAR(bounded[19], 0.0, 1e-12);
  // Unbounded, the box faces the motion at once.
  EXPECT_DOUBLE_EQ(HeadingsFromDisplacements({0, 0}, M_PI_2, east, 0.5)[0], 0.0);
}

TEST(HypothesesFromPredictionTest, ObservedVehiclesModesAreKeptPhysicalAndHiddenTwinsDropped) {
  const Scene scene = HiddenPedestrianScene();
  const Observation obs = Observe(scene, Level(1.0), 3);
  ASSERT_TRUE(std::count(obs.observed_agents.begin(), obs.observed_agents.end(), 1));
  Prediction p = HandBuiltPrediction();
  // The parked van (standing at (10, 0), heading 0): a mode that jumps 1 m north at 0.1 s
  // and creeps on north, as the small models' low-probability modes of parked cars do.
  AnchorPrediction van;
  van.anchor = {10, 0};
  van.track_index = 1;
  van.occupancy = 1.0;
  van.modes = {Line(1.0, {10, 1}, {0, 0.05})};
  p.anchors.push_back(van);
  // A hidden vehicle predicted inside the van's box: the van a second time.
  AnchorPrediction twin = Grid({10.5, 0.3}, 0.95);
  twin.class_given_occupied = std::array<double, 3>{0.9, 0.05, 0.05};
  p.anchors.push_back(twin);
  HypothesisOptions options;
  options.observed_constant_velocity_probability = 0.0;
  const HypothesisSet set = HypothesesFromPrediction(p, scene, obs, options);
  ExpectWellFormed(set);
  const Hypothesis* seen = FindTrack(set, 1);
  ASSERT_NE(seen, nullptr);
  ASSERT_EQ(seen->modes.size(), 1u);
  const HypothesisMode& mode = seen->modes[0];
  // Within ½·8·t² of where it stands (it stands still).
  for (int k = 0; k < kHypothesisSteps; ++k) {
    const double t = 0.1 * (k + 1);
    EXPECT_LE(Distance(mode.positions[k], Vec2{10, 0}), 4.0 * t * t + 1e-9) << "step " << k;
  }
  EXPECT_NEAR(mode.positions[0].y, 0.04, 1e-12);
  // Moving north, its box turns at most 0.25 rad per metre from heading 0.
  const double moved = Distance(mode.positions[39], Vec2{10, 0});
  EXPECT_LE(mode.headings[39], 0.25 * moved + 1e-9);
  EXPECT_GT(mode.headings[39], 0.0);
  // The twin is gone; with the rule off it is a hidden hypothesis.
  EXPECT_EQ(set.HiddenCount(), 3);
  options.drop_hidden_inside_observed = false;
  EXPECT_EQ(HypothesesFromPrediction(p, scene, obs, options).HiddenCount(), 4);
  // Without the limits (very large), the mode is the model's and the box faces north.
  options.observed_max_acceleration_mps2 = 1e9;
  options.observed_vehicle_max_curvature_per_m = 1e9;
  const HypothesisSet raw = HypothesesFromPrediction(p, scene, obs, options);
  EXPECT_EQ(FindTrack(raw, 1)->modes[0].positions[0], (Vec2{10, 1.05}));
  EXPECT_DOUBLE_EQ(FindTrack(raw, 1)->modes[0].headings[0], M_PI_2);
  options.observed_max_acceleration_mps2 = 0.0;
  EXPECT_THROW(ValidateHypothesisOptions(options), std::invalid_argument);
  options.observed_max_acceleration_mps2 = 8.0;
  options.observed_vehicle_max_curvature_per_m = -1.0;
  EXPECT_THROW(ValidateHypothesisOptions(options), std::invalid_argument);
}

TEST(HypothesesFromPredictionTest, ThresholdFloorAndClassDefaultAreOptions) {
  const Scene scene = HiddenPedestrianScene();
  const Observation obs = Observe(scene, Level(1.0), 3);
  HypothesisOptions options;
  options.existence_threshold = 0.85;
  options.mode_probability_floor = 0.0;
  options.class_without_class_head = AgentType::kPedestrian;
  HypothesisSet set = HypothesesFromPrediction(HandBuiltPrediction(), scene, obs, options);
  ASSERT_EQ(set.HiddenCount(), 1);
  EXPECT_EQ(set.hypotheses[2].existence_probability, 0.9);
  EXPECT_EQ(set.hypotheses[2].modes.size(), 2u);
  EXPECT_EQ(set.hypotheses[1].modes.size(), 3u + 1u);  // + the constant-velocity mode

  options.existence_threshold = 0.75;
  set = HypothesesFromPrediction(HandBuiltPrediction(), scene, obs, options);
  ASSERT_EQ(set.HiddenCount(), 2);
  EXPECT_EQ(set.hypotheses[3].type, AgentType::kPedestrian);
  EXPECT_DOUBLE_EQ(set.hypotheses[3].length_m, 0.6);
}

TEST(HypothesesFromPredictionTest, MismatchedPredictionsAreRejected) {
  const Scene scene = HiddenPedestrianScene();
  const Observation obs = Observe(scene, Level(1.0), 3);
  Prediction p = HandBuiltPrediction();
  p.scenario_id = "elsewhere";
  try {
    HypothesesFromPrediction(p, scene, obs, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("elsewhere"));
  }
  p = HandBuiltPrediction();
  p.anchors[3].modes[0].points.pop_back();
  try {
    HypothesesFromPrediction(p, scene, obs, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("39 trajectory points"));
  }
  p = HandBuiltPrediction();
  p.anchors[0].track_index = 99;
  EXPECT_THROW(HypothesesFromPrediction(p, scene, obs, {}), std::invalid_argument);
}

// ---------------------------------------------------------------- learned wrappers

class LearnedHypothesisTest : public ::testing::TestWithParam<std::string> {};

TEST_P(LearnedHypothesisTest, ObservedAgentsCertainAndHiddenOnesFromAnchorsAboveTau) {
  model::SetComputeThreads(1);
  const std::string variant = GetParam();
  const std::string dir = testing::TempDir();
  const std::string checkpoint =
      testing::SaveFreshCheckpoint(variant + "-small", dir + "/" + variant + ".pt");
  GeneratorOptions generator;
  generator.layout = LayoutKind::kTJunction;
  const Scene scene = GenerateScene(generator, 31);
  const Observation obs = Observe(scene, Level(1.0), 4);
  ASSERT_FALSE(obs.observed_agents.empty());

  // The underlying prediction, to know which anchors are above tau.
  PredictorOptions learned;
  learned.learned.checkpoint = checkpoint;
  const Prediction prediction = MakePredictor(variant, learned)->Predict(scene, obs);
  std::vector<double> grid_occupancy;
  for (const AnchorPrediction& a : prediction.anchors)
    if (a.is_grid) grid_occupancy.push_back(a.occupancy);
  ASSERT_FALSE(grid_occupancy.empty());
  // An untrained model may put every anchor on one side of 0.5: use the median as tau.
  std::sort(grid_occupancy.begin(), grid_occupancy.end());
  HypothesisPredictorOptions options;
  options.checkpoint = checkpoint;
  options.hypotheses.existence_threshold = grid_occupancy[grid_occupancy.size() / 2];
  // The rules of HypothesesFromPrediction alone (AddEmergenceModes and the drop of hidden
  // twins inside observed agents have their own tests).
  options.hypotheses.emergence_probability = 0.0;
  options.hypotheses.drop_hidden_inside_observed = false;
  const int above =
      static_cast<int>(std::count_if(grid_occupancy.begin(), grid_occupancy.end(), [&](double q) {
        return q > options.hypotheses.existence_threshold;
      }));
  ASSERT_GT(above, 0);

  const HypothesisSet set = PredictWith(variant, scene, obs, options);
  const int observed = static_cast<int>(obs.observed_agents.size());
  ASSERT_EQ(static_cast<int>(set.hypotheses.size()), observed + above);
  EXPECT_EQ(set.HiddenCount(), above);
  for (int i = 0; i < observed; ++i) {
    const Hypothesis& h = set.hypotheses[i];
    EXPECT_EQ(h.track_index, obs.observed_agents[i]);
    EXPECT_EQ(h.existence_probability, 1.0);
    EXPECT_FALSE(h.hidden);
    EXPECT_EQ(h.type, scene.track(h.track_index).type);
  }
  double previous = 1.0;
  for (int i = observed; i < static_cast<int>(set.hypotheses.size()); ++i) {
    const Hypothesis& h = set.hypotheses[i];
    EXPECT_TRUE(h.hidden);
    EXPECT_EQ(h.track_index, -1);
    EXPECT_GT(h.existence_probability, options.hypotheses.existence_threshold);
    EXPECT_LE(h.existence_probability, previous);  // most probable first
    previous = h.existence_probability;
    if (variant == "sceneinformer") {
      EXPECT_EQ(h.type, AgentType::kVehicle);
    }
  }
  for (const Hypothesis& h : set.hypotheses) {
    EXPECT_GE(h.modes.size(), 1u);
    EXPECT_LE(h.modes.size(), 6u + (h.hidden ? 0u : 1u));  // + the kinematic mode
    for (const HypothesisMode& m : h.modes)
      EXPECT_GE(m.probability, options.hypotheses.mode_probability_floor *
                                   (h.hidden ? 1.0 : 1.0 - options.hypotheses.observed_constant_velocity_probability));
  }
  EXPECT_EQ(HypothesisSetFromJson(HypothesisSetToJson(set), "learned.json").hypotheses.size(),
            set.hypotheses.size());
}

INSTANTIATE_TEST_SUITE_P(BothModels, LearnedHypothesisTest,
                         ::testing::Values("matchinformer", "sceneinformer"));

TEST(MakeHypothesisPredictorTest, UnknownNamesAndMissingCheckpointsAreClearErrors) {
  EXPECT_EQ(
      HypothesisPredictorNames(),
      (std::vector<std::string>{"none", "oracle", "worst-case", "matchinformer", "sceneinformer"}));
  try {
    MakeHypothesisPredictor("crystal-ball", {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("'crystal-ball'"));
    EXPECT_THAT(e.what(), HasSubstr("worst-case"));
  }
  try {
    MakeHypothesisPredictor("matchinformer", {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("checkpoint"));
  }
  HypothesisPredictorOptions options;
  options.checkpoint = testing::TempDir() + "/absent.pt";
  try {
    MakeHypothesisPredictor("sceneinformer", options);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("absent.pt"));
  }
  HypothesisPredictorOptions bad;
  bad.worst_case.lateral_range_m = -1.0;
  EXPECT_THROW(MakeHypothesisPredictor("worst-case", bad), std::invalid_argument);
}

// ---------------------------------------------------------------- JSON

/// A set whose doubles need all 17 digits.
HypothesisSet AwkwardSet() {
  HypothesisSet set;
  set.predictor = "worst-case";
  set.scenario_id = "json \"quoted\" id";
  set.current_step = 10;
  Hypothesis h;
  h.type = AgentType::kCyclist;
  h.existence_probability = 1.0 / 3.0;
  h.position = {0.1 + 0.2, -1e-300};
  h.heading = -M_PI;
  h.length_m = 1.8000000000000003;
  h.width_m = 0.6;
  h.hidden = true;
  h.track_index = -1;
  HypothesisMode a, b;
  a.probability = 2.0 / 3.0;
  b.probability = 1.0 / 3.0;
  for (int k = 0; k < kHypothesisSteps; ++k) {
    a.positions.push_back({123456.789012345678 + k / 7.0, -0.0});
    a.headings.push_back(std::nextafter(M_PI, 0.0));
    b.positions.push_back({k * 0.1, std::sqrt(2.0) * k});
    b.headings.push_back(k * 1e-17);
  }
  h.modes = {a, b};
  set.hypotheses.push_back(h);
  h.type = AgentType::kOther;
  h.hidden = false;
  h.track_index = 7;
  h.modes = {a};
  h.modes[0].probability = 1.0;
  set.hypotheses.push_back(h);
  return set;
}

void ExpectIdentical(const HypothesisSet& x, const HypothesisSet& y) {
  EXPECT_EQ(x.predictor, y.predictor);
  EXPECT_EQ(x.scenario_id, y.scenario_id);
  EXPECT_EQ(x.current_step, y.current_step);
  EXPECT_EQ(x.step_duration_s, y.step_duration_s);
  ASSERT_EQ(x.hypotheses.size(), y.hypotheses.size());
  for (std::size_t i = 0; i < x.hypotheses.size(); ++i) {
    const Hypothesis &a = x.hypotheses[i], &b = y.hypotheses[i];
    EXPECT_EQ(a.type, b.type);
    EXPECT_EQ(a.existence_probability, b.existence_probability);
    EXPECT_EQ(a.position, b.position);
    EXPECT_EQ(a.heading, b.heading);
    EXPECT_EQ(a.length_m, b.length_m);
    EXPECT_EQ(a.width_m, b.width_m);
    EXPECT_EQ(a.hidden, b.hidden);
    EXPECT_EQ(a.track_index, b.track_index);
    ASSERT_EQ(a.modes.size(), b.modes.size());
    for (std::size_t m = 0; m < a.modes.size(); ++m) {
      EXPECT_EQ(a.modes[m].probability, b.modes[m].probability);
      EXPECT_EQ(a.modes[m].positions, b.modes[m].positions);
      EXPECT_EQ(a.modes[m].headings, b.modes[m].headings);
    }
  }
}

TEST(HypothesisJsonTest, RoundTripIsExact) {
  const HypothesisSet set = AwkwardSet();
  const std::string text = HypothesisSetToJson(set);
  const HypothesisSet back = HypothesisSetFromJson(text, "awkward.json");
  ExpectIdentical(set, back);
  EXPECT_EQ(HypothesisSetToJson(back), text);
  EXPECT_TRUE(std::signbit(back.hypotheses[0].modes[0].positions[0].y));  // -0.0 survives

  const nlohmann::json j = nlohmann::json::parse(text);
  EXPECT_EQ(j["format"], "occplan-hypotheses");
  EXPECT_EQ(j["frame"], "scene");
  EXPECT_EQ(j["hypotheses"][0]["type"], "cyclist");

  const Scene scene = HiddenPedestrianScene();
  const Observation obs = Observe(scene, Level(1.0), 3);
  const HypothesisSet oracle = PredictWith("oracle", scene, obs);
  ExpectIdentical(oracle, HypothesisSetFromJson(HypothesisSetToJson(oracle), "oracle.json"));
  const HypothesisSet empty = PredictWith("none", Scene(MakeSceneData({})),
                                          Observe(Scene(MakeSceneData({})), Level(1.0), 0));
  ExpectIdentical(empty, HypothesisSetFromJson(HypothesisSetToJson(empty), "empty.json"));
}

TEST(HypothesisJsonTest, WritingRefusesValuesJsonCannotHold) {
  HypothesisSet set = AwkwardSet();
  set.hypotheses[1].modes[0].positions[5].x = std::numeric_limits<double>::quiet_NaN();
  try {
    HypothesisSetToJson(set);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("hypotheses[1].modes[0].positions[5][0] = nan is not finite"));
  }
}

struct MalformedCase {
  std::string name;
  std::string text;     ///< The document.
  std::string message;  ///< Expected in the error.
};

std::string Mutated(void (*mutate)(nlohmann::json&)) {
  nlohmann::json j = nlohmann::json::parse(HypothesisSetToJson(AwkwardSet()));
  mutate(j);
  return j.dump();
}

TEST(HypothesisJsonTest, MalformedDocumentsNameSourcePathAndValue) {
  std::string overflow =
      Mutated([](nlohmann::json& j) { j["hypotheses"][0]["heading"] = 98765.4321; });
  overflow.replace(overflow.find("98765.4321"), 10, "1e999");
  const std::vector<MalformedCase> cases = {
      {"not json", "{\"format\": ", "not JSON"},
      {"overflow", overflow, "not JSON"},
      {"missing field", Mutated([](nlohmann::json& j) { j.erase("hypotheses"); }),
       "bad.json: hypotheses is missing"},
      {"missing nested field",
       Mutated([](nlohmann::json& j) { j["hypotheses"][1].erase("width_m"); }),
       "bad.json: hypotheses[1].width_m is missing"},
      {"unknown field", Mutated([](nlohmann::json& j) { j["hypotheses"][0]["colour"] = "red"; }),
       "bad.json: hypotheses[0].colour = \"red\" is not a known field"},
      {"wrong type",
       Mutated([](nlohmann::json& j) { j["hypotheses"][0]["existence_probability"] = "high"; }),
       "bad.json: hypotheses[0].existence_probability = \"high\" is not a number"},
      {"probability above 1",
       Mutated([](nlohmann::json& j) { j["hypotheses"][0]["modes"][1]["probability"] = 1.5; }),
       "bad.json: hypotheses[0].modes[1].probability = 1.5 is outside [0, 1]"},
      {"negative existence",
       Mutated([](nlohmann::json& j) { j["hypotheses"][1]["existence_probability"] = -0.25; }),
       "bad.json: hypotheses[1].existence_probability = -0.25 is outside [0, 1]"},
      {"negative size", Mutated([](nlohmann::json& j) { j["hypotheses"][0]["length_m"] = -2.5; }),
       "bad.json: hypotheses[0].length_m = -2.5 must be > 0"},
      {"too few steps",
       Mutated([](nlohmann::json& j) { j["hypotheses"][0]["modes"][0]["positions"].erase(0); }),
       "bad.json: hypotheses[0].modes[0].positions = (39 points) must hold 40 points"},
      {"too many headings",
       Mutated([](nlohmann::json& j) { j["hypotheses"][1]["modes"][0]["headings"].push_back(0); }),
       "bad.json: hypotheses[1].modes[0].headings = (41 values) must hold 40 values"},
      {"unknown type", Mutated([](nlohmann::json& j) { j["hypotheses"][0]["type"] = "truck"; }),
       "bad.json: hypotheses[0].type = \"truck\" is not an agent type"},
      {"bad point", Mutated([](nlohmann::json& j) {
         j["hypotheses"][0]["position"] = {1.0, 2.0, 3.0};
       }),
       "bad.json: hypotheses[0].position = [1.0,2.0,3.0] is not a point [x, y]"},
      {"fractional step", Mutated([](nlohmann::json& j) { j["current_step"] = 2.5; }),
       "bad.json: current_step = 2.5 is not an integer"},
      {"boolean as number", Mutated([](nlohmann::json& j) { j["hypotheses"][0]["hidden"] = 1; }),
       "bad.json: hypotheses[0].hidden = 1 is not a boolean"},
      {"modes not summing to 1",
       Mutated([](nlohmann::json& j) { j["hypotheses"][0]["modes"][1]["probability"] = 0.25; }),
       "bad.json: hypotheses[0].modes = (probabilities summing to"},
      {"no modes",
       Mutated([](nlohmann::json& j) { j["hypotheses"][1]["modes"] = nlohmann::json::array(); }),
       "bad.json: hypotheses[1].modes = [] must hold at least one mode"},
      {"string heading",
       Mutated([](nlohmann::json& j) { j["hypotheses"][0]["modes"][0]["headings"][3] = "up"; }),
       "bad.json: hypotheses[0].modes[0].headings[3] = \"up\" is not a number"},
      {"track index below -1",
       Mutated([](nlohmann::json& j) { j["hypotheses"][1]["track_index"] = -2; }),
       "bad.json: hypotheses[1].track_index = -2 must be >= -1"},
      {"other format", Mutated([](nlohmann::json& j) { j["format"] = "occplan-prediction"; }),
       "bad.json: format = \"occplan-prediction\""},
      {"root not an object", "[1, 2]", "bad.json: (root) = [1,2] is not an object"},
  };
  for (const MalformedCase& c : cases) {
    try {
      HypothesisSetFromJson(c.text, "bad.json");
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_THAT(what, HasSubstr(c.message)) << c.name;
      EXPECT_THAT(what, HasSubstr("bad.json")) << c.name;
      EXPECT_EQ(what.find('\n'), std::string::npos) << c.name;
    }
  }
}

}  // namespace
}  // namespace occplan
