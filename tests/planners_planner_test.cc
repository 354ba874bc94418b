// Tests of the planning cycle: progress on a free road, stopping before a static obstacle,
// yielding to a crossing hypothesis, the deadline, the fallback for a start in collision and for
// an exception inside the cycle, the collision world's object count, the JSON schema, the
// one-call API and the `occplan plan` command. Every returned trajectory is checked against the
// motion model's bounds.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "occplan/planners/planner.h"
#include "occplan/scenario/generator.h"
#include "occplan/scene/scene.h"
#include "test_utils.h"

namespace occplan::planners {
namespace {

using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Not;

constexpr double kSpeed = 8.0;  // Start and desired speed [m/s].

MapFeature Feature(std::int64_t id, MapFeatureType type, std::vector<Vec2> points) {
  MapFeature f;
  f.id = id;
  f.type = type;
  f.points = std::move(points);
  return f;
}

/// The ego at the origin heading +x at kSpeed on a straight road with edges at y = ±4 m, a goal
/// 200 m ahead along the lane centre, plus `obstacles` (static obstacle polygons) and `extra`
/// map features (ids from 100 on).
Scene RoadScene(const std::vector<std::vector<Vec2>>& obstacles = {},
                std::vector<MapFeature> extra = {}) {
  SceneData d = testing::MakeSceneData({});
  for (AgentState& s : d.tracks[0].states) s = testing::MakeState(0, 0, 0, 4.5, 1.9, kSpeed, 0);
  d.map_features.push_back(Feature(1, MapFeatureType::kRoadEdge, {{-20, 4}, {220, 4}}));
  d.map_features.push_back(Feature(2, MapFeatureType::kRoadEdge, {{-20, -4}, {220, -4}}));
  std::int64_t id = 10;
  for (const auto& polygon : obstacles)
    d.map_features.push_back(Feature(id++, MapFeatureType::kStaticObstacle, polygon));
  id = 100;
  for (MapFeature& feature : extra) {
    feature.id = id++;
    d.map_features.push_back(std::move(feature));
  }
  PlanningGoal goal;
  goal.position = {200, 0};
  goal.desired_speed_mps = kSpeed;
  goal.route = {{-10, 0}, {200, 0}};
  d.goal = goal;
  return Scene(std::move(d));
}

HypothesisSet EmptySet() {
  HypothesisSet set;
  set.predictor = "test";
  set.scenario_id = "test";
  set.current_step = kWomdCurrentIndex;
  return set;
}

/// A 4.5 m × 2 m car crossing the road along +y at x = 16 m (where the ego at 8 m/s is at
/// t = 2 s), on the lane centre at t = 2 s, at 6 m/s: it covers |y| < 2 m from about t = 1.3 s
/// to 2.7 s.
Hypothesis CrossingCar(double existence) {
  Hypothesis h;
  h.type = AgentType::kVehicle;
  h.existence_probability = existence;
  h.hidden = true;
  h.position = {16, -12};
  h.heading = M_PI / 2;
  h.length_m = 4.5;
  h.width_m = 2.0;
  HypothesisMode mode;
  for (int k = 1; k <= kHypothesisSteps; ++k) {
    const double t = k * kHypothesisStepSeconds;
    mode.positions.push_back({16, 6.0 * (t - 2.0)});
    mode.headings.push_back(M_PI / 2);
  }
  h.modes.push_back(mode);
  return h;
}

/// True when the ego's box at some state overlaps the hypothesis's box at the same time.
bool OverlapsHypothesis(const EgoTrajectory& trajectory, const Hypothesis& h, double length,
                        double width) {
  for (std::size_t k = 1; k < trajectory.states.size(); ++k) {
    const HypothesisMode& mode = h.modes[0];
    if (k - 1 >= mode.positions.size()) break;
    const OrientedBox agent{mode.positions[k - 1], mode.headings[k - 1], h.length_m, h.width_m};
    if (BoxesOverlap(EgoBox(trajectory.states[k], length, width), agent)) return true;
  }
  return false;
}

/// The kinematic bicycle integrated independently of RolloutTrajectory (explicit Euler, 1,000
/// sub-steps per 0.1 s step) with each step's stored control, against the trajectory's next
/// state; and every bound checked on the states and controls directly.
void ExpectIndependentlyIntegrable(const EgoTrajectory& trajectory, const VehicleLimits& limits) {
  ASSERT_EQ(trajectory.controls.size() + 1, trajectory.states.size());
  const double dt = trajectory.step_s;
  const int substeps = 1000;
  for (std::size_t k = 0; k < trajectory.controls.size(); ++k) {
    const EgoControl& u = trajectory.controls[k];
    const EgoState& from = trajectory.states[k];
    const EgoState& to = trajectory.states[k + 1];
    EXPECT_GE(u.acceleration_mps2, limits.min_acceleration_mps2 - 1e-9) << "step " << k;
    EXPECT_LE(u.acceleration_mps2, limits.max_acceleration_mps2 + 1e-9) << "step " << k;
    EXPECT_LE(std::fabs(u.steering_rate_radps), limits.max_steering_rate_radps + 1e-9)
        << "step " << k;
    double x = from.x_m, y = from.y_m, heading = from.heading_rad, v = from.speed_mps,
           steering = from.steering_rad;
    const double h = dt / substeps;
    for (int i = 0; i < substeps; ++i) {
      const double x_rate = v * std::cos(heading), y_rate = v * std::sin(heading);
      const double heading_rate = v * std::tan(steering) / limits.wheelbase_m;
      x += h * x_rate;
      y += h * y_rate;
      heading += h * heading_rate;
      v += h * u.acceleration_mps2;
      steering += h * u.steering_rate_radps;
    }
    EXPECT_NEAR(to.x_m, x, 0.01) << "step " << k;
    EXPECT_NEAR(to.y_m, y, 0.01) << "step " << k;
    EXPECT_NEAR(std::remainder(to.heading_rad - heading, 2.0 * M_PI), 0.0, 1e-3) << "step " << k;
    EXPECT_NEAR(to.speed_mps, v, 1e-6) << "step " << k;
    EXPECT_NEAR(to.steering_rad, steering, 1e-6) << "step " << k;
    EXPECT_NEAR(to.t_s - from.t_s, dt, 1e-9) << "step " << k;
  }
  for (const EgoState& s : trajectory.states) {
    EXPECT_GE(s.speed_mps, limits.min_speed_mps - 1e-9);
    EXPECT_LE(s.speed_mps, limits.max_speed_mps + 1e-9);
    EXPECT_LE(std::fabs(s.steering_rad), limits.max_steering_rad + 1e-9);
  }
  for (std::size_t k = 1; k < trajectory.states.size(); ++k) {
    const EgoState& s = trajectory.states[k];
    EXPECT_LE(std::fabs(s.speed_mps * s.speed_mps * std::tan(s.steering_rad) / limits.wheelbase_m),
              limits.max_lateral_acceleration_mps2 * (1.0 + 1e-6) + 1e-6)
        << "state " << k;
  }
}

void ExpectValidTrajectory(const PlanResult& result, const VehicleLimits& limits = {}) {
  ASSERT_FALSE(result.trajectory.states.empty());
  EXPECT_THAT(CheckTrajectory(result.trajectory, limits), IsEmpty());
  EXPECT_NEAR(result.trajectory.duration_s(), 4.0, 1e-9);
  ExpectIndependentlyIntegrable(result.trajectory, limits);
}

PlannerOptions FastOptions(const std::string& refiner = "none") {
  PlannerOptions options;
  options.refiner = refiner;
  options.deadline_ms = 200.0;
  options.refinement_reserve_ms = refiner == "none" ? 0.0 : 100.0;
  options.refinement.max_wall_time_s = 0.1;
  options.sampler.max_iterations = 3000;
  return options;
}

TEST(PlannerTest, FreeRoadProgressesAboutSpeedTimesHorizon) {
  for (const std::string refiner : {"none", "ipopt"}) {
    SCOPED_TRACE(refiner);
    const PlanResult result = PlanTrajectory(RoadScene(), EmptySet(), FastOptions(refiner));
    EXPECT_EQ(result.status, PlanStatus::kOk) << result.reason;
    ExpectValidTrajectory(result);
    // 8 m/s for 4 s: 32 m when the speed is held. The sampler counts progress only up to the
    // reference speed's 32 m, so it gains nothing by speeding up, but it is not penalised for it
    // either (never beyond full throttle: 8 · 4 + 2.5 · 4² / 2 = 52 m); the refinement
    // penalises the speed error and so holds the speed.
    EXPECT_GT(result.progress_m, 0.8 * kSpeed * 4.0);
    const VehicleLimits limits;
    EXPECT_LT(result.progress_m, kSpeed * 4.0 + 0.5 * limits.max_acceleration_mps2 * 16.0);
    if (refiner == "ipopt" && result.cost_source == "refinement") {
      EXPECT_LT(result.progress_m, 1.1 * kSpeed * 4.0);
    }
    EXPECT_EQ(result.load.hypotheses, 0);
    EXPECT_EQ(result.load.collision_objects, 2);  // the two road edges
    EXPECT_GT(result.load.collision_checks, 0);
  }
}

TEST(PlannerTest, AParkingSpaceNearTheEgoLowersTheReferenceSpeed) {
  // A 5.5 × 2.5 m space beyond the road edge, its near side `gap_m` from the ego's centre.
  const auto scene_with_space = [](double gap_m) {
    return RoadScene({}, {Feature(0, MapFeatureType::kParkingSpace,
                                  {{0, gap_m}, {5.5, gap_m}, {5.5, gap_m + 2.5}, {0, gap_m + 2.5}})});
  };
  const PlannerOptions options = FastOptions("ipopt");
  ASSERT_LT(options.parking_area_speed_mps, 0.6 * kSpeed);
  ASSERT_GT(options.parking_area_radius_m, 4.5);
  ASSERT_LT(options.parking_area_radius_m, 20.0);
  // The refinement holds the reference speed, so the trajectory ends nearer the parking speed
  // than the cruise speed when a space is 4.5 m away, and keeps cruising when it is 20 m away
  // or the rule is off.
  const double midway_mps = 0.5 * (kSpeed + options.parking_area_speed_mps);
  const PlanResult near = PlanTrajectory(scene_with_space(4.5), EmptySet(), options);
  ASSERT_EQ(near.status, PlanStatus::kOk) << near.reason;
  ASSERT_EQ(near.cost_source, "refinement");
  ExpectValidTrajectory(near);
  EXPECT_LT(near.trajectory.states.back().speed_mps, midway_mps);
  EXPECT_LT(near.progress_m, 0.9 * kSpeed * 4.0);

  PlannerOptions off = options;
  off.parking_area_speed_mps = 0.0;
  for (const auto& [name, scene, opts] :
       {std::tuple{"far", scene_with_space(20.0), options},
        std::tuple{"off", scene_with_space(4.5), off}}) {
    SCOPED_TRACE(name);
    const PlanResult result = PlanTrajectory(scene, EmptySet(), opts);
    ASSERT_EQ(result.status, PlanStatus::kOk) << result.reason;
    ASSERT_EQ(result.cost_source, "refinement");
    EXPECT_GT(result.trajectory.states.back().speed_mps, midway_mps);
    EXPECT_GT(result.progress_m, 0.9 * kSpeed * 4.0);
  }
}

TEST(PlannerTest, ReferencePathBeginsAtTheEgosPlaceOnAUTurnRoute) {
  // A parking aisle's route, out along y = 0 and back along y = 3.6. The ego drove along the
  // way out and has drifted 2 m left by x = 10: its place is x = 10 on the way out, not the
  // nearer point on the way back (which would leave it a path ending 10 m on).
  SceneData d = testing::MakeSceneData({});
  for (int k = 0; k <= d.current_index; ++k)
    d.tracks[0].states[k] = testing::MakeState(1.0 * k, 0.2 * k, 0.0, 4.5, 1.9, kSpeed, 0.0);
  PlanningGoal goal;
  goal.position = {0, 3.6};
  goal.route = {{0, 0}, {100, 0}, {100, 3.6}, {0, 3.6}};
  d.goal = goal;
  const std::vector<Vec2> path = PlanningReferencePath(Scene(std::move(d)));
  ASSERT_GE(path.size(), 2u);
  EXPECT_NEAR(path[0].x, 10.0, 1e-9);
  EXPECT_NEAR(path[0].y, 0.0, 1e-9);
  EXPECT_NEAR(path[1].x, 100.0, 1e-9);
  EXPECT_NEAR(path[1].y, 0.0, 1e-9);
}

TEST(PlannerTest, StopsBeforeAStaticObstacleAcrossTheRoad) {
  // A wall across the whole road from x = 20 m to 22 m.
  const Scene scene = RoadScene({{{20, -5}, {22, -5}, {22, 5}, {20, 5}}});
  const PlanResult result = PlanTrajectory(scene, EmptySet(), FastOptions("ipopt"));
  EXPECT_EQ(result.status, PlanStatus::kOk) << result.reason;
  ExpectValidTrajectory(result);
  for (const EgoState& s : result.trajectory.states)
    for (const Vec2& corner : EgoBox(s, 4.5, 1.9).Corners()) EXPECT_LT(corner.x, 20.0);
  // Braking at 4 m/s² from the last state still stops before the wall.
  const EgoState& last = result.trajectory.states.back();
  EXPECT_LT(last.x_m + 2.25 + last.speed_mps * last.speed_mps / (2.0 * 4.0), 20.0);
}

TEST(PlannerTest, YieldsToACrossingHypothesisWhereIgnoringItWouldCollide) {
  const Hypothesis car = CrossingCar(1.0);
  const PlanResult free = PlanTrajectory(RoadScene(), EmptySet(), FastOptions());
  ASSERT_EQ(free.status, PlanStatus::kOk);
  // Without the hypothesis the plan drives through where the car crosses...
  EXPECT_TRUE(OverlapsHypothesis(free.trajectory, car, 4.5, 1.9));
  HypothesisSet set = EmptySet();
  set.hypotheses.push_back(car);
  for (const std::string refiner : {"none", "ipopt"}) {
    SCOPED_TRACE(refiner);
    const PlanResult result = PlanTrajectory(RoadScene(), set, FastOptions(refiner));
    EXPECT_EQ(result.status, PlanStatus::kOk) << result.reason;
    ExpectValidTrajectory(result);
    // ...with it the ego keeps clear of it.
    EXPECT_FALSE(OverlapsHypothesis(result.trajectory, car, 4.5, 1.9));
    EXPECT_EQ(result.load.hypotheses, 1);
    EXPECT_EQ(result.load.hidden_hypotheses, 1);
    EXPECT_EQ(result.load.trajectories, 1);
    EXPECT_EQ(result.load.collision_objects, 2 + kHypothesisSteps);
  }
}

TEST(PlannerTest, HonoursTheDeadline) {
  HypothesisSet set = EmptySet();
  set.hypotheses.push_back(CrossingCar(1.0));
  PlannerOptions options;  // ipopt
  options.deadline_ms = 30.0;
  options.refinement_reserve_ms = 10.0;
  options.sampler.max_iterations = 1000000;  // only the deadline stops sampling
  const Scene scene = RoadScene();
  const auto start = std::chrono::steady_clock::now();
  const PlanResult result = PlanTrajectory(scene, set, options);
  const double elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ExpectValidTrajectory(result);
  // The verification and the world's teardown are budgeted inside the deadline; the margin is
  // for a loaded machine (the timing figures are in planner_bench).
  EXPECT_LT(elapsed_ms, options.deadline_ms + 20.0);
  EXPECT_LE(result.load.total_ms, elapsed_ms);
  EXPECT_LT(result.load.world_build_ms + result.load.sampling_ms, options.deadline_ms + 15.0);
}

TEST(PlannerTest, RefinementObstaclesCoverNearStaticObstaclesButNotBuildingsOrRoadEdges) {
  // A parked car 4.5 × 1.9 m beside the lane (feature 10), a 20 × 10 m building beside it
  // (feature 11), and a parked car 60 m away from the route (feature 12).
  const Scene scene = RoadScene({{{10, 1.6}, {14.5, 1.6}, {14.5, 3.5}, {10, 3.5}},
                                 {{20, 3.6}, {40, 3.6}, {40, 13.6}, {20, 13.6}},
                                 {{10, 60}, {14.5, 60}, {14.5, 61.9}, {10, 61.9}}});
  const collision::CollisionWorld world = BuildCollisionWorld(scene, EmptySet(), {});
  EgoState start;
  start.speed_mps = kSpeed;  // 8 m/s straight ahead: x from 0 to 32 m.
  const EgoTrajectory warm_start =
      RolloutTrajectory(start, std::vector<EgoControl>(40), 0.1, VehicleLimits{});
  const PlannerOptions options;
  const std::vector<RefinementObstacle> obstacles =
      SelectRefinementObstacles(world, warm_start, options);
  std::set<int> steps;
  for (const RefinementObstacle& o : obstacles) {
    EXPECT_EQ(o.label, "static obstacle 10");
    EXPECT_TRUE(o.hard);
    steps.insert(o.step);
    // The discs cover the car and reach at most static_cover_excess_m beyond its long sides.
    EXPECT_GE(o.center.x, 10.0);
    EXPECT_LE(o.center.x, 14.5);
    EXPECT_NEAR(o.center.y, 2.55, 1e-9);
    EXPECT_LE(o.radius_m, 0.5 * 1.9 + options.static_cover_excess_m + 1e-9);
  }
  ASSERT_FALSE(obstacles.empty());
  // Four discs at each step whose state is within 5 m of the car.
  EXPECT_EQ(obstacles.size(), 4 * steps.size());
  for (int k : steps) {
    const double x = warm_start.states[k].x_m;
    EXPECT_LT(x, 14.5 + options.obstacle_selection_radius_m + 1e-9);
    EXPECT_GT(x, 10.0 - options.obstacle_selection_radius_m - 1e-9);
  }
}

TEST(PlannerTest, RefinementEdgesAreTheRoadEdgesBesideTheWarmStart) {
  // Road edges at y = ±4 (features 1 and 2; 0.2 m thick). A 4.5 × 1.9 m ego driving straight
  // at y = 2 has its left side 0.95 m from edge 1's face (4 − 0.1 − 2 − 0.95), within the 1 m
  // gap, and its right side 4.95 m from edge 2's.
  const Scene scene = RoadScene();
  const collision::CollisionWorld world = BuildCollisionWorld(scene, EmptySet(), {});
  EgoState start;
  start.y_m = 2.0;
  start.speed_mps = kSpeed;
  const EgoTrajectory warm_start =
      RolloutTrajectory(start, std::vector<EgoControl>(40), 0.1, VehicleLimits{});
  PlannerOptions options;
  const std::vector<RefinementEdge> edges =
      SelectRefinementEdges(world, warm_start, 4.5, 1.9, options);
  std::set<int> steps;
  for (const RefinementEdge& e : edges) {
    EXPECT_EQ(e.label, "road edge 1");
    EXPECT_NEAR(e.point.y, 4.0, 1e-9);
    EXPECT_NEAR(e.normal.x, 0.0, 1e-12);
    EXPECT_NEAR(e.normal.y, -1.0, 1e-12);  // toward the ego
    EXPECT_NEAR(e.half_thickness_m, 0.1, 1e-12);
    EXPECT_TRUE(steps.insert(e.step).second) << "step " << e.step << " twice";
  }
  EXPECT_EQ(steps.size(), 40u);  // every step after the start
  // A smaller gap leaves it out; on the lane centre (y = 0) neither edge is near.
  options.road_edge_selection_gap_m = 0.9;
  EXPECT_TRUE(SelectRefinementEdges(world, warm_start, 4.5, 1.9, options).empty());
  options.road_edge_selection_gap_m = 1.0;
  start.y_m = 0.0;
  EXPECT_TRUE(SelectRefinementEdges(
                  world, RolloutTrajectory(start, std::vector<EgoControl>(40), 0.1, VehicleLimits{}),
                  4.5, 1.9, options)
                  .empty());
}

TEST(PlannerTest, StartInCollisionFallsBackToBraking) {
  // A static obstacle around the ego itself.
  const Scene scene = RoadScene({{{-3, -2}, {3, -2}, {3, 2}, {-3, 2}}});
  PlanResult result;
  ASSERT_NO_THROW(result = PlanTrajectory(scene, EmptySet(), FastOptions("ipopt")));
  EXPECT_EQ(result.status, PlanStatus::kFallback);
  EXPECT_THAT(result.reason, HasSubstr("invalid_start"));
  EXPECT_EQ(result.cost_source, "fallback");
  ExpectValidTrajectory(result);
  EXPECT_NEAR(result.trajectory.states.back().speed_mps, 0.0, 1e-9);
  EXPECT_LT(result.trajectory.states.back().t_s, 4.0 + 1e-9);
}

TEST(PlannerTest, AFallbackBrakesHardOnlyWhenTheComfortableStopIsNotClear) {
  // Start in collision: the comfortable stop overlaps the obstacle, so the fallback brakes at
  // the emergency deceleration.
  const Scene blocked = RoadScene({{{-3, -2}, {3, -2}, {3, 2}, {-3, 2}}});
  const PlanResult hard = PlanTrajectory(blocked, EmptySet(), FastOptions("ipopt"));
  EXPECT_EQ(hard.status, PlanStatus::kFallback);
  EXPECT_THAT(hard.reason, HasSubstr("emergency braking"));
  ASSERT_FALSE(hard.trajectory.controls.empty());
  EXPECT_NEAR(hard.trajectory.controls.front().acceleration_mps2, -6.0, 1e-9);
  ExpectValidTrajectory(hard);
  // A cycle that fails before it has a world (an invalid hypothesis set) stops comfortably.
  HypothesisSet set = EmptySet();
  set.hypotheses.push_back(CrossingCar(1.0));
  set.hypotheses[0].modes[0].probability = 1.5;
  const PlanResult soft = PlanTrajectory(RoadScene(), set, FastOptions());
  EXPECT_EQ(soft.status, PlanStatus::kFallback);
  EXPECT_THAT(soft.reason, Not(HasSubstr("emergency")));
  ASSERT_FALSE(soft.trajectory.controls.empty());
  EXPECT_NEAR(soft.trajectory.controls.front().acceleration_mps2, -4.0, 1e-9);
  // The emergency deceleration may not be gentler than the comfortable one.
  PlannerOptions bad = FastOptions();
  bad.emergency_deceleration_mps2 = 3.0;
  EXPECT_THROW(ValidatePlannerOptions(bad), std::invalid_argument);
}

/// A certain car crossing the road along +y at x = 4 m at 6 m/s, on the lane centre at
/// t = 1.5 s: every stop of the ego from 8 m/s (the emergency stop ends with the ego over
/// x = 3.1 … 7.6 m from t = 1.33 s) is in its way, while the ego holding 8 m/s has its rear
/// past x = 5 m before the car reaches its lane.
Hypothesis CarCrossingWhereTheEgoWouldStop() {
  Hypothesis h = CrossingCar(1.0);
  h.position = {4, -9};
  for (int k = 1; k <= kHypothesisSteps; ++k)
    h.modes[0].positions[k - 1] = {4, 6.0 * (k * kHypothesisStepSeconds - 1.5)};
  return h;
}

/// Options under which the sampler finds nothing, so that every cycle falls back.
PlannerOptions FallbackOptions() {
  PlannerOptions options = FastOptions();
  options.sampler.max_iterations = 1;
  return options;
}

TEST(PlannerTest, WhenNoStopIsClearHoldingTheSpeedIsDrivenIfItTouchesNothingOrLater) {
  HypothesisSet set = EmptySet();
  set.hypotheses.push_back(CarCrossingWhereTheEgoWouldStop());
  PlannerOptions options = FallbackOptions();
  EXPECT_TRUE(options.hold_speed_when_no_stop_is_clear);  // on by default
  options.swerve_when_no_stop_is_clear_m = 0.0;           // the hold alone (steering away: below)

  // Off: the emergency stop in the lane, into the crossing car's way.
  options.hold_speed_when_no_stop_is_clear = false;
  const PlanResult brake = PlanTrajectory(RoadScene(), set, options);
  ASSERT_EQ(brake.status, PlanStatus::kFallback);
  EXPECT_THAT(brake.reason, HasSubstr("no stop is clear"));
  EXPECT_THAT(brake.reason, HasSubstr("emergency braking in the lane"));
  EXPECT_NEAR(brake.trajectory.controls.front().acceleration_mps2, -6.0, 1e-9);
  EXPECT_TRUE(OverlapsHypothesis(brake.trajectory, set.hypotheses[0], 4.5, 1.9));
  ExpectValidTrajectory(brake);

  // On: holding 8 m/s in the lane clears the car's path before it arrives.
  options.hold_speed_when_no_stop_is_clear = true;
  const PlanResult hold = PlanTrajectory(RoadScene(), set, options);
  ASSERT_EQ(hold.status, PlanStatus::kFallback);
  EXPECT_THAT(hold.reason, HasSubstr("holding the speed in the lane (clear)"));
  for (const EgoControl& control : hold.trajectory.controls)
    EXPECT_NEAR(control.acceleration_mps2, 0.0, 1e-12);
  EXPECT_NEAR(hold.trajectory.states.back().speed_mps, kSpeed, 1e-9);
  EXPECT_NEAR(hold.trajectory.states.back().y_m, 0.0, 1e-6);  // in the lane
  EXPECT_FALSE(OverlapsHypothesis(hold.trajectory, set.hypotheses[0], 4.5, 1.9));
  ExpectValidTrajectory(hold);

  // A wall across the lane at x = 6 … 8 m: holding the speed reaches it at 0.47 s, before the
  // emergency stop does (0.61 s), so the stop stays.
  const PlanResult wall =
      PlanTrajectory(RoadScene({{{6, -2}, {8, -2}, {8, 2}, {6, 2}}}), EmptySet(), options);
  ASSERT_EQ(wall.status, PlanStatus::kFallback);
  EXPECT_THAT(wall.reason, HasSubstr("emergency braking in the lane"));
  EXPECT_THAT(wall.reason, Not(HasSubstr("holding")));
  EXPECT_NEAR(wall.trajectory.controls.front().acceleration_mps2, -6.0, 1e-9);
}

TEST(PlannerTest, ModesThatRunTogetherAddTheirProbabilities) {
  // An observed pedestrian (existence 1) with four modes of 0.25: together for 1 s, then fanning
  // out 1 m apart per second in four directions.
  Hypothesis h;
  h.type = AgentType::kPedestrian;
  h.length_m = h.width_m = 0.6;
  const Vec2 directions[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
  for (const Vec2& d : directions) {
    HypothesisMode mode;
    mode.probability = 0.25;
    for (int k = 1; k <= kHypothesisSteps; ++k) {
      const double t = 0.1 * k;
      mode.positions.push_back(Vec2{20, 0} + d * std::max(0.0, t - 1.0));
      mode.headings.push_back(0.0);
    }
    h.modes.push_back(mode);
  }
  EXPECT_DOUBLE_EQ(CoLocatedModeProbability(h, 0, 0), 1.0);   // 0.1 s: all four together
  EXPECT_DOUBLE_EQ(CoLocatedModeProbability(h, 2, 11), 1.0);  // 1.2 s: 0.4 m apart at most
  EXPECT_DOUBLE_EQ(CoLocatedModeProbability(h, 1, 39), 0.25); // 4 s: 3 m apart
  // In the world: the first slices weigh 1 (forbidden at 0.3), the late ones 0.25 (risk).
  HypothesisSet set = EmptySet();
  set.hypotheses.push_back(h);
  const collision::CollisionWorld world =
      BuildCollisionWorld(RoadScene(), set, collision::CollisionWorldOptions{});
  int heavy = 0, light = 0;
  for (const collision::WorldObject& o : world.objects()) {
    if (o.hypothesis_index != 0) continue;
    if (o.slice_index <= 9) {
      EXPECT_DOUBLE_EQ(o.weight, 1.0) << o.slice_index;
      ++heavy;
    } else if (o.slice_index >= 30) {
      EXPECT_DOUBLE_EQ(o.weight, 0.25) << o.slice_index;
      ++light;
    }
  }
  EXPECT_EQ(heavy, 4 * 10);
  EXPECT_EQ(light, 4 * 10);
}

TEST(PlannerTest, AnExceptionInsideTheCycleIsAFallbackWithItsMessage) {
  HypothesisSet set = EmptySet();
  set.hypotheses.push_back(CrossingCar(1.0));
  set.hypotheses[0].modes[0].probability = 1.5;  // breaks ValidateHypothesisSet
  PlanResult result;
  ASSERT_NO_THROW(result = PlanTrajectory(RoadScene(), set, FastOptions()));
  EXPECT_EQ(result.status, PlanStatus::kFallback);
  EXPECT_THAT(result.reason, HasSubstr("exception"));
  EXPECT_THAT(result.reason, HasSubstr("probability"));
  ExpectValidTrajectory(result);
}

/// A certain car coming across the road along +y (side = +1, from the right) or −y (side = −1,
/// from the left) at x = 5 m at 6 m/s, which stops at t = 1 s with its front 0.9 m from the lane
/// centre and stays there: with its collision cover it reaches into the ego's box on the lane
/// (half width 0.95 m), where every stop of the ego from 8 m/s ends (x = 3.1 … 7.6 m from
/// t = 1.33 s on, the comfortable one x = 5.75 … 10.25 m), and the rear of the ego holding 8 m/s
/// (x = 5.5 m at t = 1 s) is not past it either.
Hypothesis CarStoppingAtTheEdgeOfTheLane(double side) {
  Hypothesis h = CrossingCar(1.0);
  h.heading = side * M_PI / 2;
  const double stopped_centre_y = -side * (0.9 + 0.5 * h.length_m);
  h.position = {5, stopped_centre_y - side * 6.0};
  for (int k = 1; k <= kHypothesisSteps; ++k) {
    const double t = k * kHypothesisStepSeconds;
    h.modes[0].positions[k - 1] = {5, stopped_centre_y - side * 6.0 * std::max(0.0, 1.0 - t)};
    h.modes[0].headings[k - 1] = h.heading;
  }
  return h;
}

TEST(PlannerTest, WhenNoStopIsClearSteeringAwayIsDrivenIfItTouchesNothingOrLater) {
  EXPECT_EQ(PlannerOptions{}.swerve_when_no_stop_is_clear_m, 1.5);  // on by default
  for (const double side : {1.0, -1.0}) {
    SCOPED_TRACE(side > 0.0 ? "car from the right" : "car from the left");
    HypothesisSet set = EmptySet();
    set.hypotheses.push_back(CarStoppingAtTheEdgeOfTheLane(side));
    PlannerOptions options = FallbackOptions();

    // Off: no candidate is clear of the car, the emergency stop in the lane is driven.
    options.swerve_when_no_stop_is_clear_m = 0.0;
    const PlanResult in_lane = PlanTrajectory(RoadScene(), set, options);
    ASSERT_EQ(in_lane.status, PlanStatus::kFallback);
    EXPECT_THAT(in_lane.reason, HasSubstr("no stop is clear"));
    EXPECT_THAT(in_lane.reason, Not(HasSubstr("steering")));
    EXPECT_TRUE(OverlapsHypothesis(in_lane.trajectory, set.hypotheses[0], 4.5, 1.9));

    // On: emergency braking towards the other side of the lane, away from the car.
    options.swerve_when_no_stop_is_clear_m = 1.5;
    const PlanResult away = PlanTrajectory(RoadScene(), set, options);
    ASSERT_EQ(away.status, PlanStatus::kFallback);
    EXPECT_THAT(away.reason, HasSubstr(std::string("emergency braking steering 1.5 m to the ") +
                                       (side > 0.0 ? "left" : "right") + " (clear)"));
    EXPECT_NEAR(away.trajectory.controls.front().acceleration_mps2, -6.0, 1e-9);
    EXPECT_NEAR(away.trajectory.states.back().speed_mps, 0.0, 1e-9);
    EXPECT_GT(side * away.trajectory.states.back().y_m, 0.2);  // moved away from the car
    EXPECT_LT(std::abs(away.trajectory.states.back().y_m), 1.5);
    EXPECT_FALSE(OverlapsHypothesis(away.trajectory, set.hypotheses[0], 4.5, 1.9));
    ExpectValidTrajectory(away);
  }
}

TEST(PlannerTest, BadOptionsThrowNamingTheField) {
  PlannerOptions options;
  options.deadline_ms = 0.0;
  EXPECT_THAT([&] { PlanTrajectory(RoadScene(), EmptySet(), options); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("deadline_ms")));
  options = PlannerOptions{};
  options.refiner = "gradient-descent";
  EXPECT_THAT([&] { PlanTrajectory(RoadScene(), EmptySet(), options); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("gradient-descent")));
  options = PlannerOptions{};
  options.max_agent_discs = 0;
  EXPECT_THROW(ValidatePlannerOptions(options), std::invalid_argument);
  for (double bad : {-1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    options = PlannerOptions{};
    options.parking_area_speed_mps = bad;
    EXPECT_THAT([&] { ValidatePlannerOptions(options); },
                ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("parking_area_speed_mps")));
    options = PlannerOptions{};
    options.swerve_when_no_stop_is_clear_m = bad;
    EXPECT_THAT([&] { ValidatePlannerOptions(options); },
                ::testing::ThrowsMessage<std::invalid_argument>(
                    HasSubstr("swerve_when_no_stop_is_clear_m")));
    options = PlannerOptions{};
    options.parking_area_radius_m = bad;
    EXPECT_THAT([&] { ValidatePlannerOptions(options); },
                ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("parking_area_radius_m")));
  }
  EXPECT_NO_THROW(ValidatePlannerOptions(PlannerOptions{}));
}

TEST(PlannerTest, BrakingTrajectoryStopsAndKeepsTheBounds) {
  EgoState start;
  start.speed_mps = kSpeed;
  start.steering_rad = 0.1;  // lateral acceleration 8² · tan 0.1 / 2.8 ≈ 2.3 m/s², in bounds
  const VehicleLimits limits;
  const EgoTrajectory braking = BrakingTrajectory(start, limits, 4.0, 40, 0.1);
  EXPECT_THAT(CheckTrajectory(braking, limits), IsEmpty());
  ASSERT_EQ(braking.states.size(), 41u);
  // 8 m/s at 4 m/s² stops after 2 s and 8 m (v²/2a); the steering returns to 0 at 0.6 rad/s.
  EXPECT_NEAR(braking.states[20].speed_mps, 0.0, 1e-9);
  EXPECT_NEAR(braking.states.back().steering_rad, 0.0, 1e-9);
  EXPECT_LT(braking.PathLength(), 8.0 + 1e-6);
  EXPECT_GT(braking.PathLength(), 7.5);
}

TEST(PlannerTest, LaneKeepingBrakingEndsInTheLane) {
  // 0.5 m left of a straight route along +x and turned 8° away from it, at 9 m/s.
  EgoState start;
  start.y_m = 0.5;
  start.heading_rad = 8.0 * M_PI / 180.0;
  start.speed_mps = 9.0;
  const VehicleLimits limits;
  const std::vector<Vec2> route = {{-10, 0}, {200, 0}};
  const EgoTrajectory straight = BrakingTrajectory(start, limits, 4.0, 40, 0.1);
  const EgoTrajectory kept = LaneKeepingBrakingTrajectory(start, route, limits, 4.0, 40, 0.1);
  EXPECT_THAT(CheckTrajectory(kept, limits), IsEmpty());
  ASSERT_EQ(kept.states.size(), 41u);
  EXPECT_NEAR(kept.states.back().speed_mps, 0.0, 1e-9);
  // The same deceleration: the same distance along the path (chords of a curve are a little
  // shorter than the arc).
  EXPECT_NEAR(kept.PathLength(), straight.PathLength(), 1e-3);
  // The straight stop runs on along its heading, away from the lane; the lane-keeping one turns
  // back toward the lane (the steering rate bounds how fast) and ends nearer it.
  EXPECT_GT(straight.states.back().y_m, 1.0);
  EXPECT_LT(std::abs(kept.states.back().y_m), 0.5 * straight.states.back().y_m);
  EXPECT_LT(kept.states.back().heading_rad, 0.0);
  // Without a route it is the straight stop.
  const EgoTrajectory no_route = LaneKeepingBrakingTrajectory(start, {}, limits, 4.0, 40, 0.1);
  EXPECT_EQ(no_route.states.back().y_m, straight.states.back().y_m);
}

TEST(PlannerTest, TheFallbackKeepsToTheLaneWhenTheStraightStopHitsAnObstacle) {
  // A static obstacle on the left beyond the lane's edge; the ego starts 0.5 m left of the lane
  // centre and turned 8° toward it. Every cycle falls back (no time is ever enough to sample).
  const Scene scene = RoadScene({{{6, 2.2}, {12, 2.2}, {12, 3.5}, {6, 3.5}}});
  PlannerOptions options = FastOptions();
  options.min_sampling_ms = 1e9;
  EgoState start;
  start.y_m = 0.5;
  start.heading_rad = 8.0 * M_PI / 180.0;
  start.speed_mps = 9.0;
  const PlanResult result = PlanTrajectory(scene, EmptySet(), options, start);
  EXPECT_EQ(result.status, PlanStatus::kFallback);
  ExpectValidTrajectory(result);
  EXPECT_THAT(result.reason, Not(HasSubstr("emergency")));
  EXPECT_THAT(result.reason, Not(HasSubstr("straight ahead")));
  ASSERT_FALSE(result.trajectory.controls.empty());
  EXPECT_NEAR(result.trajectory.controls.front().acceleration_mps2, -4.0, 1e-9);
  // The straight stop from there touches the obstacle; the returned one does not.
  const collision::CollisionWorld world =
      BuildCollisionWorld(scene, EmptySet(), collision::CollisionWorldOptions{});
  auto touches = [&](const EgoTrajectory& t) {
    for (const EgoState& s : t.states)
      if (world.Query(EgoBox(s, 4.5, 1.9), s.t_s, options.forbid_weight_threshold).in_collision)
        return true;
    return false;
  };
  EXPECT_TRUE(touches(BrakingTrajectory(start, options.sampler.limits, 4.0, 40, 0.1)));
  EXPECT_FALSE(touches(result.trajectory));
}

TEST(PlannerTest, AShortDeadlineShrinksTheReservesInsteadOfBeingRefused) {
  // 10 ms against the default 20 ms refinement reserve: the reserve becomes 4 ms.
  PlannerOptions options;
  options.deadline_ms = 10.0;
  EXPECT_NO_THROW(ValidatePlannerOptions(options));
  PlanResult result;
  ASSERT_NO_THROW(result = PlanTrajectory(RoadScene(), EmptySet(), options));
  ExpectValidTrajectory(result);
  options.refinement_reserve_ms = -1.0;
  EXPECT_THROW(ValidatePlannerOptions(options), std::invalid_argument);
}

TEST(PlannerTest, AHypothesisSetTooLargeForTheDeadlineIsCut) {
  // 3,000 pedestrians standing 60–90 m off the road (120,000 slices) against a 5 ms deadline:
  // the world stops taking them when the sampler's minimum would be gone.
  HypothesisSet set = EmptySet();
  for (int k = 0; k < 3000; ++k) {
    Hypothesis h;
    h.type = AgentType::kPedestrian;
    h.position = {-10.0 + 0.07 * k, 60.0 + 0.01 * k};
    h.length_m = h.width_m = 0.6;
    HypothesisMode mode;
    mode.positions.assign(kHypothesisSteps, h.position);
    mode.headings.assign(kHypothesisSteps, 0.0);
    h.modes.push_back(mode);
    set.hypotheses.push_back(h);
  }
  PlannerOptions options = FastOptions();
  options.deadline_ms = 5.0;
  PlanResult result;
  ASSERT_NO_THROW(result = PlanTrajectory(RoadScene(), set, options));
  EXPECT_EQ(result.status, PlanStatus::kFallback);
  EXPECT_THAT(result.reason, HasSubstr("of 3000 hypotheses"));
  EXPECT_LT(result.load.collision_objects, 3000 * kHypothesisSteps);
  ExpectValidTrajectory(result);
}

TEST(PlannerTest, CollisionWorldHoldsStaticObjectsAndEveryModeSlice) {
  const Scene scene = RoadScene({{{30, -2}, {34, -2}, {34, 2}, {30, 2}}});
  HypothesisSet set = EmptySet();
  Hypothesis two_modes = CrossingCar(0.5);
  two_modes.modes.push_back(two_modes.modes[0]);
  two_modes.modes[0].probability = 0.75;
  two_modes.modes[1].probability = 0.25;
  // 10 m apart at every step: neither adds to the other (CoLocatedModeProbability).
  for (Vec2& p : two_modes.modes[1].positions) p.x += 10.0;
  set.hypotheses.push_back(two_modes);
  set.hypotheses.push_back(CrossingCar(1.0));
  Hypothesis ego = CrossingCar(1.0);
  ego.hidden = false;
  ego.track_index = scene.sdc_index();  // the ego's own hypothesis is skipped
  set.hypotheses.push_back(ego);
  const collision::CollisionWorld world = BuildCollisionWorld(scene, set, {});
  // 2 road edges + 1 building + (2 + 1) modes × 40 slices.
  EXPECT_EQ(world.size(), 3u + 3u * kHypothesisSteps);
  int agent_objects = 0;
  for (const collision::WorldObject& object : world.objects()) {
    if (object.kind != collision::ObjectKind::kAgent) continue;
    ++agent_objects;
    EXPECT_NE(object.hypothesis_index, 2);
    const double expected = object.hypothesis_index == 1 ? 1.0
                            : object.mode_index == 0     ? 0.5 * 0.75
                                                         : 0.5 * 0.25;
    EXPECT_DOUBLE_EQ(object.weight, expected);
    // Slice k stands for t = (k + 1) · 0.1 s.
    EXPECT_NEAR(0.5 * (object.t_begin_s + object.t_end_s), (object.slice_index + 1) * 0.1, 1e-9);
  }
  EXPECT_EQ(agent_objects, 3 * kHypothesisSteps);
}

TEST(PlannerTest, JsonHoldsTheDocumentedKeysAndTheTrajectory) {
  HypothesisSet set = EmptySet();
  set.hypotheses.push_back(CrossingCar(1.0));
  const PlanResult result = PlanTrajectory(RoadScene(), set, FastOptions());
  const nlohmann::json j =
      nlohmann::json::parse(PlanResultToJson(result, {"road", "test", "none", 200.0}));
  for (const char* key : {"scenario_id", "predictor", "refiner", "deadline_ms", "status", "reason",
                          "sampler_status", "ompl_status", "refinement_status", "cost",
                          "cost_source", "progress_m", "trajectory", "load"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["status"], PlanStatusName(result.status));
  EXPECT_EQ(j["scenario_id"], "road");
  ASSERT_EQ(j["trajectory"].size(), result.trajectory.states.size());
  for (std::size_t k = 0; k < result.trajectory.states.size(); ++k) {
    const nlohmann::json& row = j["trajectory"][k];
    const EgoState& s = result.trajectory.states[k];
    EXPECT_DOUBLE_EQ(row["t"].get<double>(), s.t_s);
    EXPECT_DOUBLE_EQ(row["x"].get<double>(), s.x_m);
    EXPECT_DOUBLE_EQ(row["y"].get<double>(), s.y_m);
    EXPECT_DOUBLE_EQ(row["heading"].get<double>(), s.heading_rad);
    EXPECT_DOUBLE_EQ(row["speed"].get<double>(), s.speed_mps);
    EXPECT_DOUBLE_EQ(row["steering"].get<double>(), s.steering_rad);
    const double a = k < result.trajectory.controls.size()
                         ? result.trajectory.controls[k].acceleration_mps2
                         : 0.0;
    EXPECT_DOUBLE_EQ(row["acceleration"].get<double>(), a);
  }
  const nlohmann::json& load = j["load"];
  EXPECT_EQ(load["hypotheses"], 1);
  EXPECT_EQ(load["hidden_hypotheses"], 1);
  EXPECT_EQ(load["trajectories"], 1);
  EXPECT_EQ(load["collision_objects"], result.load.collision_objects);
  EXPECT_EQ(load["collision_checks"], result.load.collision_checks);
  EXPECT_EQ(load["refinement_iterations"], result.load.refinement_iterations);
  for (const char* key : {"prediction", "world_build", "sampling", "refinement", "total"})
    EXPECT_TRUE(load["times_ms"].contains(key)) << key;
  EXPECT_DOUBLE_EQ(load["times_ms"]["total"].get<double>(), result.load.total_ms);
}

TEST(PlanningCycleTest, RunsObservePredictPlanOnAGeneratedScene) {
  const Scene scene = GenerateScene(GeneratorOptions{}, 1);
  PlanningCycleOptions options;
  options.planner = FastOptions("ipopt");
  PlanningCycleResult cycle;
  ASSERT_NO_THROW(cycle = RunPlanningCycle(scene, options));
  EXPECT_EQ(cycle.hypotheses.predictor, "worst-case");
  ExpectValidTrajectory(cycle.plan);
  int expected_hypotheses = 0;
  for (const Hypothesis& h : cycle.hypotheses.hypotheses)
    if (h.track_index != scene.sdc_index()) ++expected_hypotheses;
  EXPECT_EQ(cycle.plan.load.hypotheses, expected_hypotheses);
  EXPECT_EQ(cycle.plan.load.hidden_hypotheses, cycle.hypotheses.HiddenCount());
  EXPECT_GT(cycle.plan.load.prediction_ms, 0.0);
  EXPECT_GE(cycle.plan.load.total_ms, cycle.plan.load.prediction_ms);

  options.predictor = "crystal-ball";
  EXPECT_THAT([&] { RunPlanningCycle(scene, options); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("crystal-ball")));
  options.predictor = "worst-case";
  options.occlusion_level = 1.5;
  EXPECT_THROW(RunPlanningCycle(scene, options), std::invalid_argument);
}

// `occplan plan` end to end.
TEST(PlanCommandTest, WritesPlanJsonWithTheDocumentedKeys) {
  const std::string dir = testing::TempDir();
  const std::string out = dir + "/plan.json";
  const std::string picture = dir + "/plan.png";
  const testing::CliResult run =
      testing::RunCli({"plan", "generated:straight:3", "--predictor", "worst-case", "--refiner",
                       "none", "--out", out, "--picture", picture});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(testing::ReadFile(out));
  for (const char* key : {"status", "reason", "cost", "trajectory", "load"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["refiner"], "none");
  EXPECT_EQ(j["predictor"], "worst-case");
  ASSERT_EQ(j["trajectory"].size(), 41u);
  for (const char* key : {"t", "x", "y", "heading", "speed", "acceleration", "steering"})
    EXPECT_TRUE(j["trajectory"][0].contains(key)) << key;
  for (const char* key : {"hypotheses", "hidden_hypotheses", "trajectories", "collision_objects",
                          "collision_checks", "times_ms", "refinement_iterations"})
    EXPECT_TRUE(j["load"].contains(key)) << key;
  EXPECT_TRUE(std::filesystem::exists(picture));
  EXPECT_THAT(run.out, HasSubstr("wrote"));
}

TEST(PlanCommandTest, PlansWithTheShippedMatchInformerCheckpoint) {
  const std::string dir = testing::TempDir();
  const std::string out = dir + "/plan-matchinformer.json";
  const std::string model = std::string(OCCPLAN_SOURCE_DIR) + "/models/matchinformer-small.pt";
  const testing::CliResult run = testing::RunCli(
      {"plan", "generated:straight:3", "--predictor", "matchinformer", "--model", model,
       "--refiner", "ipopt", "--deadline-ms", "200", "--out", out});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(testing::ReadFile(out));
  EXPECT_EQ(j["predictor"], "matchinformer");
  EXPECT_EQ(j["refiner"], "ipopt");
  ASSERT_EQ(j["trajectory"].size(), 41u);
  const nlohmann::json& load = j["load"];
  // The model predicted hidden agents, each a hypothesis with its modes and slices.
  EXPECT_GT(load["hidden_hypotheses"].get<int>(), 0);
  EXPECT_GE(load["hypotheses"].get<int>(), load["hidden_hypotheses"].get<int>());
  EXPECT_GE(load["trajectories"].get<int>(), load["hypotheses"].get<int>());
  EXPECT_GT(load["collision_objects"].get<int>(), load["trajectories"].get<int>());
  EXPECT_GT(load["times_ms"]["prediction"].get<double>(), 0.0);
  EXPECT_LE(load["times_ms"]["world_build"].get<double>() +
                load["times_ms"]["sampling"].get<double>() +
                load["times_ms"]["refinement"].get<double>(),
            load["times_ms"]["total"].get<double>());
  // Whatever the outcome, the trajectory's rows keep the bounds.
  EXPECT_TRUE(j["status"] == "ok" || j["status"] == "fallback") << j["status"];
  const VehicleLimits limits;
  for (const nlohmann::json& row : j["trajectory"]) {
    EXPECT_GE(row["speed"].get<double>(), limits.min_speed_mps - 1e-9);
    EXPECT_LE(row["speed"].get<double>(), limits.max_speed_mps + 1e-9);
    EXPECT_LE(std::fabs(row["steering"].get<double>()), limits.max_steering_rad + 1e-9);
    EXPECT_GE(row["acceleration"].get<double>(), limits.min_acceleration_mps2 - 1e-9);
    EXPECT_LE(row["acceleration"].get<double>(), limits.max_acceleration_mps2 + 1e-9);
  }
}

TEST(PlanCommandTest, BadFlagsGiveOneLineErrorsAndNoOutput) {
  const std::string dir = testing::TempDir();
  const std::string out = dir + "/plan.json";
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--predictor", "crystal-ball"}, "crystal-ball"},
      {{"--predictor", "matchinformer"}, "--model"},
      {{"--predictor", "worst-case", "--deadline-ms", "0"}, "--deadline-ms"},
      {{"--predictor", "worst-case", "--occlusion-level", "1.5"}, "--occlusion-level"},
      {{"--predictor", "worst-case", "--refiner", "newton"}, "newton"},
  };
  testing::ExpectOneLineErrorsAndNoOutput({"plan", "generated:straight:3", "--out", out}, cases, out);
}

}  // namespace
}  // namespace occplan::planners
