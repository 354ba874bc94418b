// The OMPL space-time sampler (docs/sampler.md). The pieces, in the order OMPL uses them:
//   SpaceTimeStateSpace   (x, y, θ, v, δ, t) plus bookkeeping: accumulated risk and effort, a
//                         validity flag and an insertion serial; a weighted metric.
//   RouteBandSampler      RRT targets in a band around the route, at uniform times.
//   ProgressControlSampler  the directed control sampler: progress-biased or uniform controls,
//                         propagated while valid.
//   BicyclePropagator     one RolloutTrajectory step per propagation step, then the world query
//                         at the new state's time (risk, forbidden flag).
//   FlagValidityChecker   reads the flag the propagator wrote.
//   HorizonGoal           t at the horizon, the least progress if asked for, and a clear stop.
//   SpaceTimeRrt          ompl::control::RRT, seeded, with its tree exposed.
#include "occplan/planners/sampler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include <ompl/base/Goal.h>
#include <ompl/base/PlannerStatus.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/control/DirectedControlSampler.h>
#include <ompl/control/PathControl.h>
#include <ompl/control/SpaceInformation.h>
#include <ompl/control/StatePropagator.h>
#include <ompl/control/planners/rrt/RRT.h>
#include <ompl/control/spaces/RealVectorControlSpace.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

namespace occplan::planners {
namespace {

namespace ob = ompl::base;
namespace oc = ompl::control;
using Clock = std::chrono::steady_clock;

/// Coordinates of a sampler state.
enum Coordinate : unsigned int {
  kX = 0,         ///< Box centre x [m], scene frame.
  kY = 1,         ///< Box centre y [m], scene frame.
  kHeading = 2,   ///< θ [rad], wrapped to (−π, π].
  kSpeed = 3,     ///< v [m/s].
  kSteering = 4,  ///< δ [rad].
  kTime = 5,      ///< t [s], same origin as the start's t_s.
  kRisk = 6,      ///< Accumulated risk from the start [weight·s] (bookkeeping, no distance).
  kEffort = 7,    ///< Accumulated control effort from the start [s] (bookkeeping).
  kFlag = 8,      ///< Validity flag (a StateFlag) written by the propagator (bookkeeping).
  kSerial = 9,    ///< Insertion order in the tree (tie-breaker of the metric; 0 off the tree).
  kArc = 10,      ///< Arc length on the route, followed along the branch [m] (bookkeeping).
  kDimension = 11,
};

/// Why a state is invalid, as the propagator found it.
enum StateFlag : int {
  kFree = 0,           ///< Valid.
  kForbidden = 1,      ///< Overlaps an object of weight >= the threshold.
  kLateral = 2,        ///< |v² tan δ / L| above the lateral-acceleration bound.
  kBeyondHorizon = 3,  ///< Later than the horizon.
};

// Weights of the metric the RRT's nearest-neighbour search uses [m per unit]. Each term is the
// distance an ego would cover while the quantity changes by one unit in typical driving: a
// radian of heading over a couple of metres of a turn, a m/s of speed over half a second.
constexpr double kHeadingWeightMPerRad = 2.0;
constexpr double kSpeedWeightS = 0.5;
constexpr double kSteeringWeightMPerRad = 2.0;
constexpr double kMinTimeWeightMPerS = 2.0;  // The time weight is max(this, reference speed).
// Makes distances to two tree states with equal kinematics differ (by the serial gap), so that
// the nearest neighbour is unique and the result does not depend on the search structure.
constexpr double kSerialWeightM = 1e-9;

double* Values(ob::State* state) {
  return state->as<ob::RealVectorStateSpace::StateType>()->values;
}
const double* Values(const ob::State* state) {
  return state->as<ob::RealVectorStateSpace::StateType>()->values;
}

EgoState ToEgoState(const double* q) {
  EgoState s;
  s.x_m = q[kX];
  s.y_m = q[kY];
  s.heading_rad = q[kHeading];
  s.speed_mps = q[kSpeed];
  s.steering_rad = q[kSteering];
  s.t_s = q[kTime];
  return s;
}

void FromEgoState(const EgoState& s, double* q) {
  q[kX] = s.x_m;
  q[kY] = s.y_m;
  q[kHeading] = s.heading_rad;
  q[kSpeed] = s.speed_mps;
  q[kSteering] = s.steering_rad;
  q[kTime] = s.t_s;
}

/// Everything the OMPL pieces share for one call: inputs, derived constants and counters.
struct Problem {
  const SamplerOptions& options;
  const collision::CollisionWorld& world;
  ArcLengthPath route;
  EgoState start;                   ///< The start, clamped to the limits as RolloutTrajectory does.
  double start_arc_m = 0.0;         ///< Arc length of the start's projection on the route [m].
  double end_time_s = 0.0;          ///< start.t_s + horizon [s].
  int total_steps = 0;              ///< horizon / step.
  double acceleration_scale = 1.0;  ///< max(|a_min|, a_max) [m/s²].
  double time_weight = 1.0;         ///< Metric weight of time [m/s].
  double reach_m = 0.0;  ///< Farthest arc-length gain the ego can make in the horizon [m].
  mutable std::int64_t validity_checks = 0;
  mutable std::int64_t world_queries = 0;

