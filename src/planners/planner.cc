// The planning cycle (docs/planner.md): world build → sampling → refinement → verification, with
// a braking fallback for every failure.
#include "occplan/planners/planner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace occplan::planners {
namespace {

using Clock = std::chrono::steady_clock;

double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

template <typename T>
std::string FieldError(const std::string& field, T value, const std::string& rule) {
  std::ostringstream message;
  message << "PlannerOptions." << field << " = " << value << ": " << rule;
  return message.str();
}

/// The ego's state at the scene's current step, clamped to the limits.

/// Whether a parking-space map feature lies within radius_m of `position` [m, scene frame].
bool NearParkingSpace(const Scene& scene, const Vec2& position, double radius_m) {
  for (const MapFeature& feature : scene.map_features())
    if (feature.type == MapFeatureType::kParkingSpace &&
        PointPolygonDistance(position, feature.points) <= radius_m)
      return true;
  return false;
}

/// The goal's desired speed (finite and >= 0: Scene::Validate), else PlanningGoal's default;
/// at most options.parking_area_speed_mps (when > 0) while a parking space is within
/// options.parking_area_radius_m of the ego at `ego_position`; clamped to the sampler's limits.
double ReferenceSpeed(const Scene& scene, const Vec2& ego_position, const PlannerOptions& options) {
  const VehicleLimits& limits = options.sampler.limits;
  double desired =
      scene.goal() ? scene.goal()->desired_speed_mps : PlanningGoal{}.desired_speed_mps;
  if (options.parking_area_speed_mps > 0.0 && desired > options.parking_area_speed_mps &&
      NearParkingSpace(scene, ego_position, options.parking_area_radius_m))
    desired = options.parking_area_speed_mps;
  return std::clamp(desired, limits.min_speed_mps, limits.max_speed_mps);
}

/// The braking answer of a cycle that found nothing usable: status fallback with the reason,
/// braking at `deceleration_mps2` (the options' comfortable fallback deceleration by default).
PlanResult FallbackPlan(const EgoState& start, const std::vector<Vec2>& route,
                        const PlannerOptions& options, const std::string& reason,
                        double deceleration_mps2, bool keep_lane) {
  const SamplerOptions& sampler = options.sampler;
  const int steps = static_cast<int>(std::lround(sampler.horizon_s / sampler.step_s));
  PlanResult plan;
  plan.status = PlanStatus::kFallback;
  plan.reason = reason;
  plan.trajectory = keep_lane ? LaneKeepingBrakingTrajectory(start, route, sampler.limits,
                                                             deceleration_mps2, steps,
                                                             sampler.step_s)
                              : BrakingTrajectory(start, sampler.limits, deceleration_mps2,
                                                  steps, sampler.step_s);
  plan.cost = 0.0;
  plan.cost_source = "fallback";
  return plan;
}

/// What a trajectory breaks first: a limit (at step 0), or the first of its states that
/// touches a forbidden object; an empty message and step -1 when nothing.
struct TrajectoryProblem {
  std::string message;
  int step = -1;
};

TrajectoryProblem FirstTrajectoryProblem(const EgoTrajectory& trajectory,
                                         const collision::CollisionWorld& world,
                                         const VehicleLimits& limits, double ego_length_m,
                                         double ego_width_m, double forbid_weight_threshold) {
  const std::vector<std::string> issues = CheckTrajectory(trajectory, limits);
  if (!issues.empty()) return {issues.front(), 0};
  for (std::size_t k = 0; k < trajectory.states.size(); ++k) {
    const EgoState& state = trajectory.states[k];
    const collision::CollisionQueryResult hit =
        world.Query(EgoBox(state, ego_length_m, ego_width_m), state.t_s, forbid_weight_threshold);
    if (hit.in_collision) {
      const collision::WorldObject& object = world.objects()[hit.hit_index];
      std::ostringstream message;
      message << "step " << k << " (t = " << state.t_s << " s) overlaps "
              << collision::ObjectKindName(object.kind) << " object " << hit.hit_index;
      if (object.hypothesis_index >= 0)
        message << " (hypothesis " << object.hypothesis_index << " mode " << object.mode_index
                << ")";
      return {message.str(), static_cast<int>(k)};
    }
  }
  return {};
}

/// Empty when the trajectory keeps the limits and touches no forbidden object at any of its
/// states; else what it breaks first.
std::string VerifyTrajectory(const EgoTrajectory& trajectory,
                             const collision::CollisionWorld& world, const VehicleLimits& limits,
                             double ego_length_m, double ego_width_m,
                             double forbid_weight_threshold) {
  return FirstTrajectoryProblem(trajectory, world, limits, ego_length_m, ego_width_m,
                                forbid_weight_threshold)
      .message;
}

/// The path moved sideways by lateral_m (left +): each point along the normal of the mean of
/// the unit directions of the segments that meet there. Empty when the path is.
ArcLengthPath ShiftedPath(const ArcLengthPath& path, double lateral_m) {
  const std::vector<Vec2>& points = path.points();
  if (path.empty()) return {};
  auto unit = [](const Vec2& v) { return v * (1.0 / std::hypot(v.x, v.y)); };
  std::vector<Vec2> shifted;
  shifted.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    // Consecutive points are distinct (ArcLengthPath drops duplicates).
    Vec2 direction{0.0, 0.0};
    if (i > 0) direction = direction + unit(points[i] - points[i - 1]);
    if (i + 1 < points.size()) direction = direction + unit(points[i + 1] - points[i]);
    const double norm = std::hypot(direction.x, direction.y);
    if (norm < 1e-9) continue;  // a full turn back: no normal
    shifted.push_back(points[i] + Vec2{-direction.y, direction.x} * (lateral_m / norm));
  }
  return ArcLengthPath(std::move(shifted));
}

