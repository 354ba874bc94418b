// Tests of the trajectory refinement (Ipopt and NLopt backends on the same NLP).
#include "occplan/planners/refinement.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "../src/planners/refinement_problem.h"

namespace occplan::planners {
namespace {

constexpr int kSteps = 40;
constexpr double kStep = 0.1;

/// A straight road along +x from the origin; the warm start holds the start speed.
RefinementProblem StraightProblem(double start_speed, double reference_speed) {
  RefinementProblem problem;
  problem.start.speed_mps = start_speed;
  problem.reference_speed_mps = reference_speed;
  problem.reference_path = {{-10.0, 0.0}, {50.0, 0.0}, {200.0, 0.0}};
  problem.warm_start =
      RolloutTrajectory(problem.start, std::vector<EgoControl>(kSteps), kStep, problem.limits);
  return problem;
}

/// A road curving left (radius 40 m from the origin), a warm start of `steps` steps that steers
/// gently along it.
RefinementProblem CurvedProblem(int steps = kSteps) {
  RefinementProblem problem;
  problem.start.speed_mps = 7.0;
  problem.reference_speed_mps = 8.0;
  const double radius = 40.0;
  for (int i = 0; i <= 60; ++i) {
    const double angle = 0.02 * i;
    problem.reference_path.push_back({radius * std::sin(angle), radius * (1.0 - std::cos(angle))});
  }
  std::vector<EgoControl> controls(steps);
  for (int k = 0; k < steps; ++k) {
    controls[k].acceleration_mps2 = 0.3;
    controls[k].steering_rate_radps = k < 4 ? 0.17 : 0.0;  // δ → ≈ 0.07 rad ≈ atan(L / R).
  }
  problem.warm_start = RolloutTrajectory(problem.start, controls, kStep, problem.limits);
  return problem;
}

/// Adds hard and soft obstacles beside the warm start of `problem` (at a quarter, half and three
/// quarters of its steps, and soft ones 3 steps later).
void AddObstaclesBeside(RefinementProblem* problem) {
  const auto& states = problem->warm_start.states;
  const int steps = static_cast<int>(problem->warm_start.controls.size());
  for (int k : {steps / 4, steps / 2, 3 * steps / 4}) {
    const EgoState& s = states[k];
    const Vec2 left{-std::sin(s.heading_rad), std::cos(s.heading_rad)};
    problem->obstacles.push_back(
        {k, s.position() + left * 4.5, 0.5, 1.0, true, "parked car " + std::to_string(k)});
    problem->obstacles.push_back({k, s.position() + left * (-3.2), 0.4, 0.3, false,
                                  "hidden pedestrian " + std::to_string(k)});
    problem->obstacles.push_back(
        {k + 3, s.position() + left * 2.6, 0.4, 0.6, false, "hypothesis " + std::to_string(k)});
  }
}

/// Adds two more hard obstacles at the middle step of `problem`'s warm start, so that the step's
/// soft-minimum clearance rows stand for three obstacles.
void CrowdTheMiddleStep(RefinementProblem* problem) {
  const int k = static_cast<int>(problem->warm_start.controls.size()) / 2;
  const EgoState& s = problem->warm_start.states[k];
  const Vec2 left{-std::sin(s.heading_rad), std::cos(s.heading_rad)};
  const Vec2 ahead{std::cos(s.heading_rad), std::sin(s.heading_rad)};
  problem->obstacles.push_back({k, s.position() + left * 4.0 + ahead * 2.0, 0.6, 1.0, true, "a"});
  problem->obstacles.push_back({k, s.position() - left * 4.2 - ahead * 1.0, 0.5, 1.0, true, "b"});
}

/// A kerb `offset` [m] to the left of the warm start (negative: to the right) at every step
/// after the start: a line through that point along the heading, its normal toward the warm
/// start.
void AddKerb(RefinementProblem* problem, double offset) {
  const auto& states = problem->warm_start.states;
  for (std::size_t k = 1; k < states.size(); ++k) {
    const EgoState& s = states[k];
    const Vec2 left{-std::sin(s.heading_rad), std::cos(s.heading_rad)};
    problem->edges.push_back({static_cast<int>(k), s.position() + left * offset,
                              left * (offset > 0.0 ? -1.0 : 1.0), 0.1, "kerb"});
  }
}

/// Smallest (signed distance − required) over every edge row of a trajectory [m]: each corner
/// of the ego box against each edge's face, less the clearance margin.
double WorstEdgeClearance(const RefinementProblem& problem, const RefinementOptions& options,
                          const EgoTrajectory& trajectory) {
  double worst = INFINITY;
  for (const RefinementEdge& e : problem.edges) {
    const EgoState& s = trajectory.states.at(e.step);
    const Vec2 ahead{std::cos(s.heading_rad), std::sin(s.heading_rad)};
    const Vec2 left{-ahead.y, ahead.x};
    for (double along : {-0.5, 0.5})
      for (double across : {-0.5, 0.5}) {
        const Vec2 corner = s.position() + ahead * (along * problem.ego_length_m) +
                            left * (across * problem.ego_width_m);
        worst = std::min(worst, (corner - e.point).Dot(e.normal) - e.half_thickness_m -
                                    options.clearance_margin_m);
      }
  }
  return worst;
}

/// Smallest (distance − required) over every hard obstacle and ego disc of a trajectory [m].
double WorstClearance(const RefinementProblem& problem, const RefinementOptions& options,
                      const EgoTrajectory& trajectory) {
  std::vector<double> offsets;
  double radius = 0.0;
  EgoDiscCover(problem.ego_length_m, problem.ego_width_m, options.ego_discs, &offsets, &radius);
  double worst = INFINITY;
  for (const RefinementObstacle& o : problem.obstacles) {
    if (!o.hard) continue;
    const EgoState& s = trajectory.states.at(o.step);
    for (double offset : offsets) {
      const Vec2 centre{s.x_m + offset * std::cos(s.heading_rad),
                        s.y_m + offset * std::sin(s.heading_rad)};
      worst = std::min(
          worst, Distance(centre, o.center) - (radius + o.radius_m + options.clearance_margin_m));
    }
  }
  return worst;
}

std::string Joined(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

TEST(EgoDiscCoverTest, CoversTheBoxWithKnownGeometry) {
  std::vector<double> offsets;
  double radius = 0.0;
  EgoDiscCover(4.0, 2.0, 2, &offsets, &radius);
  ASSERT_EQ(offsets.size(), 2u);
  EXPECT_DOUBLE_EQ(offsets[0], -1.0);
  EXPECT_DOUBLE_EQ(offsets[1], 1.0);
  EXPECT_DOUBLE_EQ(radius, std::sqrt(2.0));
  // Every point of the box lies in some disc.
  for (double u = -2.0; u <= 2.0; u += 0.05)
    for (double v = -1.0; v <= 1.0; v += 0.05) {
      double nearest = INFINITY;
      for (double offset : offsets) nearest = std::min(nearest, std::hypot(u - offset, v));
      EXPECT_LE(nearest, radius + 1e-12) << u << ", " << v;
    }
}

/// Gives the solvers the time and iterations to converge: these tests are about correctness
/// (bench/refinement_bench.cc measures speed under the default limits).
RefinementOptions Patient() {
  RefinementOptions options;
  options.max_iterations = 300;
  options.max_evaluations = 3000;
  options.max_wall_time_s = 60.0;
  return options;
}

TEST(RefinementTest, IpoptDerivativeCheckerFindsNoErrors) {
  // 12 steps: every kind of term, and Ipopt 3.11's second-order checker stays fast (it spends
  // about 18 s of its own at the planner's 40 steps).
  RefinementProblem problem = CurvedProblem(12);
  AddObstaclesBeside(&problem);
  CrowdTheMiddleStep(&problem);
  RefinementOptions options = Patient();
  options.derivative_test = true;
  options.max_iterations = 3;
  const RefinementResult result = MakeRefiner("ipopt")->Refine(problem, options);
  // Ipopt 3.11 announces the checker, marks every suspicious entry with a leading '*' and ends
  // with "No errors detected by derivative checker." or "Derivative checker detected N error(s)."
  ASSERT_NE(result.solver_log.find("Starting derivative checker"), std::string::npos)
      << result.solver_log;
  EXPECT_NE(result.solver_log.find("No errors detected by derivative checker"), std::string::npos)
      << result.solver_log;
  EXPECT_EQ(result.solver_log.find("Derivative checker detected"), std::string::npos)
      << result.solver_log;
  std::istringstream lines(result.solver_log);
  for (std::string line; std::getline(lines, line);) EXPECT_NE(line.rfind("*", 0), 0u) << line;
}

/// The NLP's derivatives against central differences at a random point (independent of Ipopt).
class DerivativeTest : public ::testing::TestWithParam<double> {};

TEST_P(DerivativeTest, DerivativesMatchCentralDifferences) {
  RefinementProblem problem = CurvedProblem();
  AddObstaclesBeside(&problem);
  CrowdTheMiddleStep(&problem);
  AddKerb(&problem, -2.4);
  RefinementOptions options;
  options.clearance_softmin_sharpness_per_m = GetParam();
  const internal::RefinementNlp nlp(problem, options);
  const int n = nlp.num_variables(), m = nlp.num_constraints();
  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<double> x = nlp.initial_point();
  for (double& v : x) v += noise(random);
  std::vector<double> multipliers(m);
  for (double& v : multipliers) v = noise(random) * 20.0;

  // Dense Jacobian and (symmetric) Hessian from the sparse ones.
  std::vector<double> values(nlp.jacobian_structure().size());
  nlp.JacobianValues(x.data(), values.data());
  std::vector<double> jacobian(static_cast<std::size_t>(m) * n, 0.0);
  for (std::size_t e = 0; e < values.size(); ++e)
    jacobian[nlp.jacobian_structure()[e].row * n + nlp.jacobian_structure()[e].col] += values[e];
  const double cost_factor = 0.7;
  std::vector<double> hessian_values(nlp.hessian_structure().size());
  nlp.HessianValues(x.data(), cost_factor, multipliers.data(), hessian_values.data());
  std::vector<double> hessian(static_cast<std::size_t>(n) * n, 0.0);
  for (std::size_t e = 0; e < hessian_values.size(); ++e) {
    const auto [row, col] = nlp.hessian_structure()[e];
    ASSERT_GE(row, col);
    hessian[row * n + col] += hessian_values[e];
    if (row != col) hessian[col * n + row] += hessian_values[e];
  }
  std::vector<double> gradient(n);
  nlp.CostGradient(x.data(), gradient.data());

  // ∇L = cost_factor ∇f + Jᵀ λ, from the analytic first derivatives.
  auto lagrangian_gradient = [&](const std::vector<double>& at) {
    std::vector<double> g(n), jac(nlp.jacobian_structure().size());
    nlp.CostGradient(at.data(), g.data());
    for (double& v : g) v *= cost_factor;
    nlp.JacobianValues(at.data(), jac.data());
    for (std::size_t e = 0; e < jac.size(); ++e)
      g[nlp.jacobian_structure()[e].col] += multipliers[nlp.jacobian_structure()[e].row] * jac[e];
    return g;
  };

  const double h = 1e-6;
  auto close = [](double analytic, double numeric) {
    return std::fabs(analytic - numeric) <= 1e-5 * (1.0 + std::fabs(numeric));
  };
  std::vector<double> g_plus(m), g_minus(m);
  for (int j = 0; j < n; ++j) {
    std::vector<double> plus = x, minus = x;
    plus[j] += h;
    minus[j] -= h;
    const double cost_slope = (nlp.Cost(plus.data()) - nlp.Cost(minus.data())) / (2.0 * h);
    EXPECT_TRUE(close(gradient[j], cost_slope))
        << "d cost / d x" << j << ": " << gradient[j] << " vs " << cost_slope;
    nlp.Constraints(plus.data(), g_plus.data());
    nlp.Constraints(minus.data(), g_minus.data());
    for (int i = 0; i < m; ++i) {
      const double slope = (g_plus[i] - g_minus[i]) / (2.0 * h);
      EXPECT_TRUE(close(jacobian[i * n + j], slope))
          << nlp.ConstraintLabel(i) << " / x" << j << ": " << jacobian[i * n + j] << " vs "
          << slope;
    }
    const std::vector<double> l_plus = lagrangian_gradient(plus);
    const std::vector<double> l_minus = lagrangian_gradient(minus);
    for (int i = 0; i < n; ++i) {
      const double slope = (l_plus[i] - l_minus[i]) / (2.0 * h);
      EXPECT_TRUE(std::fabs(hessian[i * n + j] - slope) <= 1e-4 * (1.0 + std::fabs(slope)))
          << "Hessian (" << i << ", " << j << "): " << hessian[i * n + j] << " vs " << slope;
    }
  }
}

// One row per obstacle (0) and soft-minimum rows (10 per metre, the default).
INSTANTIATE_TEST_SUITE_P(ClearanceRows, DerivativeTest, ::testing::Values(0.0, 10.0));

/// " step K disc D" of a clearance label.
std::string StepAndDisc(const std::string& label) {
  return label.substr(label.rfind(" step "));
}

TEST(RefinementTest, SoftMinimumClearanceIsNeverAboveTheLeastGap) {
  RefinementProblem problem = CurvedProblem();
  AddObstaclesBeside(&problem);
  CrowdTheMiddleStep(&problem);
  RefinementOptions per_obstacle, soft;
  per_obstacle.clearance_softmin_sharpness_per_m = 0.0;
  soft.clearance_softmin_sharpness_per_m = 10.0;
  const internal::RefinementNlp rows(problem, per_obstacle), softmin(problem, soft);
  // 3 steps × 3 ego discs soft rows against 5 obstacles × 3 discs per-obstacle rows, beside the
  // same dynamics and lateral rows.
  EXPECT_EQ(rows.num_constraints() - softmin.num_constraints(), 5 * 3 - 3 * 3);
  std::mt19937 random(11);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> x = rows.initial_point();
    for (double& v : x) v += noise(random);
    std::vector<double> g_rows(rows.num_constraints()), g_soft(softmin.num_constraints());
    rows.Constraints(x.data(), g_rows.data());
    softmin.Constraints(x.data(), g_soft.data());
    // Least gap and obstacle count per "step K disc D" from the per-obstacle rows.
    std::map<std::string, std::pair<double, int>> least;
    for (int i = 0; i < rows.num_constraints(); ++i) {
      const std::string& label = rows.ConstraintLabel(i);
      if (label.rfind("clearance ", 0) != 0) continue;
      auto [it, inserted] = least.emplace(StepAndDisc(label), std::make_pair(INFINITY, 0));
      it->second.first = std::min(it->second.first, g_rows[i] - rows.constraint_lower()[i]);
      ++it->second.second;
    }
    int soft_rows = 0;
    for (int i = 0; i < softmin.num_constraints(); ++i) {
      const std::string& label = softmin.ConstraintLabel(i);
      if (label.rfind("clearance ", 0) != 0) continue;
      ++soft_rows;
      const auto& [gap, count] = least.at(StepAndDisc(label));
      EXPECT_LE(g_soft[i], gap + 1e-12) << label;
      EXPECT_GE(g_soft[i], gap - std::log(count) / 10.0 - 1e-12) << label;
      if (count == 1) {
        EXPECT_NEAR(g_soft[i], gap, 1e-12) << label;
      }
    }
    EXPECT_EQ(soft_rows, 9);
  }
  // The crowded step's rows name its three obstacles.
  std::string labels;
  for (int i = 0; i < softmin.num_constraints(); ++i) labels += softmin.ConstraintLabel(i) + "\n";
  EXPECT_NE(labels.find("clearance 'parked car 20', 'a', 'b' step 20 disc 0\n"), std::string::npos)
      << labels;
}

/// The midpoint rule against the RK4 rollout: the dynamics rows' residuals at a rollout are the
/// discretisation error of one step.
TEST(RefinementTest, MidpointDiscretisationStaysCloseToTheRollout) {
  RefinementProblem problem = StraightProblem(12.0, 12.0);
  const VehicleLimits& limits = problem.limits;
  // Random controls that keep the lateral acceleration inside its bound (as the NLP does): the
  // steering turns back whenever the next step would leave |δ| <= atan(a_lat L / v²).
  std::mt19937 random(3);
  std::uniform_real_distribution<double> acceleration(-3.0, 2.5), rate(-0.6, 0.6);
  std::vector<EgoControl> controls(kSteps);
  double speed = problem.start.speed_mps, steering = 0.0;
  for (EgoControl& u : controls) {
    u = {acceleration(random), rate(random)};
    speed = std::clamp(speed + kStep * u.acceleration_mps2, 0.0, limits.max_speed_mps);
    const double allowed = std::atan(limits.max_lateral_acceleration_mps2 * limits.wheelbase_m /
                                     std::max(speed * speed, 1e-9));
    if (std::fabs(steering + kStep * u.steering_rate_radps) > allowed)
      u.steering_rate_radps =
          std::clamp((std::copysign(allowed, steering) - steering) / kStep,
                     -limits.max_steering_rate_radps, limits.max_steering_rate_radps);
    steering += kStep * u.steering_rate_radps;
  }
  problem.warm_start = RolloutTrajectory(problem.start, controls, kStep, limits);
  const RefinementOptions options;
  const internal::RefinementNlp nlp(problem, options);
  const std::vector<double> x = nlp.PointOf(problem.warm_start);
  std::vector<double> g(nlp.num_constraints());
  nlp.Constraints(x.data(), g.data());
  double worst_position = 0.0, worst_heading = 0.0, worst_linear = 0.0;
  for (int row = 0; row < nlp.num_constraints(); ++row) {
    const std::string& label = nlp.ConstraintLabel(row);
    if (label.rfind("dynamics x", 0) == 0 || label.rfind("dynamics y", 0) == 0)
      worst_position = std::max(worst_position, std::fabs(g[row]));
    else if (label.rfind("dynamics heading", 0) == 0)
      worst_heading = std::max(worst_heading, std::fabs(g[row]));
    else if (label.rfind("dynamics", 0) == 0)
      worst_linear = std::max(worst_linear, std::fabs(g[row]));
  }
  // Speed and steering are linear in the controls: exact up to rounding (and the rollout's
  // clipping at the bounds, which the NLP shares as variable bounds).
  EXPECT_LT(worst_linear, 1e-9);
  // One step of the midpoint rule stays well inside the distance the result check tolerates
  // (the drift over 40 steps must fit in it), and inside CheckTrajectory's per-step heading
  // tolerance.
  EXPECT_LT(worst_position, 0.2 * options.rollout_tolerance);
  EXPECT_LT(worst_heading, 1e-3);
}

class RefinerTest : public ::testing::TestWithParam<std::string> {};

TEST_P(RefinerTest, FreeRoadApproachesTheReferenceSpeed) {
  const RefinementProblem problem = StraightProblem(5.0, 10.0);
  const RefinementOptions options = Patient();
  const RefinementResult result = MakeRefiner(GetParam())->Refine(problem, options);
  ASSERT_EQ(result.status, RefinementStatus::kSolved) << result.message;
  EXPECT_TRUE(result.violated_constraints.empty()) << Joined(result.violated_constraints);
  EXPECT_EQ(Joined(CheckTrajectory(result.trajectory, problem.limits)), "");
  ASSERT_EQ(result.trajectory.states.size(), static_cast<std::size_t>(kSteps + 1));
  const EgoState& last = result.trajectory.states.back();
  EXPECT_NEAR(last.speed_mps, problem.reference_speed_mps, 1.0);
  for (const EgoState& s : result.trajectory.states) {
    EXPECT_LE(s.speed_mps, problem.limits.max_speed_mps);
    EXPECT_NEAR(s.y_m, 0.0, 1e-3);  // Nothing pulls it off the straight road.
  }
  // Cheaper than the warm start, which never reaches the reference speed.
  const RefinementResult skipped = MakeRefiner("none")->Refine(problem, options);
  EXPECT_LT(result.cost, skipped.cost);
}

TEST_P(RefinerTest, KeepsClearOfAHardObstacleOnTheWarmStartPath) {
  RefinementProblem problem = StraightProblem(8.0, 8.0);
  const EgoState& on_path = problem.warm_start.states[20];
  problem.obstacles.push_back({20, on_path.position() + Vec2{0.0, 0.3}, 0.5, 1.0, true, "stalled"});
  // The warm start runs through the obstacle: held to the rows as given, not to its own value.
  RefinementOptions options = Patient();
  options.relax_clearance_to_warm_start = false;
  ASSERT_LT(WorstClearance(problem, options, problem.warm_start), 0.0);
  const RefinementResult result = MakeRefiner(GetParam())->Refine(problem, options);
  EXPECT_EQ(Joined(CheckTrajectory(result.trajectory, problem.limits)), "");
  if (result.status == RefinementStatus::kSolved || result.status == RefinementStatus::kAcceptable)
    EXPECT_GE(WorstClearance(problem, options, result.trajectory), -options.rollout_tolerance)
        << result.message;
  else
    EXPECT_FALSE(result.violated_constraints.empty()) << result.message;
}

TEST_P(RefinerTest, KeepsTheBoxOffAKerbThatTheReferencePathCrowds) {
  // The reference path runs 1.2 m left of the straight warm start, so the lateral cost pulls
  // the ego left; a kerb 1.8 m left of the warm start (face at 1.7 m) leaves room for the box's
  // left side up to 1.7 − 0.2 (margin) = 1.5 m, i.e. its centre up to y = 0.6 m.
  RefinementProblem problem = StraightProblem(8.0, 8.0);
  problem.reference_path = {{-10.0, 1.2}, {50.0, 1.2}, {200.0, 1.2}};
  RefinementOptions options = Patient();
  options.lateral_offset_weight = 5.0;
  const std::unique_ptr<Refiner> refiner = MakeRefiner(GetParam());
  const RefinementResult free = refiner->Refine(problem, options);
  // Without the kerb the refinement goes where the kerb would be: the test below can fail.
  ASSERT_EQ(free.status, RefinementStatus::kSolved) << free.message;
  AddKerb(&problem, 1.8);
  ASSERT_LT(WorstEdgeClearance(problem, options, free.trajectory), -options.rollout_tolerance);

  const RefinementResult kept = refiner->Refine(problem, options);
  ASSERT_TRUE(kept.status == RefinementStatus::kSolved ||
              kept.status == RefinementStatus::kAcceptable)
      << kept.message;
  EXPECT_EQ(Joined(kept.violated_constraints), "");
  EXPECT_EQ(Joined(CheckTrajectory(kept.trajectory, problem.limits)), "");
  EXPECT_GE(WorstEdgeClearance(problem, options, kept.trajectory), -options.rollout_tolerance)
      << kept.message;
  // It still moves toward the reference path as far as the kerb lets it.
  EXPECT_GT(kept.trajectory.states.back().y_m, 0.3);
}

TEST_P(RefinerTest, MalformedProblemsThrowNamingTheField) {
  const std::unique_ptr<Refiner> refiner = MakeRefiner(GetParam());
  RefinementProblem problem = StraightProblem(5.0, 10.0);
  problem.warm_start.controls.pop_back();  // 39 controls, 41 states.
  try {
    refiner->Refine(problem, RefinementOptions{});
    ADD_FAILURE() << "39 controls accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("warm_start.controls"), std::string::npos) << e.what();
  }
  problem = StraightProblem(5.0, 10.0);
  problem.start.x_m = NAN;
  try {
    refiner->Refine(problem, RefinementOptions{});
    ADD_FAILURE() << "a NaN start accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("start.x_m"), std::string::npos) << e.what();
  }
  problem = StraightProblem(5.0, 10.0);
  problem.obstacles.push_back({41, {1.0, 1.0}, 0.5, 1.0, true, "late"});
  EXPECT_THROW(refiner->Refine(problem, RefinementOptions{}), std::invalid_argument);
  problem = StraightProblem(5.0, 10.0);
  problem.edges.push_back({5, {1.0, 2.0}, {0.0, -2.0}, 0.1, "kerb"});
  try {
    refiner->Refine(problem, RefinementOptions{});
    ADD_FAILURE() << "a normal of length 2 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("edges[0] ('kerb').normal length"), std::string::npos)
        << e.what();
  }
  problem.edges = {{0, {1.0, 2.0}, {0.0, -1.0}, 0.1, "kerb"}};
  try {
    refiner->Refine(problem, RefinementOptions{});
    ADD_FAILURE() << "an edge at the start step accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("edges[0] ('kerb').step"), std::string::npos)
        << e.what();
  }
}

TEST_P(RefinerTest, AnObstacleOnTheStartIsReportedWithLabels) {
  RefinementProblem problem = StraightProblem(5.0, 5.0);
  for (int k : {0, 1, 2}) problem.obstacles.push_back({k, {0.5, 0.0}, 2.0, 1.0, true, "blocker"});
  const RefinementResult result = MakeRefiner(GetParam())->Refine(problem, RefinementOptions{});
  EXPECT_EQ(result.status, RefinementStatus::kInfeasible);
  ASSERT_FALSE(result.violated_constraints.empty());
  EXPECT_EQ(result.violated_constraints.front().rfind("clearance 'blocker' step 0 disc ", 0), 0u)
      << Joined(result.violated_constraints);
  EXPECT_EQ(result.trajectory.states.back().x_m, problem.warm_start.states.back().x_m);
}

TEST_P(RefinerTest, AnUnreachableClearanceFailsWithLabelledConstraints) {
  RefinementProblem problem = StraightProblem(5.0, 5.0);
  // From step 1 on: the ego cannot leave a 3.4 m clearance disc in 0.1 s.
  for (int k : {1, 2, 3}) problem.obstacles.push_back({k, {0.5, 0.0}, 2.0, 1.0, true, "blocker"});
  RefinementOptions options;
  options.relax_clearance_to_warm_start = false;  // Else the warm start's own value is the bound.
  const RefinementResult result = MakeRefiner(GetParam())->Refine(problem, options);
  EXPECT_NE(result.status, RefinementStatus::kSolved) << result.message;
  EXPECT_NE(result.status, RefinementStatus::kAcceptable) << result.message;
  ASSERT_FALSE(result.violated_constraints.empty()) << result.message;
  bool names_the_blocker = false;
  for (const std::string& line : result.violated_constraints)
    names_the_blocker = names_the_blocker || line.rfind("clearance 'blocker' step ", 0) == 0;
  EXPECT_TRUE(names_the_blocker) << Joined(result.violated_constraints);
  // The warm start, re-rolled, comes back.
  EXPECT_EQ(result.trajectory.states.back().x_m, problem.warm_start.states.back().x_m);
  EXPECT_EQ(Joined(CheckTrajectory(result.trajectory, problem.limits)), "");
}

// A warm start that passes a hard obstacle closer than the disc model asks (its boxes clear,
// the covering discs do not): relaxed, the NLP starts feasible, solves, and comes no closer
// than the warm start; held to the rows as given, it starts infeasible.
TEST_P(RefinerTest, ClearanceRowsTheWarmStartBreaksAreRelaxedToItsOwnValue) {
  RefinementProblem problem = StraightProblem(6.0, 6.0);
  for (int k = 10; k <= 30; ++k) {
    const EgoState& s = problem.warm_start.states[k];
    // Required 1.17 (ego disc) + 0.5 + 0.2 (margin) = 1.87 m; the warm start keeps 1.6 m.
    problem.obstacles.push_back({k, s.position() + Vec2{0.0, 1.6}, 0.5, 1.0, true, "kerbside"});
  }
  RefinementOptions relaxed = Patient();
  RefinementOptions strict = Patient();
  strict.relax_clearance_to_warm_start = false;
  const double warm = WorstClearance(problem, relaxed, problem.warm_start);
  ASSERT_LT(warm, -0.2);
  {
    const internal::RefinementNlp nlp(problem, strict);
    EXPECT_FALSE(nlp.Violations(nlp.initial_point().data(), 1e-9).empty());
  }
  const internal::RefinementNlp nlp(problem, relaxed);
  EXPECT_TRUE(nlp.Violations(nlp.initial_point().data(), 1e-9).empty());
  const RefinementResult result = MakeRefiner(GetParam())->Refine(problem, relaxed);
  ASSERT_TRUE(result.status == RefinementStatus::kSolved ||
              result.status == RefinementStatus::kAcceptable)
      << result.message;
  EXPECT_GE(WorstClearance(problem, relaxed, result.trajectory), warm - relaxed.rollout_tolerance)
      << result.message;
  EXPECT_EQ(Joined(CheckTrajectory(result.trajectory, problem.limits)), "");
}

INSTANTIATE_TEST_SUITE_P(Backends, RefinerTest, ::testing::Values("ipopt", "nlopt"));

TEST(RefinementTest, IpoptAndNloptAgreeOnASimpleProblem) {
  const RefinementProblem problem = CurvedProblem();
  RefinementOptions options = Patient();
  options.tolerance = 1e-8;
  const RefinementResult ipopt = MakeRefiner("ipopt")->Refine(problem, options);
  const RefinementResult nlopt = MakeRefiner("nlopt")->Refine(problem, options);
  ASSERT_EQ(ipopt.status, RefinementStatus::kSolved) << ipopt.message;
  ASSERT_TRUE(nlopt.status == RefinementStatus::kSolved ||
              nlopt.status == RefinementStatus::kAcceptable)
      << nlopt.message;
  EXPECT_NEAR(nlopt.cost, ipopt.cost, 0.01 * ipopt.cost);
  for (std::size_t k = 0; k < ipopt.trajectory.states.size(); ++k)
    EXPECT_LT(
        Distance(ipopt.trajectory.states[k].position(), nlopt.trajectory.states[k].position()), 0.1)
        << "step " << k;
}

// MUMPS is not thread-safe, so the Ipopt refiner's solves take turns; each solve from one of
// several threads must give the single-threaded result. The turn once covered the solve alone,
// not the creation and destruction of the Ipopt application around it (which start and end a
// MUMPS instance), and `occplan compare --threads 2` once ended with MUMPS's "Instance Error 1
// in DMUMPS_F77" and exit status 0. This test did not reproduce that abort against the old
// code (3 runs: the race is rare); should a library end the process during it, the exit is
// turned into status 1 so that the test fails instead of passing silently.
TEST(RefinementTest, IpoptSolvesFromSeveralThreadsGiveTheSingleThreadResult) {
  static std::atomic<bool> finished{false};
  std::atexit([] {
    if (!finished.load()) ::_exit(1);
  });
  RefinementProblem problem = CurvedProblem();
  AddObstaclesBeside(&problem);
  const RefinementOptions options = Patient();
  const std::unique_ptr<Refiner> refiner = MakeRefiner("ipopt");
  const RefinementResult reference = refiner->Refine(problem, options);
  ASSERT_EQ(reference.status, RefinementStatus::kSolved) << reference.message;
  std::atomic<int> solves{0}, differing{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 6; ++i) {
        const RefinementResult r = MakeRefiner("ipopt")->Refine(problem, options);
        ++solves;
        if (r.status != reference.status || r.cost != reference.cost ||
            r.trajectory.states.size() != reference.trajectory.states.size())
          ++differing;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(solves.load(), 24);
  EXPECT_EQ(differing.load(), 0);
  finished.store(true);
}

TEST(RefinementTest, NoneReturnsTheWarmStart) {
  RefinementProblem problem = CurvedProblem();
  AddObstaclesBeside(&problem);
  const RefinementResult result = MakeRefiner("none")->Refine(problem, RefinementOptions{});
  EXPECT_EQ(result.status, RefinementStatus::kSkipped);
  EXPECT_STREQ(RefinementStatusName(result.status), "skipped");
  ASSERT_EQ(result.trajectory.states.size(), problem.warm_start.states.size());
  for (std::size_t k = 0; k < result.trajectory.states.size(); ++k) {
    EXPECT_EQ(result.trajectory.states[k].x_m, problem.warm_start.states[k].x_m);
    EXPECT_EQ(result.trajectory.states[k].y_m, problem.warm_start.states[k].y_m);
    EXPECT_EQ(result.trajectory.states[k].speed_mps, problem.warm_start.states[k].speed_mps);
  }
  EXPECT_GT(result.cost, 0.0);
}

TEST(RefinementTest, IpoptOptionsByNameAreChecked) {
  const RefinementProblem problem = StraightProblem(5.0, 10.0);
  RefinementOptions options;
  options.ipopt_options = {{"no_such_option", "1"}};
  try {
    MakeRefiner("ipopt")->Refine(problem, options);
    ADD_FAILURE() << "an unknown Ipopt option accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_option"), std::string::npos) << e.what();
  }
  options.ipopt_options = {{"mu_init", "small"}};
  EXPECT_THROW(MakeRefiner("ipopt")->Refine(problem, options), std::invalid_argument);
  // A valid one takes effect: a single iteration cannot converge from this warm start.
  options.ipopt_options = {{"max_iter", "1"}};
  EXPECT_EQ(MakeRefiner("ipopt")->Refine(problem, options).status,
            RefinementStatus::kMaxIterations);
}

TEST(RefinementTest, UnknownRefinerNamesTheKnownOnes) {
  try {
    MakeRefiner("snopt");
    ADD_FAILURE() << "an unknown name accepted";
  } catch (const std::invalid_argument& e) {
    for (const std::string& name : RefinerNames())
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
  for (const std::string& name : RefinerNames()) EXPECT_EQ(MakeRefiner(name)->name(), name);
}

}  // namespace
}  // namespace occplan::planners