  Problem(const SamplerOptions& o, const collision::CollisionWorld& w) : options(o), world(w) {}

  /// Arc-length gain of a tree state over the start [m], from the arc length its branch
  /// followed (NextRouteArc step by step), so that a state beside a later leg of the route (a
  /// U-turn's way back) is not credited with that leg's arc length.
  double Progress(const double* q) const { return q[kArc] - start_arc_m; }

  /// Effort of one applied control over one step [s].
  double StepEffort(const EgoControl& u) const {
    const double a = u.acceleration_mps2 / acceleration_scale;
    const double w = u.steering_rate_radps / options.limits.max_steering_rate_radps;
    return (a * a + w * w) * options.step_s;
  }

  /// Validity of a state reached by propagation; adds its risk [weight·s] to *risk. Queries the
  /// world only for states inside the horizon and the lateral-acceleration bound.
  StateFlag Evaluate(const EgoState& s, double* risk) const {
    if (s.t_s > end_time_s + 0.25 * options.step_s) return kBeyondHorizon;
    const double lateral =
        s.speed_mps * s.speed_mps * std::tan(s.steering_rad) / options.limits.wheelbase_m;
    if (std::fabs(lateral) > options.limits.max_lateral_acceleration_mps2) return kLateral;
    ++world_queries;
    const collision::CollisionQueryResult hit =
        world.Query(EgoBox(s, options.ego_length_m, options.ego_width_m), s.t_s,
                    options.forbid_weight_threshold);
    if (hit.in_collision) return kForbidden;
    *risk += hit.risk * options.step_s;
    return kFree;
  }

  /// True when the corridor that braking from `s` sweeps overlaps no forbidden object one step
  /// after s.t_s: a box from the ego's rear to its front plus the stopping distance v² / 2a,
  /// along the heading, widened on each side by the arc's lateral offset κ d² / 2 (capped to
  /// d). Past the horizon only objects that outlast it remain (buildings, road edges, long
  /// predictions), so one query stands for the whole stop.
  bool StopsSafely(const EgoState& s) const {
    const VehicleLimits& l = options.limits;
    const double deceleration =
        std::min(options.padding_deceleration_mps2, -l.min_acceleration_mps2);
    const double distance = s.speed_mps * s.speed_mps / (2.0 * deceleration);
    const double curvature = std::fabs(std::tan(s.steering_rad)) / l.wheelbase_m;
    const double widening = std::min(distance, 0.5 * curvature * distance * distance);
    const Vec2 direction{std::cos(s.heading_rad), std::sin(s.heading_rad)};
    const OrientedBox corridor{s.position() + direction * (0.5 * distance), s.heading_rad,
                               options.ego_length_m + distance,
                               options.ego_width_m + 2.0 * widening};
    ++world_queries;
    return !world.InCollision(corridor, s.t_s + options.step_s, options.forbid_weight_threshold);
  }

  /// True when a tree state ends a solution branch: at the horizon (within half a step), with
  /// at least goal_progress_m, and able to stop when require_stoppable.
  bool IsSolution(const double* q) const {
    if (q[kTime] < end_time_s - 0.5 * options.step_s) return false;
    if (options.goal_progress_m > 0.0 && Progress(q) < options.goal_progress_m)
      return false;
    return !options.require_stoppable || StopsSafely(ToEgoState(q));
  }

  /// Progress counts up to the reference speed's distance over the horizon, so that no plan
  /// earns anything by driving faster than the reference speed.
  double Objective(double progress_m, double risk, double effort) const {
    const double capped = std::min(progress_m, options.reference_speed_mps * options.horizon_s);
    return capped - options.risk_weight * risk - options.effort_weight * effort;
  }
};

/// (x, y, θ, v, δ, t) with bookkeeping coordinates; the metric weighs the kinematic ones and
/// ignores the bookkeeping (but for the serial tie-breaker).
class SpaceTimeStateSpace : public ob::RealVectorStateSpace {
 public:
  explicit SpaceTimeStateSpace(double time_weight)
      : ob::RealVectorStateSpace(kDimension), time_weight_(time_weight) {
    setName("OccplanSpaceTime");
  }

  double distance(const ob::State* a, const ob::State* b) const override {
    const double* p = Values(a);
    const double* q = Values(b);
    return std::hypot(p[kX] - q[kX], p[kY] - q[kY]) +
           kHeadingWeightMPerRad * std::fabs(WrapAngle(p[kHeading] - q[kHeading])) +
           kSpeedWeightS * std::fabs(p[kSpeed] - q[kSpeed]) +
           kSteeringWeightMPerRad * std::fabs(p[kSteering] - q[kSteering]) +
           time_weight_ * std::fabs(p[kTime] - q[kTime]) +
           kSerialWeightM * std::fabs(p[kSerial] - q[kSerial]);
  }

  double getMaximumExtent() const override {
    const ob::RealVectorBounds& b = getBounds();
    return std::hypot(b.high[kX] - b.low[kX], b.high[kY] - b.low[kY]) +
           kHeadingWeightMPerRad * M_PI + kSpeedWeightS * (b.high[kSpeed] - b.low[kSpeed]) +
           kSteeringWeightMPerRad * (b.high[kSteering] - b.low[kSteering]) +
           time_weight_ * (b.high[kTime] - b.low[kTime]);
  }