double ProgressAlong(const std::vector<Vec2>& path, const EgoTrajectory& trajectory) {
  return RouteProgressOfStates(ArcLengthPath(path), trajectory.states);
}

void CountHypotheses(const Scene& scene, const HypothesisSet& set, PlanLoad* load) {
  for (const Hypothesis& h : set.hypotheses) {
    if (h.track_index == scene.sdc_index()) continue;
    ++load->hypotheses;
    if (h.hidden) ++load->hidden_hypotheses;
    load->trajectories += static_cast<int>(h.modes.size());
  }
}

}  // namespace

EgoState StartState(const Scene& scene, const VehicleLimits& limits) {
  const AgentState& now = scene.ego().states[scene.current_index()];
  EgoState start;
  start.x_m = now.x;
  start.y_m = now.y;
  start.heading_rad = now.heading;
  start.speed_mps =
      std::clamp(std::hypot(now.vx, now.vy), limits.min_speed_mps, limits.max_speed_mps);
  start.steering_rad = 0.0;
  return start;
}

int CoverDiscCount(const OrientedBox& box, double excess_m, int max_discs) {
  const double w = std::min(box.length, box.width);
  const double l = std::max(box.length, box.width);
  // A piece of length p of a box of width w has a covering disc of radius √((p/2)² + (w/2)²);
  // it reaches `excess_m` beyond the long sides when p = 2·√((w/2 + e)² − (w/2)²).
  const double piece =
      2.0 * std::sqrt((0.5 * w + excess_m) * (0.5 * w + excess_m) - 0.25 * w * w);
  return std::clamp(static_cast<int>(std::ceil(l / piece - 1e-9)), 1, max_discs);
}

std::vector<RefinementObstacle> SelectRefinementObstacles(const collision::CollisionWorld& world,
                                                          const EgoTrajectory& warm_start,
                                                          const PlannerOptions& options) {
  std::vector<RefinementObstacle> obstacles;
  const double dt = warm_start.step_s;
  for (std::size_t step = 1; step < warm_start.states.size(); ++step) {
    const EgoState& state = warm_start.states[step];
    const std::vector<int> near = world.ObjectsNear(
        state.position(), options.obstacle_selection_radius_m, state.t_s, state.t_s, 0.0);
    for (int index : near) {
      const collision::WorldObject& object = world.objects()[index];
      int discs = 1;
      std::string label;
      if (object.kind == collision::ObjectKind::kAgent) {
        // The slice stands for the nearest step of its centre time: only that step's state is
        // constrained against it.
        const double center_time = 0.5 * (object.t_begin_s + object.t_end_s);
        if (static_cast<int>(std::lround((center_time - warm_start.states[0].t_s) / dt)) !=
            static_cast<int>(step))
          continue;
        label = "hypothesis " + std::to_string(object.hypothesis_index) + " mode " +
                std::to_string(object.mode_index);
        discs = CoverDiscCount(object.footprint, options.agent_cover_excess_m,
                               options.max_agent_discs);
      } else if (object.kind == collision::ObjectKind::kStaticObstacle) {
        // Its footprint box (a polygon's bounding box: a cover of it) cut along its long side
        // into pieces short enough that each piece's covering disc reaches at most
        // static_cover_excess_m beyond the long sides; alive at every step. Wide ones
        // (buildings) would be covered by discs reaching far beyond their ends: left to the
        // sampler and the verification.
        const double w = std::min(object.footprint.length, object.footprint.width);
        if (w > options.max_static_obstacle_width_m) continue;
        discs = CoverDiscCount(object.footprint, options.static_cover_excess_m,
                               options.max_static_obstacle_discs);
        label = "static obstacle " + std::to_string(object.map_feature_id);
      } else {
        continue;  // Road edges: the lateral cost and the verification keep the ego off them.
      }
      // The discs run along the box's longer side.
      const bool along_length = object.footprint.length >= object.footprint.width;
      const double long_side = along_length ? object.footprint.length : object.footprint.width;
      const double short_side = along_length ? object.footprint.width : object.footprint.length;
      const double axis_angle = object.footprint.heading + (along_length ? 0.0 : 0.5 * M_PI);
      std::vector<double> offsets;
      double radius = 0.0;
      EgoDiscCover(long_side, short_side, discs, &offsets, &radius);
      const Vec2 axis{std::cos(axis_angle), std::sin(axis_angle)};
      for (double offset : offsets) {
        RefinementObstacle disc;
        disc.step = static_cast<int>(step);
        disc.center = object.footprint.center + axis * offset;
        disc.radius_m = radius;
        disc.weight = object.weight;
        disc.hard = object.weight >= options.forbid_weight_threshold;
        disc.label = label;
        obstacles.push_back(std::move(disc));
      }
    }
  }
  return obstacles;
}

