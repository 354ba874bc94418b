// Tests of the OMPL space-time sampler: progress on a free road, a static obstacle across the
// road, yielding to a crossing agent and passing a light one (with its risk counted), the
// deadline, the statuses of expected failures, reproducibility from the seed, and input errors.
// Worlds are built directly from WorldObject lists.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/collision/world.h"
#include "occplan/planners/sampler.h"
#include "occplan/planners/trajectory.h"
#include "occplan/scene/geometry.h"

namespace occplan::planners {
namespace {

using collision::CollisionWorld;
using collision::ObjectKind;
using collision::WorldObject;
using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSpeed = 8.0;  // Start and reference speed [m/s].

WorldObject Box(Vec2 center, double heading, double length, double width, double t_begin_s,
                double t_end_s, double weight, ObjectKind kind) {
  return BoxObject({center, heading, length, width}, t_begin_s, t_end_s, weight, kind);
}

/// A straight road along +x with edges at y = ±4 m (the lane is centred on y = 0).
std::vector<WorldObject> Road() {
  return {Box({90.0, 4.1}, 0.0, 220.0, 0.2, -kInf, kInf, 1.0, ObjectKind::kRoadEdge),
          Box({90.0, -4.1}, 0.0, 220.0, 0.2, -kInf, kInf, 1.0, ObjectKind::kRoadEdge)};
}

const std::vector<Vec2> kRoute = {{-10.0, 0.0}, {200.0, 0.0}};

/// A 4.5 m × 2 m car crossing the road along +y at x = 16 m (where an ego at 8 m/s is at
/// t = 2 s): centred on the lane at t = 2 s, at 6 m/s, as 0.1 s slices from t = 1 s to 3 s.
/// It overlaps the ego's lane (|y| < 1 m) between about t = 1.46 s and 2.54 s.
std::vector<WorldObject> CrossingAgent(double weight) {
  std::vector<WorldObject> slices;
  for (int k = 0; k <= 20; ++k) {
    const double t = 1.0 + 0.1 * k;
    WorldObject slice = Box({16.0, 6.0 * (t - 2.0)}, M_PI / 2, 4.5, 2.0, t - 0.05, t + 0.05, weight,
                            ObjectKind::kAgent);
    slice.hypothesis_index = 0;
    slice.mode_index = 0;
    slice.slice_index = k;
    slices.push_back(slice);
  }
  return slices;
}

std::vector<WorldObject> Join(std::vector<WorldObject> a, const std::vector<WorldObject>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

EgoState Start() {
  EgoState start;
  start.speed_mps = kSpeed;
  return start;
}

/// Iteration-bound options: the deadline is far, so the result depends on the seed only.
SamplerOptions BudgetOptions(std::int64_t iterations = 3000) {
  SamplerOptions options;
  options.reference_speed_mps = kSpeed;
  options.max_iterations = iterations;
  options.deadline_ms = 60000.0;
  return options;
}

/// Times [s] of the trajectory's states whose ego box overlaps a forbidden object.
std::vector<double> CollisionTimes(const EgoTrajectory& trajectory, const CollisionWorld& world,
                                   const SamplerOptions& options) {
  std::vector<double> times;
  for (const EgoState& s : trajectory.states)
    if (world.InCollision(EgoBox(s, options.ego_length_m, options.ego_width_m), s.t_s,
                          options.forbid_weight_threshold))
      times.push_back(s.t_s);
  return times;
}

void ExpectWholeHorizon(const SamplerResult& result, const SamplerOptions& options) {
  ASSERT_EQ(result.trajectory.controls.size(), 40u);
  ASSERT_EQ(result.trajectory.states.size(), 41u);
  EXPECT_DOUBLE_EQ(result.trajectory.step_s, options.step_s);
  EXPECT_NEAR(result.trajectory.duration_s(), options.horizon_s, 1e-9);
  EXPECT_THAT(CheckTrajectory(result.trajectory, options.limits), ::testing::IsEmpty());
}

TEST(SamplerTest, FreeStraightRoadProgressesNearTheReferenceSpeed) {
  const CollisionWorld world(Road());
  const SamplerOptions options = BudgetOptions();
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_EQ(result.status, SamplerStatus::kExactSolution) << SamplerStatusName(result.status);
  EXPECT_EQ(result.ompl_status, "Exact solution");
  ExpectWholeHorizon(result, options);
  EXPECT_GE(result.progress_m, 0.8 * kSpeed * options.horizon_s);
  EXPECT_THAT(CollisionTimes(result.trajectory, world, options), ::testing::IsEmpty());
  EXPECT_GE(result.solutions, 1);
  EXPECT_GT(result.validity_checks, 0);
  EXPECT_LE(result.iterations, options.max_iterations);
  EXPECT_GE(result.first_solution_ms, 0.0);
  EXPECT_TRUE(result.stoppable);
  // The first state is the start.
  EXPECT_DOUBLE_EQ(result.trajectory.states.front().x_m, 0.0);
  EXPECT_DOUBLE_EQ(result.trajectory.states.front().speed_mps, kSpeed);
  // Progress is the arc-length gain of the last state along the route (here: its x).
  EXPECT_NEAR(result.progress_m, result.trajectory.states.back().x_m, 1e-9);
  // The trajectory is the rollout of its own controls.
  const EgoTrajectory rerolled = RolloutTrajectory(
      result.trajectory.states.front(), result.trajectory.controls, options.step_s, options.limits);
  EXPECT_EQ(rerolled.states.back().x_m, result.trajectory.states.back().x_m);
  EXPECT_EQ(rerolled.states.back().y_m, result.trajectory.states.back().y_m);
}

TEST(SamplerTest, AStartBesideAUTurnsWayBackDrivesOnAlongItsOwnLeg) {
  // A parking aisle's route: out along y = 0 to x = 110, across, back along y = 3.6. The ego
  // has drifted 2 m left, nearer the way back (1.6 m) than its own lane: progress is along the
  // way out, so the plan drives on in +x; credited with the way back's arc length, it would
  // turn about or stop (every metre in +x would count as lost progress).
  const std::vector<Vec2> hairpin = {{-10.0, 0.0}, {110.0, 0.0}, {110.0, 3.6}, {-10.0, 3.6}};
  const CollisionWorld world(std::vector<WorldObject>{});
  const SamplerOptions options = BudgetOptions();
  EgoState start = Start();
  start.y_m = 2.0;
  const SamplerResult result = SampleTrajectory(start, hairpin, world, options);
  EXPECT_EQ(result.status, SamplerStatus::kExactSolution) << SamplerStatusName(result.status);
  EXPECT_GE(result.progress_m, 0.8 * kSpeed * options.horizon_s);
  EXPECT_GE(result.trajectory.states.back().x_m, 0.8 * kSpeed * options.horizon_s);
  // Progress is the gain along the way out: the last state's x less the start's.
  EXPECT_NEAR(result.progress_m, result.trajectory.states.back().x_m, 0.5);
}

TEST(SamplerTest, StaticObstacleAcrossTheRoadIsNeverEntered) {
  // A 1 m deep wall across the whole road, its near face 21.5 m ahead of the ego's centre.
  const CollisionWorld world(Join(
      Road(), {Box({22.0, 0.0}, 0.0, 1.0, 10.0, -kInf, kInf, 1.0, ObjectKind::kStaticObstacle)}));
  const SamplerOptions options = BudgetOptions();
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_EQ(result.status, SamplerStatus::kExactSolution) << SamplerStatusName(result.status);
  ExpectWholeHorizon(result, options);
  EXPECT_THAT(CollisionTimes(result.trajectory, world, options), ::testing::IsEmpty());
  for (const EgoState& s : result.trajectory.states)
    EXPECT_LE(s.x_m + 0.5 * options.ego_length_m, 21.5) << "at t = " << s.t_s;
  // It had to slow down: from 8 m/s, 32 m are needed but 19.25 m are available.
  EXPECT_LT(result.trajectory.states.back().speed_mps, kSpeed);
  EXPECT_LE(result.progress_m, 19.25 + 1e-9);
  // And it ends able to stop short of the wall: braking at padding_deceleration_mps2 from the
  // last state covers v² / 2a (within a step's worth of discretisation).
  EXPECT_TRUE(result.stoppable);
  const EgoState& last = result.trajectory.states.back();
  EXPECT_LE(last.x_m + 0.5 * options.ego_length_m +
                last.speed_mps * last.speed_mps / (2.0 * options.padding_deceleration_mps2),
            21.5 + 0.1);
}

TEST(SamplerTest, YieldsToACrossingAgent) {
  const SamplerOptions options = BudgetOptions();
  const CollisionWorld free_world(Road());
  const CollisionWorld world(Join(Road(), CrossingAgent(1.0)));
  const SamplerResult free_result = SampleTrajectory(Start(), kRoute, free_world, options);
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  ASSERT_EQ(result.status, SamplerStatus::kExactSolution) << SamplerStatusName(result.status);
  ExpectWholeHorizon(result, options);
  EXPECT_THAT(CollisionTimes(result.trajectory, world, options), ::testing::IsEmpty());
  // While the agent is in the lane the ego is behind the crossing point (x = 16 m).
  for (const EgoState& s : result.trajectory.states) {
    if (s.t_s >= 1.5 && s.t_s <= 2.5) {
      EXPECT_LT(s.x_m, 16.0) << "at t = " << s.t_s;
    }
  }
  // Yielding costs progress: at 8 m/s the ego would have been at the crossing at t = 2 s.
  EXPECT_LT(result.progress_m, free_result.progress_m - 3.0);
  EXPECT_DOUBLE_EQ(result.risk, 0.0);
}

TEST(SamplerTest, AgentBelowTheWeightThresholdIsPassableAtARisk) {
  SamplerOptions options = BudgetOptions();
  options.forbid_weight_threshold = 0.3;
  const double weight = 0.1;
  const CollisionWorld world(Join(Road(), CrossingAgent(weight)));
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  ASSERT_EQ(result.status, SamplerStatus::kExactSolution) << SamplerStatusName(result.status);
  ExpectWholeHorizon(result, options);
  // Driving through the light agent is worth more than yielding to it.
  EXPECT_GE(result.progress_m, 0.8 * kSpeed * options.horizon_s);
  EXPECT_GT(result.risk, 0.0);
  // The risk is the agent's weight summed over the overlapping steps, times the step.
  double expected = 0.0;
  for (std::size_t k = 1; k < result.trajectory.states.size(); ++k) {
    const EgoState& s = result.trajectory.states[k];
    expected += world
                    .Query(EgoBox(s, options.ego_length_m, options.ego_width_m), s.t_s,
                           options.forbid_weight_threshold)
                    .risk *
                options.step_s;
  }
  EXPECT_NEAR(result.risk, expected, 1e-12);
  // Every overlapping step adds weight · step, at most one slice at a time.
  EXPECT_LE(result.risk, weight * options.horizon_s + 1e-12);
  // Progress counts up to the reference speed's distance over the horizon.
  EXPECT_NEAR(result.objective,
              std::min(result.progress_m, options.reference_speed_mps * options.horizon_s) -
                  options.risk_weight * result.risk - options.effort_weight * result.effort,
              1e-9);
  // At the threshold itself the same agent is forbidden.
  options.forbid_weight_threshold = weight;
  const SamplerResult forbidden = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_THAT(CollisionTimes(forbidden.trajectory, world, options), ::testing::IsEmpty());
  EXPECT_DOUBLE_EQ(forbidden.risk, 0.0);
}

TEST(SamplerTest, HonoursTheDeadline) {
  const CollisionWorld world(Join(Road(), CrossingAgent(1.0)));
  SamplerOptions options;
  options.reference_speed_mps = kSpeed;
  options.deadline_ms = 20.0;
  options.max_iterations = std::int64_t{1} << 40;
  const auto begin = std::chrono::steady_clock::now();
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  const double elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
  EXPECT_LE(elapsed_ms, 20.0 + 15.0);
  EXPECT_LE(result.sampling_ms, elapsed_ms);
  EXPECT_GT(result.iterations, 0);
  EXPECT_LT(result.iterations, options.max_iterations);
  ExpectWholeHorizon(result, options);
}

TEST(SamplerTest, StartInCollisionIsAnInvalidStart) {
  const CollisionWorld world(Join(
      Road(), {Box({1.0, 0.0}, 0.0, 2.0, 2.0, -kInf, kInf, 1.0, ObjectKind::kStaticObstacle)}));
  const SamplerOptions options = BudgetOptions();
  SamplerResult result;
  ASSERT_NO_THROW(result = SampleTrajectory(Start(), kRoute, world, options));
  EXPECT_EQ(result.status, SamplerStatus::kInvalidStart);
  EXPECT_EQ(result.ompl_status, "");
  EXPECT_EQ(result.iterations, 0);
  // Still a whole-horizon trajectory: braking from the start, to a stop.
  ExpectWholeHorizon(result, options);
  EXPECT_DOUBLE_EQ(result.trajectory.states.back().speed_mps, 0.0);
}

TEST(SamplerTest, TinyBudgetGivesAPaddedApproximateSolution) {
  const CollisionWorld world(Road());
  const SamplerOptions options = BudgetOptions(/*iterations=*/2);
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_EQ(result.status, SamplerStatus::kApproximateSolution) << SamplerStatusName(result.status);
  EXPECT_LE(result.iterations, 2);
  EXPECT_LE(result.tree_states, 3);
  ExpectWholeHorizon(result, options);
  EXPECT_THAT(CollisionTimes(result.trajectory, world, options), ::testing::IsEmpty());
  // Padding brakes: the ego ends stopped (8 m/s at 4 m/s² takes 2 s; at most 1 s was sampled).
  EXPECT_DOUBLE_EQ(result.trajectory.states.back().speed_mps, 0.0);
}

/// A wall 2 m ahead of the ego's front: at 8 m/s no control avoids it.
std::vector<WorldObject> UnavoidableWall() {
  return Join(Road(),
              {Box({5.25, 0.0}, 0.0, 1.0, 10.0, -kInf, kInf, 1.0, ObjectKind::kStaticObstacle)});
}

TEST(SamplerTest, UnavoidableCollisionIsNoSolutionWhenTheBudgetEnds) {
  const CollisionWorld world(UnavoidableWall());
  const SamplerOptions options = BudgetOptions(/*iterations=*/300);
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_EQ(result.status, SamplerStatus::kNoSolution) << SamplerStatusName(result.status);
  EXPECT_EQ(result.iterations, 300);
  EXPECT_EQ(result.solutions, 0);
  ExpectWholeHorizon(result, options);
  EXPECT_THAT(CollisionTimes(result.trajectory, world, options),
              ::testing::Not(::testing::IsEmpty()));
  EXPECT_FALSE(result.stoppable);
}

TEST(SamplerTest, UnavoidableCollisionIsATimeoutWhenTheDeadlineEnds) {
  const CollisionWorld world(UnavoidableWall());
  SamplerOptions options;
  options.reference_speed_mps = kSpeed;
  options.deadline_ms = 5.0;
  options.max_iterations = std::int64_t{1} << 40;
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_EQ(result.status, SamplerStatus::kTimeout) << SamplerStatusName(result.status);
  ExpectWholeHorizon(result, options);
}

TEST(SamplerTest, ADeadlineOverBeforeTheFirstSolveBrakesFromTheStart) {
  // 1 ns: OMPL's set-up alone takes longer, so RRT never runs and its tree stays empty (this
  // crashed once, under load, with a 5 ms deadline).
  const CollisionWorld world(Road());
  SamplerOptions options;
  options.reference_speed_mps = kSpeed;
  options.deadline_ms = 1e-6;
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_EQ(result.iterations, 0);
  EXPECT_EQ(result.solutions, 0);
  EXPECT_EQ(result.status, SamplerStatus::kApproximateSolution) << SamplerStatusName(result.status);
  ExpectWholeHorizon(result, options);
  EXPECT_LT(result.trajectory.controls.front().acceleration_mps2, 0.0);  // braking
  const CollisionWorld wall(UnavoidableWall());
  const SamplerResult blocked = SampleTrajectory(Start(), kRoute, wall, options);
  EXPECT_EQ(blocked.status, SamplerStatus::kTimeout) << SamplerStatusName(blocked.status);
}

TEST(SamplerTest, SameSeedAndBudgetGiveTheSameResult) {
  const CollisionWorld world(Join(Road(), CrossingAgent(0.1)));
  SamplerOptions options = BudgetOptions(/*iterations=*/1500);
  options.seed = 7;
  const SamplerResult a = SampleTrajectory(Start(), kRoute, world, options);
  const SamplerResult b = SampleTrajectory(Start(), kRoute, world, options);
  ASSERT_EQ(a.trajectory.states.size(), b.trajectory.states.size());
  for (std::size_t k = 0; k < a.trajectory.states.size(); ++k) {
    EXPECT_EQ(a.trajectory.states[k].x_m, b.trajectory.states[k].x_m) << k;
    EXPECT_EQ(a.trajectory.states[k].y_m, b.trajectory.states[k].y_m) << k;
    EXPECT_EQ(a.trajectory.states[k].heading_rad, b.trajectory.states[k].heading_rad) << k;
    EXPECT_EQ(a.trajectory.states[k].speed_mps, b.trajectory.states[k].speed_mps) << k;
  }
  for (std::size_t k = 0; k < a.trajectory.controls.size(); ++k) {
    EXPECT_EQ(a.trajectory.controls[k].acceleration_mps2,
              b.trajectory.controls[k].acceleration_mps2)
        << k;
    EXPECT_EQ(a.trajectory.controls[k].steering_rate_radps,
              b.trajectory.controls[k].steering_rate_radps)
        << k;
  }
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.tree_states, b.tree_states);
  EXPECT_EQ(a.solutions, b.solutions);
  EXPECT_EQ(a.validity_checks, b.validity_checks);
  EXPECT_EQ(a.risk, b.risk);
  // The seed is used: another one grows another tree.
  options.seed = 8;
  const SamplerResult c = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_NE(a.validity_checks, c.validity_checks);
}

TEST(SamplerTest, MaxSolutionsStopsEarly) {
  const CollisionWorld world(Road());
  SamplerOptions options = BudgetOptions(/*iterations=*/100000);
  options.max_solutions = 3;
  const SamplerResult result = SampleTrajectory(Start(), kRoute, world, options);
  EXPECT_EQ(result.status, SamplerStatus::kExactSolution);
  EXPECT_EQ(result.solutions, 3);
  EXPECT_LT(result.iterations, options.max_iterations);
}

std::string ErrorOf(const EgoState& start, const std::vector<Vec2>& route,
                    const SamplerOptions& options) {
  const CollisionWorld world;
  try {
    SampleTrajectory(start, route, world, options);
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  return "";
}

TEST(SamplerTest, MalformedInputThrowsNamingTheField) {
  const SamplerOptions options = BudgetOptions(10);
  EgoState nan_start = Start();
  nan_start.x_m = std::nan("");
  EXPECT_THAT(ErrorOf(nan_start, kRoute, options), HasSubstr("start.x_m"));
  EgoState inf_speed = Start();
  inf_speed.speed_mps = kInf;
  EXPECT_THAT(ErrorOf(inf_speed, kRoute, options), HasSubstr("start.speed_mps"));
  EXPECT_THAT(ErrorOf(Start(), {}, options), HasSubstr("reference_path"));
  EXPECT_THAT(ErrorOf(Start(), {{1.0, 2.0}, {1.0, 2.0}}, options), HasSubstr("reference_path"));
  EXPECT_THAT(ErrorOf(Start(), {{0.0, 0.0}, {std::nan(""), 1.0}}, options),
              HasSubstr("reference_path[1]"));
  SamplerOptions bad = options;
  bad.step_s = -0.1;
  EXPECT_THAT(ErrorOf(Start(), kRoute, bad), HasSubstr("SamplerOptions.step_s"));
  bad = options;
  bad.horizon_s = 4.05;
  EXPECT_THAT(ErrorOf(Start(), kRoute, bad), HasSubstr("SamplerOptions.horizon_s"));
  bad = options;
  bad.max_control_steps = 0;
  EXPECT_THAT(ErrorOf(Start(), kRoute, bad), HasSubstr("SamplerOptions.max_control_steps"));
  bad = options;
  bad.forbid_weight_threshold = std::nan("");
  EXPECT_THAT(ErrorOf(Start(), kRoute, bad), HasSubstr("forbid_weight_threshold"));
  bad = options;
  bad.reference_speed_mps = 40.0;
  EXPECT_THAT(ErrorOf(Start(), kRoute, bad), HasSubstr("reference_speed_mps"));
  bad = options;
  bad.limits.wheelbase_m = 0.0;
  EXPECT_THAT(ErrorOf(Start(), kRoute, bad), HasSubstr("wheelbase_m"));
  bad = options;
  bad.deadline_ms = 0.0;
  EXPECT_THAT(ErrorOf(Start(), kRoute, bad), HasSubstr("deadline_ms"));
}

TEST(SamplerTest, StatusNames) {
  EXPECT_STREQ(SamplerStatusName(SamplerStatus::kExactSolution), "exact_solution");
  EXPECT_STREQ(SamplerStatusName(SamplerStatus::kApproximateSolution), "approximate_solution");
  EXPECT_STREQ(SamplerStatusName(SamplerStatus::kTimeout), "timeout");
  EXPECT_STREQ(SamplerStatusName(SamplerStatus::kNoSolution), "no_solution");
  EXPECT_STREQ(SamplerStatusName(SamplerStatus::kInvalidStart), "invalid_start");
}

}  // namespace
}  // namespace occplan::planners