  // No projections: RRT uses none, and the default random linear one costs set-up time.
  void registerProjections() override {}

 private:
  double time_weight_;
};

/// RRT targets: a uniform arc length between just behind the start and the reach, a uniform
/// lateral offset within the band, heading near the route's, uniform speed, steering and time.
class RouteBandSampler : public ob::StateSampler {
 public:
  RouteBandSampler(const ob::StateSpace* space, const Problem* problem, std::uint32_t seed)
      : ob::StateSampler(space), problem_(problem) {
    rng_.setLocalSeed(seed);
  }

  void sampleUniform(ob::State* state) override {
    const Problem& p = *problem_;
    const SamplerOptions& o = p.options;
    double* q = Values(state);
    const double s = p.start_arc_m + rng_.uniformReal(-0.1 * p.reach_m, p.reach_m);
    const double heading = p.route.HeadingAt(s);
    const Vec2 normal{-std::sin(heading), std::cos(heading)};
    const Vec2 point =
        p.route.PointAt(s) + normal * rng_.uniformReal(-o.lateral_sample_m, o.lateral_sample_m);
    q[kX] = point.x;
    q[kY] = point.y;
    q[kHeading] = WrapAngle(heading + rng_.uniformReal(-0.3, 0.3));
    q[kSpeed] = rng_.uniformReal(o.limits.min_speed_mps, o.limits.max_speed_mps);
    q[kSteering] = rng_.uniformReal(-o.limits.max_steering_rad, o.limits.max_steering_rad);
    q[kTime] = rng_.uniformReal(p.start.t_s, p.end_time_s);
    ClearBookkeeping(q);
    q[kArc] = s;
  }

  /// Uniform in a box of half side `distance` (per coordinate, the metric's units) around near.
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    Perturb(state, near,
            [&](double scale) { return rng_.uniformReal(-distance, distance) / scale; });
  }

  void sampleGaussian(ob::State* state, const ob::State* mean, double std_dev) override {
    Perturb(state, mean, [&](double scale) { return rng_.gaussian(0.0, std_dev) / scale; });
  }

 private:
  static void ClearBookkeeping(double* q) {
    q[kRisk] = 0.0;
    q[kEffort] = 0.0;
    q[kFlag] = kFree;
    q[kSerial] = 0.0;
  }

  template <typename Offset>
  void Perturb(ob::State* state, const ob::State* center, Offset offset) {
    const double* c = Values(center);
    double* q = Values(state);
    const VehicleLimits& l = problem_->options.limits;
    q[kX] = c[kX] + offset(1.0);
    q[kY] = c[kY] + offset(1.0);
    q[kHeading] = WrapAngle(c[kHeading] + offset(kHeadingWeightMPerRad));
    q[kSpeed] = std::clamp(c[kSpeed] + offset(kSpeedWeightS), l.min_speed_mps, l.max_speed_mps);
    q[kSteering] = std::clamp(c[kSteering] + offset(kSteeringWeightMPerRad), -l.max_steering_rad,
                              l.max_steering_rad);
    q[kTime] = std::clamp(c[kTime] + offset(problem_->time_weight), problem_->start.t_s,
                          problem_->end_time_s);
    ClearBookkeeping(q);
    q[kArc] = c[kArc];
  }

  const Problem* problem_;
};

/// One RolloutTrajectory step (the reference RK4 integrator, with its control clipping) per
/// propagation step, then the state's evaluation against the world. Handles state == result.
class BicyclePropagator : public oc::StatePropagator {
 public:
  BicyclePropagator(const oc::SpaceInformationPtr& si, const Problem* problem)
      : oc::StatePropagator(si), problem_(problem) {}

  void propagate(const ob::State* state, const oc::Control* control, double duration,
                 ob::State* result) const override {
    const Problem& p = *problem_;
    const double step = p.options.step_s;
    const double* in = Values(state);
    const double* u = control->as<oc::RealVectorControlSpace::ControlType>()->values;
    EgoState s = ToEgoState(in);
    double risk = in[kRisk], effort = in[kEffort], arc = in[kArc];
    int flag = static_cast<int>(in[kFlag]);
    const double serial = in[kSerial];
    const std::vector<EgoControl> wanted{{u[0], u[1]}};
    const int steps = std::max(1, static_cast<int>(std::lround(duration / step)));
    for (int k = 0; k < steps; ++k) {
      const EgoTrajectory one = RolloutTrajectory(s, wanted, step, p.options.limits);
      arc = NextRouteArc(p.route, arc, s.position(), one.states.back().position());
      s = one.states.back();
      effort += p.StepEffort(one.controls.front());
      if (flag == kFree) flag = p.Evaluate(s, &risk);
    }
    double* out = Values(result);
    FromEgoState(s, out);
    out[kRisk] = risk;
    out[kEffort] = effort;
    out[kFlag] = flag;
    out[kSerial] = serial;
    out[kArc] = arc;
  }