std::vector<RefinementEdge> SelectRefinementEdges(const collision::CollisionWorld& world,
                                                  const EgoTrajectory& warm_start,
                                                  double ego_length_m, double ego_width_m,
                                                  const PlannerOptions& options) {
  std::vector<RefinementEdge> edges;
  const double half_diagonal = 0.5 * std::hypot(ego_length_m, ego_width_m);
  for (std::size_t step = 1; step < warm_start.states.size(); ++step) {
    const EgoState& state = warm_start.states[step];
    const Vec2 centre = state.position();
    for (int index : world.ObjectsNear(centre, half_diagonal + options.road_edge_selection_gap_m,
                                       state.t_s, state.t_s, 0.0)) {
      const collision::WorldObject& object = world.objects()[index];
      if (object.kind != collision::ObjectKind::kRoadEdge) continue;
      const OrientedBox& box = object.footprint;
      const Vec2 along{std::cos(box.heading), std::sin(box.heading)};
      Vec2 normal{-along.y, along.x};
      const Vec2 offset = centre - box.center;
      if (std::fabs(offset.Dot(along)) > 0.5 * box.length) continue;  // beyond its ends
      double side = offset.Dot(normal);
      if (side < 0.0) {
        normal = normal * -1.0;
        side = -side;
      }
      // The box's nearest corner: its extent toward the line is the half length and width
      // projected on the normal.
      const double c = std::cos(state.heading_rad), s = std::sin(state.heading_rad);
      const double reach = 0.5 * ego_length_m * std::fabs(c * normal.x + s * normal.y) +
                           0.5 * ego_width_m * std::fabs(-s * normal.x + c * normal.y);
      if (side - reach - 0.5 * box.width > options.road_edge_selection_gap_m) continue;
      RefinementEdge edge;
      edge.step = static_cast<int>(step);
      edge.point = box.center;
      edge.normal = normal;
      edge.half_thickness_m = 0.5 * box.width;
      edge.label = "road edge " + std::to_string(object.map_feature_id);
      edges.push_back(std::move(edge));
    }
  }
  return edges;
}

void ValidatePlannerOptions(const PlannerOptions& options) {
  if (!(options.deadline_ms > 0.0) || !std::isfinite(options.deadline_ms))
    throw std::invalid_argument(FieldError("deadline_ms", options.deadline_ms, "must be > 0"));
  if (!(options.refinement_reserve_ms >= 0.0) || !std::isfinite(options.refinement_reserve_ms))
    throw std::invalid_argument(FieldError("refinement_reserve_ms", options.refinement_reserve_ms,
                                           "must be >= 0 and finite"));
  if (!(options.verification_reserve_ms >= 0.0) ||
      !std::isfinite(options.verification_reserve_ms))
    throw std::invalid_argument(FieldError("verification_reserve_ms",
                                           options.verification_reserve_ms,
                                           "must be >= 0 and finite"));
  if (!(options.teardown_reserve_us_per_object >= 0.0) ||
      !std::isfinite(options.teardown_reserve_us_per_object))
    throw std::invalid_argument(FieldError("teardown_reserve_us_per_object",
                                           options.teardown_reserve_us_per_object,
                                           "must be >= 0 and finite"));
  if (!(options.min_sampling_ms > 0.0) || !std::isfinite(options.min_sampling_ms))
    throw std::invalid_argument(
        FieldError("min_sampling_ms", options.min_sampling_ms, "must be > 0"));
  if (!(options.forbid_weight_threshold > 0.0) || std::isnan(options.forbid_weight_threshold))
    throw std::invalid_argument(
        FieldError("forbid_weight_threshold", options.forbid_weight_threshold, "must be > 0"));
  if (!(options.agent_cover_excess_m > 0.0) || !std::isfinite(options.agent_cover_excess_m))
    throw std::invalid_argument(FieldError("agent_cover_excess_m", options.agent_cover_excess_m,
                                           "must be > 0 and finite"));
  if (options.max_agent_discs < 1)
    throw std::invalid_argument(
        FieldError("max_agent_discs", options.max_agent_discs, "must be >= 1"));
  if (!(options.max_static_obstacle_width_m >= 0.0) ||
      !std::isfinite(options.max_static_obstacle_width_m))
    throw std::invalid_argument(FieldError("max_static_obstacle_width_m",
                                           options.max_static_obstacle_width_m,
                                           "must be >= 0 and finite"));
  if (!(options.static_cover_excess_m > 0.0) || !std::isfinite(options.static_cover_excess_m))
    throw std::invalid_argument(FieldError("static_cover_excess_m", options.static_cover_excess_m,
                                           "must be > 0 and finite"));
  if (options.refinement_passes < 1)
    throw std::invalid_argument(
        FieldError("refinement_passes", options.refinement_passes, "must be >= 1"));
  if (options.max_static_obstacle_discs < 1)
    throw std::invalid_argument(FieldError("max_static_obstacle_discs",
                                           options.max_static_obstacle_discs, "must be >= 1"));
  if (!(options.road_edge_selection_gap_m >= 0.0) ||
      !std::isfinite(options.road_edge_selection_gap_m))
    throw std::invalid_argument(FieldError("road_edge_selection_gap_m",
                                           options.road_edge_selection_gap_m, "must be >= 0"));
  if (!(options.obstacle_selection_radius_m >= 0.0) ||
      !std::isfinite(options.obstacle_selection_radius_m))
    throw std::invalid_argument(FieldError("obstacle_selection_radius_m",
                                           options.obstacle_selection_radius_m, "must be >= 0"));
  if (!(options.parking_area_speed_mps >= 0.0) || !std::isfinite(options.parking_area_speed_mps))
    throw std::invalid_argument(FieldError("parking_area_speed_mps",
                                           options.parking_area_speed_mps,
                                           "must be >= 0 and finite (0: off)"));
  if (!(options.parking_area_radius_m >= 0.0) || !std::isfinite(options.parking_area_radius_m))
    throw std::invalid_argument(FieldError("parking_area_radius_m", options.parking_area_radius_m,
                                           "must be >= 0 and finite"));
  if (!(options.swerve_when_no_stop_is_clear_m >= 0.0) ||
      !std::isfinite(options.swerve_when_no_stop_is_clear_m))
    throw std::invalid_argument(FieldError("swerve_when_no_stop_is_clear_m",
                                           options.swerve_when_no_stop_is_clear_m,
                                           "must be >= 0 and finite (0: off)"));
  if (!(options.fallback_deceleration_mps2 > 0.0) ||
      !std::isfinite(options.fallback_deceleration_mps2))
    throw std::invalid_argument(FieldError("fallback_deceleration_mps2",
                                           options.fallback_deceleration_mps2, "must be > 0"));
  if (!(options.emergency_deceleration_mps2 >= options.fallback_deceleration_mps2) ||
      !std::isfinite(options.emergency_deceleration_mps2))
    throw std::invalid_argument(FieldError("emergency_deceleration_mps2",
                                           options.emergency_deceleration_mps2,
                                           "must be >= fallback_deceleration_mps2"));
  const std::vector<std::string> refiners = RefinerNames();
  if (std::find(refiners.begin(), refiners.end(), options.refiner) == refiners.end()) {
    std::string known;
    for (const std::string& name : refiners) known += (known.empty() ? "" : ", ") + name;
    throw std::invalid_argument("PlannerOptions.refiner = '" + options.refiner +
                                "': unknown (use " + known + ")");
  }
  ValidateSamplerOptions(options.sampler);
  // The world's constructor validates its options; an empty world is free to build.
  collision::CollisionWorld(std::vector<collision::WorldObject>{}, options.world);
  // The refinement's options are validated with a trivial one-step problem.
  RefinementProblem problem;
  problem.limits = options.sampler.limits;
  problem.warm_start =
      RolloutTrajectory(problem.start, {EgoControl{}}, options.sampler.step_s, problem.limits);
  ValidateRefinement(problem, options.refinement);
}

