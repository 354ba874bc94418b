// The ego's motion model: the reference integrator every planner output is rolled out with.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "occplan/planners/trajectory.h"

namespace occplan::planners {
namespace {

using ::testing::HasSubstr;

EgoState Start(double speed) {
  EgoState s;
  s.speed_mps = speed;
  return s;
}

TEST(TrajectoryTest, StraightConstantSpeedIsExact) {
  const VehicleLimits limits;
  const EgoTrajectory t = RolloutTrajectory(Start(8.0), std::vector<EgoControl>(40), 0.1, limits);
  ASSERT_EQ(t.states.size(), 41u);
  ASSERT_EQ(t.controls.size(), 40u);
  EXPECT_NEAR(t.states.back().x_m, 32.0, 1e-9);
  EXPECT_NEAR(t.states.back().y_m, 0.0, 1e-12);
  EXPECT_NEAR(t.states.back().t_s, 4.0, 1e-9);
  EXPECT_NEAR(t.PathLength(), 32.0, 1e-9);
  EXPECT_NEAR(t.duration_s(), 4.0, 1e-9);
  EXPECT_TRUE(CheckTrajectory(t, limits).empty());
}

TEST(TrajectoryTest, ConstantAccelerationFollowsTheKinematicFormula) {
  const VehicleLimits limits;
  const EgoTrajectory t =
      RolloutTrajectory(Start(2.0), std::vector<EgoControl>(20, {1.5, 0.0}), 0.1, limits);
  // x = v0 t + a t² / 2 at t = 2 s.
  EXPECT_NEAR(t.states.back().x_m, 2.0 * 2.0 + 0.5 * 1.5 * 4.0, 1e-9);
  EXPECT_NEAR(t.states.back().speed_mps, 5.0, 1e-12);
}

TEST(TrajectoryTest, ConstantSteeringDrivesTheBicycleCircle) {
  VehicleLimits limits;
  EgoState start = Start(5.0);
  start.steering_rad = 0.2;
  const EgoTrajectory t = RolloutTrajectory(start, std::vector<EgoControl>(40), 0.1, limits);
  // Radius R = L / tan δ; the heading turns by v t / R; the centre of the circle is (0, R).
  const double radius = limits.wheelbase_m / std::tan(0.2);
  const double turned = 5.0 * 4.0 / radius;
  EXPECT_NEAR(t.states.back().heading_rad, std::remainder(turned, 2 * M_PI), 1e-6);
  EXPECT_NEAR(t.states.back().x_m, radius * std::sin(turned), 1e-5);
  EXPECT_NEAR(t.states.back().y_m, radius * (1.0 - std::cos(turned)), 1e-5);
}

TEST(TrajectoryTest, BrakingStopsWithoutReversingAndControlsStayInBounds) {
  const VehicleLimits limits;
  std::vector<EgoControl> controls(40, {-20.0, 5.0});  // Beyond both bounds.
  const EgoTrajectory t = RolloutTrajectory(Start(3.0), controls, 0.1, limits);
  EXPECT_EQ(t.states.back().speed_mps, 0.0);
  EXPECT_NEAR(t.states.back().steering_rad, limits.max_steering_rad, 1e-12);
  for (const EgoControl& u : t.controls) {
    EXPECT_GE(u.acceleration_mps2, limits.min_acceleration_mps2);
    EXPECT_LE(u.steering_rate_radps, limits.max_steering_rate_radps);
  }
  // 3 m/s at 6 m/s² stops in 0.5 s after 0.75 m of (slightly curved) path.
  EXPECT_NEAR(t.PathLength(), 0.75, 1e-3);
  EXPECT_LT(t.states.back().x_m, 0.75);
  EXPECT_TRUE(CheckTrajectory(t, limits).empty());
}

TEST(TrajectoryTest, CheckNamesTheStepAndTheBound) {
  const VehicleLimits limits;
  EgoTrajectory t = RolloutTrajectory(Start(8.0), std::vector<EgoControl>(10), 0.1, limits);
  t.states[4].x_m += 0.5;  // Off the dynamics at steps 4 and 5.
  t.controls[7].acceleration_mps2 = 9.0;
  t.states[9].speed_mps = 20.0;
  const std::vector<std::string> problems = CheckTrajectory(t, limits);
  auto mentions = [&](const std::string& what) {
    for (const std::string& p : problems)
      if (p.find(what) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(mentions("step 4: off the bicycle dynamics")) << ::testing::PrintToString(problems);
  EXPECT_TRUE(mentions("step 7: acceleration 9"));
  EXPECT_TRUE(mentions("step 9: speed 20 m/s above max_speed_mps 15"));
  t.controls.pop_back();
  EXPECT_THAT(CheckTrajectory(t, limits).front(), HasSubstr("controls"));
}

TEST(TrajectoryTest, AtInterpolatesAndClamps) {
  const VehicleLimits limits;
  const EgoTrajectory t = RolloutTrajectory(Start(10.0), std::vector<EgoControl>(10), 0.1, limits);
  EXPECT_NEAR(t.At(0.25).x_m, 2.5, 1e-9);
  EXPECT_NEAR(t.At(-1.0).x_m, 0.0, 1e-12);
  EXPECT_NEAR(t.At(9.0).x_m, 10.0, 1e-9);
  EXPECT_THROW(EgoTrajectory{}.At(0.0), std::logic_error);
}

TEST(TrajectoryTest, BadInputIsRefusedByName) {
  VehicleLimits limits;
  EgoState start = Start(1.0);
  start.x_m = std::nan("");
  EXPECT_THROW(RolloutTrajectory(start, {}, 0.1, limits), std::invalid_argument);
  EXPECT_THROW(RolloutTrajectory(Start(1.0), {}, 0.0, limits), std::invalid_argument);
  limits.wheelbase_m = -1.0;
  try {
    RolloutTrajectory(Start(1.0), {}, 0.1, limits);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("wheelbase_m"));
  }
}

/// A U-turn: out along y = 0 to x = 100, across, and back along y = 3.6 (a parking aisle).
const std::vector<Vec2> kHairpin = {{0, 0}, {100, 0}, {100, 3.6}, {0, 3.6}};

TEST(TrajectoryTest, RouteArcsFollowTheLegTheEgoDrivesOn) {
  // 2 m left of the way out, driving on along it at 8 m/s: nearer the way back all along.
  EgoState start = Start(8.0);
  start.x_m = 10.0;
  start.y_m = 2.0;
  const EgoTrajectory straight = RolloutTrajectory(start, std::vector<EgoControl>(30), 0.1, VehicleLimits{});
  const ArcLengthPath route(kHairpin);
  const std::vector<double> arcs = RouteArcsOfStates(route, straight.states);
  ASSERT_EQ(arcs.size(), straight.states.size());
  for (std::size_t k = 0; k < arcs.size(); ++k)
    EXPECT_NEAR(arcs[k], straight.states[k].x_m, 1e-9) << "state " << k;
  EXPECT_TRUE(RouteArcsOfStates(ArcLengthPath(), straight.states).empty());
  // Progress is first to last of those arcs: the 30 steps along the way out, not the distance
  // to the way back's nearer point.
  EXPECT_NEAR(RouteProgressOfStates(route, straight.states),
              straight.states.back().x_m - straight.states.front().x_m, 1e-9);
  EXPECT_EQ(RouteProgressOfStates(ArcLengthPath(), straight.states), 0.0);
  EXPECT_EQ(RouteProgressOfStates(route, {}), 0.0);
  // The start is looked for on the first kReferenceStartWindowM only.
  EXPECT_NEAR(RouteArcAtStart(route, {10.0, 2.0}), 10.0, 1e-9);
  EXPECT_NEAR(NextRouteArc(route, 10.0, {10.0, 2.0}, {11.0, 2.0}), 11.0, 1e-9);
}

TEST(TrajectoryTest, PurePursuitAtAFollowedArcSteersAlongItsOwnLeg) {
  const ArcLengthPath route(kHairpin);
  EgoState state = Start(5.0);
  state.x_m = 10.0;
  state.y_m = 2.0;
  // At its own arc length the target lies ahead on the way out: steer right, towards y = 0.
  EXPECT_LT(PurePursuitSteering(state, route, 10.0, VehicleLimits{}), 0.0);
  // The nearest projection is on the way back, whose target lies behind: it steers left, about.
  EXPECT_GT(PurePursuitSteering(state, route, VehicleLimits{}), 0.1);
}

}  // namespace
}  // namespace occplan::planners