  bool canPropagateBackward() const override { return false; }

 private:
  const Problem* problem_;
};

/// Valid when the propagator found the state free (inside the horizon, within the lateral
/// acceleration bound, overlapping no forbidden object). The start is checked the same way.
class FlagValidityChecker : public ob::StateValidityChecker {
 public:
  FlagValidityChecker(const ob::SpaceInformationPtr& si, const Problem* problem)
      : ob::StateValidityChecker(si), problem_(problem) {}

  bool isValid(const ob::State* state) const override {
    ++problem_->validity_checks;
    return static_cast<int>(Values(state)[kFlag]) == kFree;
  }

 private:
  const Problem* problem_;
};

/// The directed control sampler: with probability progress_bias a progress control (speed
/// toward the reference, steering toward the route by pure pursuit, Gaussian noise), otherwise
/// a uniform control; a uniform duration; propagated while valid. Numbers the new state.
class ProgressControlSampler : public oc::DirectedControlSampler {
 public:
  ProgressControlSampler(const oc::SpaceInformation* si, const Problem* problem, std::uint32_t seed)
      : oc::DirectedControlSampler(si), problem_(problem) {
    rng_.setLocalSeed(seed);
  }

  unsigned int sampleTo(oc::Control* control, const ob::State* source, ob::State* dest) override {
    return sampleTo(control, nullptr, source, dest);
  }

  unsigned int sampleTo(oc::Control* control, const oc::Control* /*previous*/,
                        const ob::State* source, ob::State* dest) override {
    const SamplerOptions& o = problem_->options;
    const int steps = rng_.uniformInt(o.min_control_steps, o.max_control_steps);
    double* u = control->as<oc::RealVectorControlSpace::ControlType>()->values;
    if (rng_.uniform01() < o.progress_bias)
      ProgressControl(Values(source), steps * o.step_s, u);
    else
      UniformControl(u);
    const unsigned int reached = si_->propagateWhileValid(source, control, steps, dest);
    if (reached >= si_->getMinControlDuration()) Values(dest)[kSerial] = ++serial_;
    return reached;
  }

 private:
  void UniformControl(double* u) {
    const VehicleLimits& l = problem_->options.limits;
    u[0] = rng_.uniformReal(l.min_acceleration_mps2, l.max_acceleration_mps2);
    u[1] = rng_.uniformReal(-l.max_steering_rate_radps, l.max_steering_rate_radps);
  }

  void ProgressControl(const double* q, double hold_s, double* u) {
    const Problem& p = *problem_;
    const SamplerOptions& o = p.options;
    const VehicleLimits& l = o.limits;
    const double speed = q[kSpeed];
    EgoState state;
    state.x_m = q[kX];
    state.y_m = q[kY];
    state.heading_rad = q[kHeading];
    state.speed_mps = speed;
    const double steering = PurePursuitSteering(state, p.route, q[kArc], l);
    double steering_rate = (steering - q[kSteering]) / std::max(hold_s, 0.3);
    double acceleration = (o.reference_speed_mps - speed) / std::max(hold_s, 1.0);
    acceleration +=
        rng_.gaussian(0.0, o.progress_noise * (l.max_acceleration_mps2 - l.min_acceleration_mps2));
    steering_rate += rng_.gaussian(0.0, o.progress_noise * 2.0 * l.max_steering_rate_radps);
    u[0] = std::clamp(acceleration, l.min_acceleration_mps2, l.max_acceleration_mps2);
    u[1] = std::clamp(steering_rate, -l.max_steering_rate_radps, l.max_steering_rate_radps);
  }

  const Problem* problem_;
  ompl::RNG rng_;
  double serial_ = 0.0;
};

/// Satisfied by the end of a solution branch (Problem::IsSolution). The distance is the
/// remaining time in metric units plus the missing progress.
class HorizonGoal : public ob::Goal {
 public:
  HorizonGoal(const ob::SpaceInformationPtr& si, const Problem* problem)
      : ob::Goal(si), problem_(problem) {}

  bool isSatisfied(const ob::State* state) const override {
    double distance = 0.0;
    return isSatisfied(state, &distance);
  }

  bool isSatisfied(const ob::State* state, double* distance) const override {
    const Problem& p = *problem_;
    const double* q = Values(state);
    const double time_left = std::max(0.0, p.end_time_s - q[kTime]);
    double missing = 0.0;
    if (p.options.goal_progress_m > 0.0)
      missing = std::max(0.0, p.options.goal_progress_m - p.Progress(q));
    if (distance) *distance = p.time_weight * time_left + missing;
    return p.IsSolution(q);
  }

 private:
  const Problem* problem_;
};

/// One state of the tree, with the motion that reached it.
struct TreeNode {
  const double* state = nullptr;  ///< The state's coordinates.
  int parent = -1;                ///< Index of the parent node; -1 for the start.
  EgoControl control;             ///< Control of the motion from the parent (as sampled).
  unsigned int steps = 0;         ///< Duration of that motion [steps].
};

/// OMPL's kinodynamic RRT with a seeded generator and its tree exposed.
class SpaceTimeRrt : public oc::RRT {
 public:
  SpaceTimeRrt(const oc::SpaceInformationPtr& si, std::uint32_t seed) : oc::RRT(si) {
    rng_.setLocalSeed(seed);
  }