double CoLocatedModeProbability(const Hypothesis& hypothesis, int mode, int step) {
  const Vec2& here = hypothesis.modes[mode].positions[step];
  double probability = 0.0;
  for (const HypothesisMode& other : hypothesis.modes)
    if (Distance(other.positions[step], here) <= hypothesis.width_m) probability += other.probability;
  return std::min(probability, 1.0);
}

namespace {

/// The broad phase's build time [ms] for n objects: cost · n · log2(n), FCL's top-down tree
/// build. `cost` is learnt from this process's own builds (BroadPhaseCost), because it differs by
/// machine and load (about 0.1–0.4 µs per object and level on the 2-core reference VM).
double BroadPhaseBuildMs(double cost, std::size_t n) {
  const double objects = static_cast<double>(n);
  return objects < 2.0 ? 0.0 : cost * objects * std::log2(objects);
}

/// The broad phase's cost per object and tree level [ms], as measured: an exponential average
/// over the builds of at least 1,000 objects this process made, starting from a pessimistic
/// value. Shared by all threads (relaxed: a stale value only moves a cut by a few objects). It
/// decides only where a world build that would miss the deadline is cut, which deterministic
/// closed-loop runs (deadline 10⁶ ms) never do, so their results do not depend on it.
std::atomic<double>& BroadPhaseCost() {
  static std::atomic<double> cost{0.5e-3};
  return cost;
}

void LearnBroadPhaseCost(std::size_t objects, double build_ms) {
  if (objects < 1000 || !(build_ms > 0.0)) return;
  const double measured = build_ms / (static_cast<double>(objects) *
                                      std::log2(static_cast<double>(objects)));
  std::atomic<double>& cost = BroadPhaseCost();
  cost.store(0.7 * cost.load(std::memory_order_relaxed) + 0.3 * measured,
             std::memory_order_relaxed);
}

/// BuildCollisionWorld that stops adding hypotheses when the objects so far, plus the broad
/// phase's build time for them (BroadPhaseBuildMs), would pass `stop_at`; then `*built` <
/// set.hypotheses.size() is the count it took (map obstacles always go in).
collision::CollisionWorld BuildCollisionWorldUntil(const Scene& scene, const HypothesisSet& set,
                                                   const collision::CollisionWorldOptions& options,
                                                   Clock::time_point stop_at,
                                                   std::size_t* built) {
  ValidateHypothesisSet(set);
  std::vector<collision::WorldObject> objects = MapObstacleObjects(scene.map_features(), options);
  const double cost = BroadPhaseCost().load(std::memory_order_relaxed);
  const auto would_pass_stop = [&](std::size_t n) {
    return Clock::now() + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double, std::milli>(BroadPhaseBuildMs(cost, n))) >
           stop_at;
  };
  std::size_t h = 0;
  for (; h < set.hypotheses.size(); ++h) {
    if (would_pass_stop(objects.size())) break;
    const Hypothesis& hypothesis = set.hypotheses[h];
    if (hypothesis.track_index == scene.sdc_index()) continue;  // the ego never blocks itself
    for (std::size_t m = 0; m < hypothesis.modes.size(); ++m) {
      const HypothesisMode& mode = hypothesis.modes[m];
      std::vector<OrientedBox> boxes;
      boxes.reserve(mode.positions.size());
      for (std::size_t k = 0; k < mode.positions.size(); ++k)
        boxes.push_back(
            {mode.positions[k], mode.headings[k], hypothesis.length_m, hypothesis.width_m});
      std::vector<collision::WorldObject> slices = TrajectorySliceObjects(
          boxes, set.step_duration_s, hypothesis.existence_probability * mode.probability,
          static_cast<int>(h), static_cast<int>(m), options);
      for (std::size_t k = 0; k < slices.size(); ++k)
        slices[k].weight = hypothesis.existence_probability *
                           CoLocatedModeProbability(hypothesis, static_cast<int>(m),
                                                    static_cast<int>(k));
      objects.insert(objects.end(), std::make_move_iterator(slices.begin()),
                     std::make_move_iterator(slices.end()));
    }
  }
  *built = h;
  const std::size_t count = objects.size();
  const Clock::time_point build_start = Clock::now();
  collision::CollisionWorld world(std::move(objects), options);
  LearnBroadPhaseCost(count, MillisecondsSince(build_start));
  return world;
}

}  // namespace

collision::CollisionWorld BuildCollisionWorld(const Scene& scene, const HypothesisSet& set,
                                              const collision::CollisionWorldOptions& options) {
  std::size_t built = 0;
  return BuildCollisionWorldUntil(scene, set, options, Clock::time_point::max(), &built);
}