  /// The tree in insertion order (the start first; a parent before its children).
  std::vector<TreeNode> Tree() const {
    std::vector<Motion*> motions;
    if (nn_) nn_->list(motions);
    std::sort(motions.begin(), motions.end(), [](const Motion* a, const Motion* b) {
      return Values(a->state)[kSerial] < Values(b->state)[kSerial];
    });
    std::unordered_map<const Motion*, int> index;
    index.reserve(motions.size());
    for (std::size_t i = 0; i < motions.size(); ++i) index[motions[i]] = static_cast<int>(i);
    std::vector<TreeNode> nodes(motions.size());
    for (std::size_t i = 0; i < motions.size(); ++i) {
      const Motion* m = motions[i];
      TreeNode& node = nodes[i];
      node.state = Values(m->state);
      if (m->parent) {
        node.parent = index.at(m->parent);
        const double* u = m->control->as<oc::RealVectorControlSpace::ControlType>()->values;
        node.control = {u[0], u[1]};
        node.steps = m->steps;
      }
    }
    return nodes;
  }
};

/// The controls from the start to `node`, one per step.
std::vector<EgoControl> BranchControls(const std::vector<TreeNode>& tree, int node) {
  std::vector<EgoControl> controls;
  for (int i = node; i >= 0 && tree[i].parent >= 0; i = tree[i].parent)
    for (unsigned int k = 0; k < tree[i].steps; ++k) controls.push_back(tree[i].control);
  std::reverse(controls.begin(), controls.end());
  return controls;
}

/// `controls` extended to `total` steps with braking controls that also straighten the wheels.
std::vector<EgoControl> PadWithBraking(const EgoState& start, std::vector<EgoControl> controls,
                                       int total, const SamplerOptions& o) {
  if (static_cast<int>(controls.size()) >= total) return controls;
  EgoState s = RolloutTrajectory(start, controls, o.step_s, o.limits).states.back();
  while (static_cast<int>(controls.size()) < total) {
    const EgoControl brake{-o.padding_deceleration_mps2, -s.steering_rad / o.step_s};
    const EgoTrajectory one = RolloutTrajectory(s, {brake}, o.step_s, o.limits);
    controls.push_back(one.controls.front());
    s = one.states.back();
  }
  return controls;
}

[[noreturn]] void BrokenInvariant(const char* what) {
  std::fprintf(stderr, "occplan SampleTrajectory: internal invariant broken: %s\n", what);
  std::abort();
}

void RequireFinite(double value, const char* field) {
  if (!std::isfinite(value))
    throw std::invalid_argument(std::string("SampleTrajectory: ") + field + " = " +
                                std::to_string(value) + " is not finite");
}

}  // namespace

const char* SamplerStatusName(SamplerStatus status) {
  switch (status) {
    case SamplerStatus::kExactSolution:
      return "exact_solution";
    case SamplerStatus::kApproximateSolution:
      return "approximate_solution";
    case SamplerStatus::kTimeout:
      return "timeout";
    case SamplerStatus::kNoSolution:
      return "no_solution";
    case SamplerStatus::kInvalidStart:
      return "invalid_start";
  }
  return "unknown";
}