EgoTrajectory BrakingTrajectory(const EgoState& start, const VehicleLimits& limits,
                                double deceleration_mps2, int steps, double step_s) {
  if (!(deceleration_mps2 > 0.0) || !std::isfinite(deceleration_mps2))
    throw std::invalid_argument("BrakingTrajectory: deceleration_mps2 = " +
                                std::to_string(deceleration_mps2) + ": must be > 0");
  if (steps < 1)
    throw std::invalid_argument("BrakingTrajectory: steps = " + std::to_string(steps) +
                                ": must be >= 1");
  if (!(step_s > 0.0) || !std::isfinite(step_s))
    throw std::invalid_argument("BrakingTrajectory: step_s = " + std::to_string(step_s) +
                                ": must be > 0");
  ValidateVehicleLimits(limits);
  std::vector<EgoControl> controls(steps);
  // δ evolves exactly as δ + ω·dt inside the bounds, so the steering rate that brings it back to
  // 0 can be planned ahead of the rollout.
  double steering =
      std::clamp(start.steering_rad, -limits.max_steering_rad, limits.max_steering_rad);
  for (EgoControl& control : controls) {
    control.acceleration_mps2 = std::max(-deceleration_mps2, limits.min_acceleration_mps2);
    control.steering_rate_radps = std::clamp(-steering / step_s, -limits.max_steering_rate_radps,
                                             limits.max_steering_rate_radps);
    steering += control.steering_rate_radps * step_s;
  }
  return RolloutTrajectory(start, controls, step_s, limits);
}

namespace {

/// `steps` controls of `step_s` [s] from `start`: acceleration `acceleration_mps2` (clipped to
/// the limits) and the steering rate (within its bound) toward PurePursuitSteering along the
/// non-empty `path`, rolled out with RolloutTrajectory.
EgoTrajectory LaneKeepingRollout(const EgoState& start, const ArcLengthPath& path,
                                 const VehicleLimits& limits, double acceleration_mps2, int steps,
                                 double step_s) {
  std::vector<EgoControl> controls;
  EgoState state = RolloutTrajectory(start, {}, step_s, limits).states.front();
  double arc = RouteArcAtStart(path, state.position());
  for (int k = 0; k < steps; ++k) {
    const double wanted = PurePursuitSteering(state, path, arc, limits);
    const EgoControl control{
        std::clamp(acceleration_mps2, limits.min_acceleration_mps2, limits.max_acceleration_mps2),
        std::clamp((wanted - state.steering_rad) / step_s, -limits.max_steering_rate_radps,
                   limits.max_steering_rate_radps)};
    const EgoTrajectory one = RolloutTrajectory(state, {control}, step_s, limits);
    controls.push_back(one.controls.front());
    arc = NextRouteArc(path, arc, state.position(), one.states.back().position());
    state = one.states.back();
  }
  return RolloutTrajectory(start, controls, step_s, limits);
}

}  // namespace

EgoTrajectory LaneKeepingBrakingTrajectory(const EgoState& start, const std::vector<Vec2>& route,
                                           const VehicleLimits& limits, double deceleration_mps2,
                                           int steps, double step_s) {
  const EgoTrajectory straight =
      BrakingTrajectory(start, limits, deceleration_mps2, steps, step_s);  // Checks the inputs.
  const ArcLengthPath path(route);
  if (path.empty()) return straight;
  return LaneKeepingRollout(start, path, limits, -deceleration_mps2, steps, step_s);
}

const char* PlanStatusName(PlanStatus status) {
  switch (status) {
    case PlanStatus::kOk:
      return "ok";
    case PlanStatus::kFallback:
      return "fallback";
  }
  return "unknown";
}

std::vector<Vec2> PlanningReferencePath(const Scene& scene) {
  const AgentState& now = scene.ego().states[scene.current_index()];
  if (scene.goal()) {
    const ArcLengthPath route(scene.goal()->route);
    if (!route.empty()) {
      const double s0 = EgoArcOnRoute(scene, route);
      std::vector<Vec2> path{route.PointAt(s0)};
      double s = 0.0;
      for (std::size_t i = 1; i < route.points().size(); ++i) {
        s += Distance(route.points()[i - 1], route.points()[i]);
        if (s > s0 + 1e-6) path.push_back(route.points()[i]);
      }
      // Beyond the route's end the path goes straight on, so that a horizon that reaches past
      // the goal still has a direction to follow.
      path.push_back(route.PointAt(route.length() + 50.0));
      if (ArcLengthPath(path).length() > 1.0) return path;
    }
  }
  const Vec2 axis{std::cos(now.heading), std::sin(now.heading)};
  return {now.position() - axis * 5.0, now.position() + axis * 200.0};
}

PlanResult PlanTrajectory(const Scene& scene, const HypothesisSet& set,
                          const PlannerOptions& options) {
  ValidatePlannerOptions(options);  // Before the limits clamp the start.
  return PlanTrajectory(scene, set, options, StartState(scene, options.sampler.limits));
}