void ValidateSamplerOptions(const SamplerOptions& o) {
  auto need = [](bool ok, const char* field, double value, const char* rule) {
    if (!ok || std::isnan(value))
      throw std::invalid_argument(std::string("SamplerOptions.") + field + " = " +
                                  std::to_string(value) + ": " + rule);
  };
  const double finite_max = std::numeric_limits<double>::max();
  need(o.step_s > 0.0 && o.step_s <= finite_max, "step_s", o.step_s, "must be > 0 and finite");
  need(o.horizon_s > 0.0 && o.horizon_s <= finite_max, "horizon_s", o.horizon_s,
       "must be > 0 and finite");
  const double steps = o.horizon_s / o.step_s;
  need(steps >= 0.5 && steps < 1e6 &&
           std::fabs(steps - std::round(steps)) <= 1e-6 * std::max(1.0, steps),
       "horizon_s", o.horizon_s, "must be a whole number (>= 1, < 1e6) of step_s");
  need(o.min_control_steps >= 1, "min_control_steps", o.min_control_steps, "must be >= 1");
  need(o.max_control_steps >= o.min_control_steps, "max_control_steps", o.max_control_steps,
       "must be >= min_control_steps");
  need(o.deadline_ms > 0.0 && o.deadline_ms <= finite_max, "deadline_ms", o.deadline_ms,
       "must be > 0 and finite");
  need(o.max_iterations >= 1, "max_iterations", static_cast<double>(o.max_iterations),
       "must be >= 1");
  need(o.max_solutions >= 0, "max_solutions", o.max_solutions, "must be >= 0");
  need(o.stall_solutions >= 0, "stall_solutions", o.stall_solutions, "must be >= 0");
  need(o.stall_improvement_m >= 0.0 && o.stall_improvement_m <= finite_max, "stall_improvement_m",
       o.stall_improvement_m, "must be >= 0 and finite");
  need(o.forbid_weight_threshold > 0.0, "forbid_weight_threshold", o.forbid_weight_threshold,
       "must be > 0");
  need(o.risk_weight >= 0.0 && o.risk_weight <= finite_max, "risk_weight", o.risk_weight,
       "must be >= 0 and finite");
  need(o.effort_weight >= 0.0 && o.effort_weight <= finite_max, "effort_weight", o.effort_weight,
       "must be >= 0 and finite");
  ValidateVehicleLimits(o.limits);
  need(o.reference_speed_mps >= o.limits.min_speed_mps &&
           o.reference_speed_mps <= o.limits.max_speed_mps,
       "reference_speed_mps", o.reference_speed_mps,
       "must be within [limits.min_speed_mps, limits.max_speed_mps]");
  need(o.goal_progress_m >= 0.0 && o.goal_progress_m <= finite_max, "goal_progress_m",
       o.goal_progress_m, "must be >= 0 and finite");
  need(o.progress_bias >= 0.0 && o.progress_bias <= 1.0, "progress_bias", o.progress_bias,
       "must be in [0, 1]");
  need(o.progress_noise >= 0.0 && o.progress_noise <= finite_max, "progress_noise",
       o.progress_noise, "must be >= 0 and finite");
  need(o.lateral_sample_m > 0.0 && o.lateral_sample_m <= finite_max, "lateral_sample_m",
       o.lateral_sample_m, "must be > 0 and finite");
  need(o.ego_length_m > 0.0 && o.ego_length_m <= finite_max, "ego_length_m", o.ego_length_m,
       "must be > 0 and finite");
  need(o.ego_width_m > 0.0 && o.ego_width_m <= finite_max, "ego_width_m", o.ego_width_m,
       "must be > 0 and finite");
  need(o.padding_deceleration_mps2 > 0.0 && o.padding_deceleration_mps2 <= finite_max,
       "padding_deceleration_mps2", o.padding_deceleration_mps2, "must be > 0 and finite");
}