PlanResult PlanTrajectory(const Scene& scene, const HypothesisSet& set,
                          const PlannerOptions& options, const EgoState& given_start) {
  ValidatePlannerOptions(options);
  const Clock::time_point cycle_start = Clock::now();
  const VehicleLimits& limits = options.sampler.limits;
  for (double v : {given_start.x_m, given_start.y_m, given_start.heading_rad,
                   given_start.speed_mps, given_start.steering_rad})
    if (!std::isfinite(v))
      throw std::invalid_argument("PlanTrajectory: the start state is not finite");
  EgoState start = given_start;
  start.t_s = 0.0;
  start.speed_mps = std::clamp(start.speed_mps, limits.min_speed_mps, limits.max_speed_mps);
  start.steering_rad =
      std::clamp(start.steering_rad, -limits.max_steering_rad, limits.max_steering_rad);
  const AgentState& ego_now = scene.ego().states[scene.current_index()];

  PlanResult result;
  CountHypotheses(scene, set, &result.load);
  std::vector<Vec2> reference_path;
  collision::CollisionWorld world;
  auto finish = [&](PlanResult* r) {
    r->load.collision_checks = world.collision_checks();
    r->load.collision_objects = static_cast<std::int64_t>(world.size());
    // The world's teardown is part of the cycle the caller waits for.
    world = collision::CollisionWorld();
    r->load.total_ms = MillisecondsSince(cycle_start);
  };
  auto fall_back = [&](const std::string& reason) {
    // The stops, in order of preference: comfortable, then emergency, each keeping to the
    // lane first and then straight ahead; the first that touches no forbidden object is
    // driven. When none is clear, the emergency stop that keeps the lane.
    struct Stop {
      double deceleration_mps2;
      bool keep_lane;
      const char* note;
    };
    const Stop stops[] = {
        {options.fallback_deceleration_mps2, true, ""},
        {options.fallback_deceleration_mps2, false, "; the stop in the lane is not clear: straight ahead"},
        {options.emergency_deceleration_mps2, true,
         "; the comfortable stop is not clear: emergency braking"},
        {options.emergency_deceleration_mps2, false,
         "; the comfortable stop is not clear: emergency braking straight ahead"}};
    const Stop& last_resort = stops[2];  // the emergency stop in the lane
    PlanResult fallback;
    PlanResult last_resort_plan;
    TrajectoryProblem last_resort_problem;
    bool clear = false;
    for (const Stop& stop : stops) {
      fallback = FallbackPlan(start, reference_path, options, reason + stop.note,
                              stop.deceleration_mps2, stop.keep_lane);
      const TrajectoryProblem problem =
          world.size() == 0
              ? TrajectoryProblem{}
              : FirstTrajectoryProblem(fallback.trajectory, world, limits, ego_now.length,
                                       ego_now.width, options.forbid_weight_threshold);
      if (problem.message.empty()) {
        clear = true;
        break;
      }
      if (&stop == &last_resort) {
        last_resort_plan = fallback;
        last_resort_problem = problem;
      }
    }
    if (!clear) {
      fallback = std::move(last_resort_plan);
      const std::string no_stop = reason + "; no stop is clear (the emergency stop in the lane: " +
                                  last_resort_problem.message + "): ";
      fallback.reason = no_stop + "emergency braking in the lane";
      const ArcLengthPath lane(reference_path);
      if (!lane.empty() && start.speed_mps > 0.0) {
        // The candidates after the emergency stop, in order of preference, each as long as the
        // stop it replaces: the first clear one is driven, else the one that touches a forbidden
        // object latest if later than the stop.
        struct Candidate {
          EgoTrajectory trajectory;
          std::string note;
        };
        const int steps = static_cast<int>(fallback.trajectory.controls.size());
        std::vector<Candidate> candidates;
        if (options.hold_speed_when_no_stop_is_clear)
          candidates.push_back(
              {LaneKeepingRollout(start, lane, limits, 0.0, steps, options.sampler.step_s),
               "holding the speed in the lane"});
        if (options.swerve_when_no_stop_is_clear_m > 0.0) {
          for (const double side : {1.0, -1.0}) {
            const ArcLengthPath shifted =
                ShiftedPath(lane, side * options.swerve_when_no_stop_is_clear_m);
            if (shifted.empty()) continue;
            std::ostringstream note;
            note << "emergency braking steering " << options.swerve_when_no_stop_is_clear_m
                 << " m to the " << (side > 0.0 ? "left" : "right");
            candidates.push_back(
                {LaneKeepingRollout(start, shifted, limits, -options.emergency_deceleration_mps2,
                                    steps, options.sampler.step_s),
                 note.str()});
          }
        }
        int latest_step = last_resort_problem.step;
        for (Candidate& candidate : candidates) {
          const TrajectoryProblem problem =
              FirstTrajectoryProblem(candidate.trajectory, world, limits, ego_now.length,
                                     ego_now.width, options.forbid_weight_threshold);
          if (!problem.message.empty() && problem.step <= latest_step) continue;
          fallback.trajectory = std::move(candidate.trajectory);
          fallback.reason = no_stop + candidate.note + " (" +
                            (problem.message.empty() ? "clear" : problem.message) + ")";
          if (problem.message.empty()) break;
          latest_step = problem.step;
        }
      }
    }
    fallback.load = result.load;
    fallback.sampler_status = result.sampler_status;
    fallback.ompl_status = result.ompl_status;
    fallback.progress_m =
        reference_path.empty() ? 0.0 : ProgressAlong(reference_path, fallback.trajectory);
    finish(&fallback);
    return fallback;
  };

  try {
    reference_path = PlanningReferencePath(scene);
    // The reserves are at most 40 % (refinement) and 10 % (verification) of the deadline, so a
    // short deadline shrinks them instead of leaving the sampler nothing.
    const double refinement_reserve_ms =
        options.refiner == "none" ? 0.0
                                  : std::min(options.refinement_reserve_ms, 0.4 * options.deadline_ms);
    const double verification_reserve_ms =
        std::min(options.verification_reserve_ms, 0.1 * options.deadline_ms);
    // The world must leave the sampler its minimum: past that, no more hypotheses go in (a set
    // far larger than a cycle can take, e.g. 10,000 agents), and the cycle stops instead.
    const Clock::time_point world_start = Clock::now();
    const Clock::time_point world_stop =
        cycle_start + std::chrono::microseconds(static_cast<std::int64_t>(
                          1e3 * std::max(0.0, options.deadline_ms - refinement_reserve_ms -
                                                  options.min_sampling_ms)));
    std::size_t built = 0;
    world = BuildCollisionWorldUntil(scene, set, options.world, world_stop, &built);
    result.load.world_build_ms = MillisecondsSince(world_start);
    if (built < set.hypotheses.size())
      return fall_back("deadline: the collision world took " +
                       std::to_string(result.load.world_build_ms) + " ms and was cut after " +
                       std::to_string(built) + " of " + std::to_string(set.hypotheses.size()) +
                       " hypotheses; the stop is checked against those only");

    SamplerOptions sampler = options.sampler;
    sampler.forbid_weight_threshold = options.forbid_weight_threshold;
    sampler.reference_speed_mps = ReferenceSpeed(scene, start.position(), options);
    sampler.ego_length_m = ego_now.length;
    sampler.ego_width_m = ego_now.width;
    const double sampling_budget_ms =
        options.deadline_ms - MillisecondsSince(cycle_start) - refinement_reserve_ms;
    if (sampling_budget_ms < options.min_sampling_ms)
      return fall_back("deadline: " + std::to_string(sampling_budget_ms) +
                       " ms left for sampling after the world build");
    sampler.deadline_ms = sampling_budget_ms;

    const SamplerResult sampled = SampleTrajectory(start, reference_path, world, sampler);
    result.load.sampling_ms = sampled.sampling_ms;
    result.sampler_status = SamplerStatusName(sampled.status);
    result.ompl_status = sampled.ompl_status;
    if (sampled.status != SamplerStatus::kExactSolution &&
        sampled.status != SamplerStatus::kApproximateSolution)
      return fall_back(std::string("sampler: ") + SamplerStatusName(sampled.status));
    const std::string sampler_issue =
        VerifyTrajectory(sampled.trajectory, world, limits, ego_now.length, ego_now.width,
                         options.forbid_weight_threshold);
    if (!sampler_issue.empty())
      return fall_back("sampler trajectory failed verification: " + sampler_issue);

    result.status = PlanStatus::kOk;
    result.trajectory = sampled.trajectory;
    result.cost = -sampled.objective;
    result.cost_source = "sampler";

    // Refinement: whatever it does, the sampler's verified trajectory stays the answer unless
    // the refined one verifies too.
    const Clock::time_point refinement_start = Clock::now();
    // What is left of the deadline once the refined trajectory's verification is paid for.
    const double teardown_ms =
        1e-3 * options.teardown_reserve_us_per_object * static_cast<double>(world.size());
    const auto refinement_budget_ms = [&] {
      return options.deadline_ms - verification_reserve_ms - teardown_ms -
             MillisecondsSince(cycle_start);
    };
    if (options.refiner == "none") {
      result.refinement_status = RefinementStatusName(RefinementStatus::kSkipped);
    } else if (refinement_budget_ms() <= 0.0) {
      result.refinement_status = "skipped: deadline spent";
    } else {
      RefinementProblem problem;
      problem.start = start;
      problem.warm_start = sampled.trajectory;
      problem.limits = limits;
      problem.ego_length_m = ego_now.length;
      problem.ego_width_m = ego_now.width;
      problem.reference_path = reference_path;
      problem.reference_speed_mps = sampler.reference_speed_mps;
      problem.obstacles = SelectRefinementObstacles(world, sampled.trajectory, options);
      problem.edges = SelectRefinementEdges(world, sampled.trajectory, ego_now.length,
                                            ego_now.width, options);
      const std::unique_ptr<Refiner> refiner = MakeRefiner(options.refiner);
      // Pass 1 uses the obstacles near the warm start. When its trajectory is rejected because
      // it moved into an object the selection did not hold, the next pass adds the obstacles
      // near that trajectory and solves again from the same warm start.
      std::vector<std::string> rejections;
      for (int pass = 1; pass <= options.refinement_passes; ++pass) {
        if (pass > 1 && refinement_budget_ms() <= 0.0) break;
        RefinementOptions refinement = options.refinement;
        refinement.max_wall_time_s = std::min(
            refinement.max_wall_time_s, std::max(0.0, refinement_budget_ms()) / 1000.0);
        const RefinementResult refined = refiner->Refine(problem, refinement);
        result.load.refinement_iterations += refined.iterations;
        result.refinement_status = RefinementStatusName(refined.status);
        const bool converged = refined.status == RefinementStatus::kSolved ||
                               refined.status == RefinementStatus::kAcceptable ||
                               refined.status == RefinementStatus::kMaxIterations ||
                               refined.status == RefinementStatus::kTimeLimit;
        if (!converged) {
          result.reason = "refinement " + result.refinement_status + " (" + refined.message +
                          "); returned the sampler's trajectory";
          break;
        }
        const std::string issue =
            VerifyTrajectory(refined.trajectory, world, limits, ego_now.length, ego_now.width,
                             options.forbid_weight_threshold);
        if (issue.empty()) {
          result.trajectory = refined.trajectory;
          result.cost = refined.cost;
          result.cost_source = "refinement";
          result.reason.clear();
          break;
        }
        rejections.push_back(issue);
        result.reason = "refined trajectory failed verification; returned the sampler's";
        // The obstacles near the rejected trajectory that pass 1 did not hold.
        const std::size_t before = problem.obstacles.size();
        for (RefinementObstacle& o : SelectRefinementObstacles(world, refined.trajectory, options)) {
          const bool known = std::any_of(
              problem.obstacles.begin(), problem.obstacles.begin() + before,
              [&o](const RefinementObstacle& p) {
                return p.step == o.step && p.center == o.center && p.label == o.label;
              });
          if (!known) problem.obstacles.push_back(std::move(o));
        }
        const std::size_t edges_before = problem.edges.size();
        for (RefinementEdge& e : SelectRefinementEdges(world, refined.trajectory, ego_now.length,
                                                       ego_now.width, options)) {
          const bool known = std::any_of(
              problem.edges.begin(), problem.edges.begin() + edges_before,
              [&e](const RefinementEdge& p) {
                return p.step == e.step && p.point == e.point && p.label == e.label;
              });
          if (!known) problem.edges.push_back(std::move(e));
        }
        if (problem.obstacles.size() == before && problem.edges.size() == edges_before)
          break;  // Nothing new to hold.
      }
      for (std::size_t i = 0; i < rejections.size(); ++i)
        result.refinement_status += (i == 0 ? "; rejected: " : "; pass " + std::to_string(i + 1) +
                                                                   " rejected: ") +
                                    rejections[i];
      if (result.cost_source == "refinement" && !rejections.empty())
        result.refinement_status += "; pass " + std::to_string(rejections.size() + 1) + " verified";
    }
    result.load.refinement_ms = MillisecondsSince(refinement_start);
    result.progress_m = ProgressAlong(reference_path, result.trajectory);
    finish(&result);
    return result;
  } catch (const std::exception& e) {
    return fall_back(std::string("exception: ") + e.what());
  } catch (...) {
    return fall_back("exception: unknown");
  }
}

PlanningCycleResult RunPlanningCycle(const Scene& scene, const PlanningCycleOptions& options) {
  ValidatePlannerOptions(options.planner);
  const std::unique_ptr<HypothesisPredictor> predictor =
      MakeHypothesisPredictor(options.predictor, options.predictor_options);
  return RunPlanningCycle(scene, options, *predictor, nullptr);
}

PlanningCycleResult RunPlanningCycle(const Scene& scene, const PlanningCycleOptions& options,
                                     const HypothesisPredictor& predictor,
                                     const EgoState* start) {
  ObservationOptions observation = options.observation;
  if (!(options.occlusion_level >= 0.0 && options.occlusion_level <= 1.0))
    throw std::invalid_argument("PlanningCycleOptions.occlusion_level = " +
                                std::to_string(options.occlusion_level) + ": must be in [0, 1]");
  observation.occlusion_level = options.occlusion_level;
  ValidateObservationOptions(observation);
  ValidatePlannerOptions(options.planner);
  const EgoState start_state = start ? *start : StartState(scene, options.planner.sampler.limits);

  PlanningCycleResult cycle;
  const Clock::time_point prediction_start = Clock::now();
  std::string failure;
  try {
    cycle.observation = Observe(scene, observation, options.seed);
    cycle.hypotheses = predictor.Predict(scene, cycle.observation);
  } catch (const std::exception& e) {
    failure = std::string("prediction failed: ") + e.what();
  } catch (...) {
    failure = "prediction failed: unknown exception";
  }
  const double prediction_ms = MillisecondsSince(prediction_start);
  if (failure.empty()) {
    cycle.plan = PlanTrajectory(scene, cycle.hypotheses, options.planner, start_state);
  } else {
    // Nothing is known about the other agents: plan against an empty set and stop regardless.
    cycle.hypotheses = HypothesisSet{};
    cycle.hypotheses.predictor = options.predictor;
    cycle.hypotheses.scenario_id = scene.scenario_id();
    cycle.hypotheses.current_step = scene.current_index();
    cycle.plan = FallbackPlan(start_state, {}, options.planner, failure,
                              options.planner.fallback_deceleration_mps2, /*keep_lane=*/false);
  }
  cycle.plan.load.prediction_ms = prediction_ms;
  cycle.plan.load.total_ms += prediction_ms;
  return cycle;
}