SamplerResult SampleTrajectory(const EgoState& start, const std::vector<Vec2>& reference_path,
                               const collision::CollisionWorld& world,
                               const SamplerOptions& options) {
  const Clock::time_point entry = Clock::now();
  const Clock::time_point deadline =
      entry + std::chrono::duration_cast<Clock::duration>(
                  std::chrono::duration<double, std::milli>(options.deadline_ms));
  ValidateSamplerOptions(options);
  RequireFinite(start.t_s, "start.t_s");
  RequireFinite(start.x_m, "start.x_m");
  RequireFinite(start.y_m, "start.y_m");
  RequireFinite(start.heading_rad, "start.heading_rad");
  RequireFinite(start.speed_mps, "start.speed_mps");
  RequireFinite(start.steering_rad, "start.steering_rad");
  for (std::size_t i = 0; i < reference_path.size(); ++i)
    if (!std::isfinite(reference_path[i].x) || !std::isfinite(reference_path[i].y))
      throw std::invalid_argument("SampleTrajectory: reference_path[" + std::to_string(i) +
                                  "] is not finite");
  if (options.quiet_ompl) ompl::msg::setLogLevel(ompl::msg::LOG_WARN);

  const SamplerOptions& o = options;
  const VehicleLimits& l = o.limits;
  Problem problem(o, world);
  problem.route = ArcLengthPath(reference_path);
  if (problem.route.empty())
    throw std::invalid_argument(
        "SampleTrajectory: reference_path needs at least two distinct "
        "points, got " +
        std::to_string(reference_path.size()) + " point(s)");
  problem.start = RolloutTrajectory(start, {}, o.step_s, l).states.front();
  problem.start_arc_m = RouteArcAtStart(problem.route, problem.start.position());
  problem.total_steps = static_cast<int>(std::lround(o.horizon_s / o.step_s));
  problem.end_time_s = problem.start.t_s + problem.total_steps * o.step_s;
  problem.acceleration_scale = std::max(-l.min_acceleration_mps2, l.max_acceleration_mps2);
  problem.time_weight = std::max(kMinTimeWeightMPerS, o.reference_speed_mps);
  {
    // Full throttle from the start speed up to the speed cap.
    const double v0 = problem.start.speed_mps, T = o.horizon_s, a = l.max_acceleration_mps2;
    const double t_cap = std::min(T, (l.max_speed_mps - v0) / a);
    problem.reach_m = v0 * t_cap + 0.5 * a * t_cap * t_cap + l.max_speed_mps * (T - t_cap) + 5.0;
  }
  const EgoState& s0 = problem.start;

  SamplerResult result;
  auto finish = [&](std::vector<EgoControl> controls, SamplerStatus status) {
    // The trajectory, its progress, and its risk, effort and validity re-evaluated step by step.
    controls = PadWithBraking(s0, std::move(controls), problem.total_steps, o);
    result.trajectory = RolloutTrajectory(s0, controls, o.step_s, l);
    bool valid = true;
    double risk = 0.0, effort = 0.0;
    for (std::size_t k = 0; k < result.trajectory.controls.size(); ++k) {
      effort += problem.StepEffort(result.trajectory.controls[k]);
      if (problem.Evaluate(result.trajectory.states[k + 1], &risk) != kFree) valid = false;
    }
    if (status == SamplerStatus::kExactSolution && !valid)
      BrokenInvariant("the chosen horizon branch does not re-roll to a valid trajectory");
    if (status == SamplerStatus::kApproximateSolution && !valid)
      status = Clock::now() >= deadline ? SamplerStatus::kTimeout : SamplerStatus::kNoSolution;
    result.status = status;
    result.progress_m =
        RouteArcsOfStates(problem.route, result.trajectory.states).back() - problem.start_arc_m;
    result.risk = risk;
    result.effort = effort;
    result.objective = problem.Objective(result.progress_m, risk, effort);
    result.stoppable = valid && problem.StopsSafely(result.trajectory.states.back());
    result.validity_checks = problem.validity_checks;
    result.world_queries = problem.world_queries;
    result.sampling_ms = std::chrono::duration<double, std::milli>(Clock::now() - entry).count();
    return result;
  };

  // The start: invalid when it overlaps a forbidden object (its lateral acceleration is the
  // driver's past, not the plan's: only propagated states are held to that bound).
  ++problem.validity_checks;
  ++problem.world_queries;
  const collision::CollisionQueryResult start_hit =
      world.Query(EgoBox(s0, o.ego_length_m, o.ego_width_m), s0.t_s, o.forbid_weight_threshold);
  if (start_hit.in_collision) return finish({}, SamplerStatus::kInvalidStart);

  // OMPL set-up: state space, controls, propagation, validity, samplers, problem, planner.
  auto space = std::make_shared<SpaceTimeStateSpace>(problem.time_weight);
  {
    ob::RealVectorBounds bounds(kDimension);
    const double r = l.max_speed_mps * o.horizon_s + o.ego_length_m + 10.0;
    bounds.setLow(kX, s0.x_m - r);
    bounds.setHigh(kX, s0.x_m + r);
    bounds.setLow(kY, s0.y_m - r);
    bounds.setHigh(kY, s0.y_m + r);
    bounds.setLow(kHeading, -M_PI);
    bounds.setHigh(kHeading, M_PI);
    bounds.setLow(kSpeed, l.min_speed_mps);
    bounds.setHigh(kSpeed, l.max_speed_mps);
    bounds.setLow(kSteering, -l.max_steering_rad);
    bounds.setHigh(kSteering, l.max_steering_rad);
    bounds.setLow(kTime, s0.t_s - o.step_s);
    bounds.setHigh(kTime, problem.end_time_s + o.max_control_steps * o.step_s);
    bounds.setLow(kRisk, 0.0);
    bounds.setHigh(kRisk, std::numeric_limits<double>::max());
    bounds.setLow(kEffort, 0.0);
    bounds.setHigh(kEffort, std::numeric_limits<double>::max());
    bounds.setLow(kFlag, 0.0);
    bounds.setHigh(kFlag, kBeyondHorizon);
    bounds.setLow(kSerial, 0.0);
    bounds.setHigh(kSerial, std::numeric_limits<double>::max());
    bounds.setLow(kArc, std::numeric_limits<double>::lowest());
    bounds.setHigh(kArc, std::numeric_limits<double>::max());
    space->setBounds(bounds);
  }
  // Distinct, reproducible streams for the three generators.
  const std::uint32_t tree_seed = o.seed * 2654435761u + 1u;
  const std::uint32_t target_seed = o.seed * 2654435761u + 2u;
  const std::uint32_t control_seed = o.seed * 2654435761u + 3u;
  space->setStateSamplerAllocator([&problem, target_seed](const ob::StateSpace* s) {
    return std::make_shared<RouteBandSampler>(s, &problem, target_seed);
  });
  auto controls = std::make_shared<oc::RealVectorControlSpace>(space, 2);
  {
    ob::RealVectorBounds bounds(2);
    bounds.setLow(0, l.min_acceleration_mps2);
    bounds.setHigh(0, l.max_acceleration_mps2);
    bounds.setLow(1, -l.max_steering_rate_radps);
    bounds.setHigh(1, l.max_steering_rate_radps);
    controls->setBounds(bounds);
  }
  auto si = std::make_shared<oc::SpaceInformation>(space, controls);
  si->setStatePropagator(std::make_shared<BicyclePropagator>(si, &problem));
  si->setStateValidityChecker(std::make_shared<FlagValidityChecker>(si, &problem));
  si->setPropagationStepSize(o.step_s);
  si->setMinMaxControlDuration(static_cast<unsigned int>(o.min_control_steps),
                               static_cast<unsigned int>(o.max_control_steps));
  si->setDirectedControlSamplerAllocator([&problem, control_seed](const oc::SpaceInformation* s) {
    return std::make_shared<ProgressControlSampler>(s, &problem, control_seed);
  });
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  {
    ob::State* root = si->allocState();
    double* q = Values(root);
    FromEgoState(s0, q);
    q[kRisk] = 0.0;  // Risk accrues per step, from the first propagated state on.
    q[kEffort] = 0.0;
    q[kFlag] = kFree;
    q[kSerial] = 0.0;
    q[kArc] = problem.start_arc_m;
    pdef->addStartState(root);
    si->freeState(root);
  }
  pdef->setGoal(std::make_shared<HorizonGoal>(si, &problem));
  SpaceTimeRrt planner(si, tree_seed);
  planner.setProblemDefinition(pdef);
  planner.setup();

  // Termination: the deadline, or the iteration budget (then the result is reproducible).
  std::int64_t iterations = 0;
  const double seconds_left = std::chrono::duration<double>(deadline - Clock::now()).count();
  const ob::PlannerTerminationCondition ptc = ob::plannerOrTerminationCondition(
      ob::timedPlannerTerminationCondition(std::max(0.0, seconds_left)),
      ob::PlannerTerminationCondition([&iterations, &o] {
        if (iterations >= o.max_iterations) return true;
        ++iterations;
        return false;
      }));
  // RRT returns at its first goal state; solving again grows the same tree further.
  ob::PlannerStatus last_status = ob::PlannerStatus::UNKNOWN;
  int solves_exact = 0;
  // Convergence: the best solution objective so far, and solutions in a row without a gain of
  // more than stall_improvement_m over it.
  double best_solution_objective = -std::numeric_limits<double>::infinity();
  int stalled = 0;
  while (Clock::now() < deadline && iterations < o.max_iterations &&
         (o.max_solutions == 0 || solves_exact < o.max_solutions)) {
    last_status = planner.solve(ptc);
    if (last_status != ob::PlannerStatus::EXACT_SOLUTION) break;
    if (solves_exact++ == 0)
      result.first_solution_ms =
          std::chrono::duration<double, std::milli>(Clock::now() - entry).count();
    const ob::PathPtr path = pdef->getSolutionPath();
    auto* control_path = path ? path->as<oc::PathControl>() : nullptr;
    if (control_path == nullptr || control_path->getStateCount() == 0)
      BrokenInvariant("an exact solve left no control path");
    const double* end = Values(control_path->getStates().back());
    const double objective =
        problem.Objective(problem.Progress(end), end[kRisk], end[kEffort]);
    if (objective > best_solution_objective + o.stall_improvement_m) {
      stalled = 0;
    } else {
      ++stalled;
    }
    best_solution_objective = std::max(best_solution_objective, objective);
    pdef->clearSolutionPaths();
    if (o.stall_solutions > 0 && stalled >= o.stall_solutions) {
      result.converged = true;
      break;
    }
  }
  result.iterations = static_cast<int>(iterations);
  result.ompl_status = solves_exact > 0
                           ? ob::PlannerStatus(ob::PlannerStatus::EXACT_SOLUTION).asString()
                           : last_status.asString();

  // The best solution branch by the objective (ties: the earlier branch); else the best branch
  // at the horizon; else the deepest branch (latest, ties by objective).
  const std::vector<TreeNode> tree = planner.Tree();
  result.tree_states = static_cast<int>(tree.size());
  // RRT puts the start into its tree in solve(): when the deadline had passed before the first
  // solve (set-up under heavy load can take longer than a short deadline), the tree is empty and
  // the answer is braking from the start.
  if (tree.empty()) {
    result.solutions = 0;
    return finish({}, SamplerStatus::kApproximateSolution);
  }
  const double inf = std::numeric_limits<double>::infinity();
  int best = -1, best_horizon = -1, deepest = 0;
  double best_objective = -inf, best_horizon_objective = -inf, deepest_objective = -inf;
  for (std::size_t i = 0; i < tree.size(); ++i) {
    const double* q = tree[i].state;
    const double objective =
        problem.Objective(problem.Progress(q), q[kRisk], q[kEffort]);
    const int index = static_cast<int>(i);
    if (q[kTime] >= problem.end_time_s - 0.5 * o.step_s) {
      if (objective > best_horizon_objective)
        best_horizon_objective = objective, best_horizon = index;
      if (objective > best_objective && problem.IsSolution(q)) {
        best_objective = objective, best = index;
      }
    }
    const double deepest_time = tree[deepest].state[kTime];
    if (q[kTime] > deepest_time + 1e-9 ||
        (q[kTime] > deepest_time - 1e-9 && objective > deepest_objective))
      deepest = index, deepest_objective = objective;
  }
  result.solutions = solves_exact;
  if (best >= 0) {
    std::vector<EgoControl> branch = BranchControls(tree, best);
    if (static_cast<int>(branch.size()) != problem.total_steps)
      BrokenInvariant("a horizon branch does not have horizon / step controls");
    // The re-roll reproduces the tree's states exactly (same integrator, same clipping).
    const EgoState end = RolloutTrajectory(s0, branch, o.step_s, l).states.back();
    const double* q = tree[best].state;
    if (end.x_m != q[kX] || end.y_m != q[kY] || end.speed_mps != q[kSpeed] || end.t_s != q[kTime])
      BrokenInvariant("the re-rolled branch differs from the tree's states");
    return finish(std::move(branch), SamplerStatus::kExactSolution);
  }
  return finish(BranchControls(tree, best_horizon >= 0 ? best_horizon : deepest),
                SamplerStatus::kApproximateSolution);
}

}  // namespace occplan::planners