std::string PlanResultToJson(const PlanResult& result, const PlanJsonInfo& info) {
  nlohmann::ordered_json j;
  j["scenario_id"] = info.scenario_id;
  j["predictor"] = info.predictor;
  j["refiner"] = info.refiner;
  j["deadline_ms"] = info.deadline_ms;
  j["status"] = PlanStatusName(result.status);
  j["reason"] = result.reason;
  j["sampler_status"] = result.sampler_status;
  j["ompl_status"] = result.ompl_status;
  j["refinement_status"] = result.refinement_status;
  j["cost"] = std::isfinite(result.cost) ? result.cost : 0.0;
  j["cost_source"] = result.cost_source;
  j["progress_m"] = result.progress_m;
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  const EgoTrajectory& trajectory = result.trajectory;
  for (std::size_t k = 0; k < trajectory.states.size(); ++k) {
    const EgoState& s = trajectory.states[k];
    nlohmann::ordered_json row;
    row["t"] = s.t_s;
    row["x"] = s.x_m;
    row["y"] = s.y_m;
    row["heading"] = s.heading_rad;
    row["speed"] = s.speed_mps;
    row["acceleration"] =
        k < trajectory.controls.size() ? trajectory.controls[k].acceleration_mps2 : 0.0;
    row["steering"] = s.steering_rad;
    rows.push_back(std::move(row));
  }
  j["trajectory"] = std::move(rows);
  const PlanLoad& load = result.load;
  nlohmann::ordered_json l;
  l["hypotheses"] = load.hypotheses;
  l["hidden_hypotheses"] = load.hidden_hypotheses;
  l["trajectories"] = load.trajectories;
  l["collision_objects"] = load.collision_objects;
  l["collision_checks"] = load.collision_checks;
  l["times_ms"] = {{"prediction", load.prediction_ms},
                   {"world_build", load.world_build_ms},
                   {"sampling", load.sampling_ms},
                   {"refinement", load.refinement_ms},
                   {"total", load.total_ms}};
  l["refinement_iterations"] = load.refinement_iterations;
  j["load"] = std::move(l);
  return j.dump(2) + "\n";
}

}  // namespace occplan::planners
