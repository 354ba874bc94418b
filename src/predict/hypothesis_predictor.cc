#include "occplan/predict/hypothesis_predictor.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "occplan/predict/predictor.h"

namespace occplan {
namespace {

/// Two times closer than this are the same step [s] (timestamps are sums of 0.1 s steps).
constexpr double kSameTimeS = 1e-6;

std::string FormatOption(double value) {
  std::ostringstream text;
  text << value;  // "nan", "inf", "-1", "0.02"
  return text.str();
}

void RequireWorstCase(bool ok, const char* field, double value, const char* rule) {
  if (!ok || !std::isfinite(value)) {
    throw std::invalid_argument(std::string("WorstCaseOptions.") + field + " = " +
                                FormatOption(value) + ": " + rule);
  }
}

/// Whether p lies inside one of the boxes or polygons occluding now (no agent can stand there).
bool InsideOccluder(const Observation& observation, const Vec2& p) {
  for (const OrientedBox& box : observation.current_occluder_boxes) {
    if (box.Contains(p)) return true;
  }
  for (const std::vector<Vec2>& polygon : observation.current_occluder_polygons) {
    if (PointInPolygon(p, polygon)) return true;
  }
  return false;
}

/// Where a phantom may stand: occluded now, and not inside an occluder.
bool PhantomPlace(const Observation& observation, const Vec2& p) {
  return observation.IsOccludedNow(p) && !InsideOccluder(observation, p);
}

/// A track's true pose at scene time `time_s`: the state at that step, linear interpolation
/// between two valid states around it, or else the last valid state before it (held).
struct TruePose {
  Vec2 position;
  double heading = 0.0;
};

/// The true future of `track` as one mode (probability 1) at kHypothesisStepSeconds after the
/// current step; steps where the track is invalid or beyond the scene's end hold the last valid
/// pose before them.
HypothesisMode TrueFutureMode(const Scene& scene, int track) {
  const std::vector<AgentState>& states = scene.track(track).states;
  const std::vector<double>& times = scene.timestamps_s();
  const int current = scene.current_index();
  const int num_steps = scene.num_steps();
  const double now = times[current];
  HypothesisMode mode;
  mode.probability = 1.0;
  int held = current;  // the latest valid step at or before the sample time
  int next = current;  // the first step after `held` whose time is not before the sample time
  for (int k = 1; k <= kHypothesisSteps; ++k) {
    const double t = now + k * kHypothesisStepSeconds;
    while (next < num_steps && times[next] < t - kSameTimeS) {
      if (states[next].valid) held = next;
      ++next;
    }
    TruePose pose{states[held].position(), states[held].heading};
    if (next < num_steps && states[next].valid) {
      if (std::abs(times[next] - t) <= kSameTimeS) {
        pose = {states[next].position(), states[next].heading};
      } else if (held == next - 1) {
        const double w = (t - times[held]) / (times[next] - times[held]);
        pose.position = states[held].position() * (1.0 - w) + states[next].position() * w;
        pose.heading = WrapAngle(states[held].heading +
                                 w * WrapAngle(states[next].heading - states[held].heading));
      }
    }
    mode.positions.push_back(pose.position);
    mode.headings.push_back(WrapAngle(pose.heading));
  }
  return mode;
}

/// A hypothesis with the true track's current box and its true future.
Hypothesis TrueHypothesis(const Scene& scene, int track, bool hidden) {
  const AgentState& now = scene.track(track).states[scene.current_index()];
  Hypothesis h = CertainHypothesis(scene.track(track).type, now, track, hidden);
  h.modes.push_back(TrueFutureMode(scene, track));
  return h;
}

HypothesisSet EmptySet(const std::string& predictor, const Scene& scene,
                       const Observation& observation) {
  HypothesisSet set;
  set.predictor = predictor;
  set.scenario_id = scene.scenario_id();
  set.current_step = observation.current_step;
  set.step_duration_s = kHypothesisStepSeconds;
  return set;
}

/// Observed agents, constant velocity.
HypothesisSet ObservedOnly(const std::string& predictor, const Scene& scene,
                           const Observation& observation, const HypothesisOptions& options) {
  CheckObservationOfScene(scene, observation);
  HypothesisSet set = EmptySet(predictor, scene, observation);
  for (int track : observation.observed_agents) {
    set.hypotheses.push_back(
        ObservedConstantVelocityHypothesis(scene, observation, track, options));
  }
  return set;
}

class NonePredictor : public HypothesisPredictor {
 public:
  explicit NonePredictor(const HypothesisOptions& options) : options_(options) {}
  std::string name() const override { return "none"; }
  HypothesisSet Predict(const Scene& scene, const Observation& observation) const override {
    return ObservedOnly(name(), scene, observation, options_);
  }

 private:
  HypothesisOptions options_;
};

class OraclePredictor : public HypothesisPredictor {
 public:
  std::string name() const override { return "oracle"; }
  HypothesisSet Predict(const Scene& scene, const Observation& observation) const override {
    CheckObservationOfScene(scene, observation);
    HypothesisSet set = EmptySet(name(), scene, observation);
    for (int track : observation.observed_agents) {
      set.hypotheses.push_back(TrueHypothesis(scene, track, /*hidden=*/false));
    }
    for (const HiddenAgent& hidden : observation.hidden_agents) {
      set.hypotheses.push_back(TrueHypothesis(scene, hidden.track_index, /*hidden=*/true));
    }
    return set;
  }
};

class WorstCasePredictor : public HypothesisPredictor {
 public:
  WorstCasePredictor(const HypothesisOptions& hypotheses, const WorstCaseOptions& worst_case)
      : hypotheses_(hypotheses), options_(worst_case) {}
  std::string name() const override { return "worst-case"; }

  HypothesisSet Predict(const Scene& scene, const Observation& observation) const override {
    HypothesisSet set = ObservedOnly(name(), scene, observation, hypotheses_);
    const ArcLengthPath route(
        EgoReferencePath(scene, options_.route_horizon_m + options_.route_spacing_m));
    if (route.empty() || options_.max_phantoms == 0) return set;

    // Candidate places: the occluded grid anchors, and which of them lie near a lane.
    std::vector<Vec2> anchors;
    for (const Anchor& a : observation.anchors) {
      if (a.kind == AnchorKind::kGrid && !InsideOccluder(observation, a.position)) {
        anchors.push_back(a.position);
      }
    }
    if (anchors.empty()) return set;
    std::vector<const std::vector<Vec2>*> lanes;
    for (const MapFeature& f : scene.map_features()) {
      if (f.type == MapFeatureType::kLaneCenter && !f.points.empty()) lanes.push_back(&f.points);
    }
    const auto near_lane = [&](const Vec2& p) {
      if (lanes.empty()) return true;
      for (const auto* lane : lanes) {
        if (PointPolylineDistance(p, *lane) <= options_.vehicle_lane_distance_m) return true;
      }
      return false;
    };
    std::vector<char> anchor_near_lane(anchors.size());
    for (std::size_t i = 0; i < anchors.size(); ++i) anchor_near_lane[i] = near_lane(anchors[i]);

    const double ego_s = EgoArcOnRoute(scene, route);

    const AgentType classes[3] = {AgentType::kPedestrian, AgentType::kCyclist, AgentType::kVehicle};
    const double speeds[3] = {options_.pedestrian_speed_mps, options_.cyclist_speed_mps,
                              options_.vehicle_speed_mps};
    int placed = 0;
    const int num_points =
        static_cast<int>(std::floor(options_.route_horizon_m / options_.route_spacing_m + 1e-9));
    for (int k = 0; k <= num_points && placed < options_.max_phantoms; ++k) {
      const double s = ego_s + k * options_.route_spacing_m;
      if (s > route.length() + 1e-9) break;
      const Vec2 route_point = route.PointAt(s);
      const bool route_point_occluded = PhantomPlace(observation, route_point);
      for (int c = 0; c < 3 && placed < options_.max_phantoms; ++c) {
        const bool vehicle = classes[c] == AgentType::kVehicle;
        // The nearest candidate anchor within the lateral range (ties: the first in grid order).
        int best = -1;
        double best_distance = options_.lateral_range_m;
        for (std::size_t i = 0; i < anchors.size(); ++i) {
          if (vehicle && !anchor_near_lane[i]) continue;
          const double d = Distance(anchors[i], route_point);
          if (d <= best_distance && (best < 0 || d < best_distance)) {
            best = static_cast<int>(i);
            best_distance = d;
          }
        }
        if (best < 0) continue;
        Vec2 position;
        double heading = 0.0;
        if (route_point_occluded && (!vehicle || near_lane(route_point))) {
          // The route itself is hidden here: the worst case stands on it, coming at the ego.
          position = route_point;
          heading = WrapAngle(route.HeadingAt(s) + M_PI);
        } else {
          position = BoundaryPoint(observation, route_point, anchors[best]);
          if (vehicle && !near_lane(position)) position = anchors[best];
          const Vec2 to_route = route_point - position;
          heading = to_route.SquaredNorm() > 0.0 ? std::atan2(to_route.y, to_route.x)
                                                 : WrapAngle(route.HeadingAt(s) + M_PI);
        }
        bool duplicate = false;
        for (const Hypothesis& h : set.hypotheses) {
          duplicate |= h.hidden && h.type == classes[c] &&
                       Distance(h.position, position) < options_.min_phantom_separation_m;
        }
        if (duplicate) continue;
        Hypothesis phantom;
        phantom.type = classes[c];
        phantom.existence_probability = 1.0;
        phantom.position = position;
        phantom.heading = heading;
        DefaultBoxSize(hypotheses_, phantom.type, &phantom.length_m, &phantom.width_m);
        phantom.hidden = true;
        phantom.track_index = -1;
        const Vec2 velocity{speeds[c] * std::cos(heading), speeds[c] * std::sin(heading)};
        phantom.modes.push_back(ConstantVelocityMode(position, heading, velocity, hypotheses_));
        set.hypotheses.push_back(std::move(phantom));
        ++placed;
      }
    }
    return set;
  }

 private:
  /// A point where the segment from `from` (no phantom place) to `to` (a phantom place) enters
  /// the places a phantom may stand (occluded, outside every occluder), by bisection to
  /// boundary_tolerance_m; the returned point is the phantom-place end of the final interval.
  Vec2 BoundaryPoint(const Observation& observation, const Vec2& from, const Vec2& to) const {
    const double length = Distance(from, to);
    double visible = 0.0, occluded = 1.0;
    while ((occluded - visible) * length > options_.boundary_tolerance_m) {
      const double middle = 0.5 * (visible + occluded);
      if (PhantomPlace(observation, from + (to - from) * middle)) {
        occluded = middle;
      } else {
        visible = middle;
      }
    }
    return from + (to - from) * occluded;
  }

  HypothesisOptions hypotheses_;
  WorstCaseOptions options_;
};

class LearnedHypothesisPredictor : public HypothesisPredictor {
 public:
  LearnedHypothesisPredictor(const std::string& name, const HypothesisPredictorOptions& options)
      : name_(name), options_(options) {
    if (options.checkpoint.empty()) {
      throw std::invalid_argument("predictor '" + name +
                                  "' needs a checkpoint file (the checkpoint option is empty)");
    }
    std::error_code error;
    if (!std::filesystem::is_regular_file(options.checkpoint, error)) {
      throw std::runtime_error("predictor '" + name + "': checkpoint " + options.checkpoint +
                               " does not exist or is not a file");
    }
    PredictorOptions learned;
    learned.learned.checkpoint = options.checkpoint;
    predictor_ = MakePredictor(name, learned);
  }
  std::string name() const override { return name_; }
  HypothesisSet Predict(const Scene& scene, const Observation& observation) const override {
    CheckObservationOfScene(scene, observation);
    HypothesisSet set = HypothesesFromPrediction(predictor_->Predict(scene, observation), scene,
                                                 observation, options_.hypotheses);
    AddEmergenceModes(scene, options_, &set);
    set.predictor = name_;
    return set;
  }

 private:
  std::string name_;
  HypothesisPredictorOptions options_;
  std::unique_ptr<Predictor> predictor_;
};

}  // namespace

void ValidateWorstCaseOptions(const WorstCaseOptions& o) {
  RequireWorstCase(o.route_spacing_m > 0.0, "route_spacing_m", o.route_spacing_m, "must be > 0");
  RequireWorstCase(o.route_horizon_m >= 0.0, "route_horizon_m", o.route_horizon_m, "must be >= 0");
  // Bounded so that the number of route points stays sane.
  RequireWorstCase(o.route_horizon_m / o.route_spacing_m <= 1e5, "route_spacing_m",
                   o.route_spacing_m, "is too small for route_horizon_m (over 1e5 route points)");
  RequireWorstCase(o.lateral_range_m > 0.0, "lateral_range_m", o.lateral_range_m, "must be > 0");
  RequireWorstCase(o.pedestrian_speed_mps >= 0.0, "pedestrian_speed_mps", o.pedestrian_speed_mps,
                   "must be >= 0");
  RequireWorstCase(o.cyclist_speed_mps >= 0.0, "cyclist_speed_mps", o.cyclist_speed_mps,
                   "must be >= 0");
  RequireWorstCase(o.vehicle_speed_mps >= 0.0, "vehicle_speed_mps", o.vehicle_speed_mps,
                   "must be >= 0");
  RequireWorstCase(o.vehicle_lane_distance_m >= 0.0, "vehicle_lane_distance_m",
                   o.vehicle_lane_distance_m, "must be >= 0");
  RequireWorstCase(o.min_phantom_separation_m >= 0.0, "min_phantom_separation_m",
                   o.min_phantom_separation_m, "must be >= 0");
  if (o.max_phantoms < 0) {
    throw std::invalid_argument(
        "WorstCaseOptions.max_phantoms = " + std::to_string(o.max_phantoms) + ": must be >= 0");
  }
  RequireWorstCase(o.boundary_tolerance_m > 0.0, "boundary_tolerance_m", o.boundary_tolerance_m,
                   "must be > 0");
}

std::vector<Vec2> EgoReferencePath(const Scene& scene, double length_m) {
  if (scene.goal() && !ArcLengthPath(scene.goal()->route).empty()) return scene.goal()->route;
  const std::vector<AgentState>& ego = scene.ego().states;
  std::vector<Vec2> logged;
  for (int step = scene.current_index(); step < scene.num_steps(); ++step) {
    if (ego[step].valid) logged.push_back(ego[step].position());
  }
  if (PolylineLength(logged) >= 1.0) return logged;
  const AgentState& now = ego[scene.current_index()];
  const Vec2 direction{std::cos(now.heading), std::sin(now.heading)};
  return {now.position(), now.position() + direction * std::max(length_m, 1.0)};
}

std::vector<std::string> HypothesisPredictorNames() {
  return {"none", "oracle", "worst-case", "matchinformer", "sceneinformer"};
}

std::unique_ptr<HypothesisPredictor> MakeHypothesisPredictor(
    const std::string& name, const HypothesisPredictorOptions& options) {
  ValidateHypothesisOptions(options.hypotheses);
  if (name == "none") return std::make_unique<NonePredictor>(options.hypotheses);
  if (name == "oracle") return std::make_unique<OraclePredictor>();
  if (name == "worst-case") {
    ValidateWorstCaseOptions(options.worst_case);
    return std::make_unique<WorstCasePredictor>(options.hypotheses, options.worst_case);
  }
  if (name == "matchinformer" || name == "sceneinformer") {
    return std::make_unique<LearnedHypothesisPredictor>(name, options);
  }
  std::string known;
  for (const std::string& n : HypothesisPredictorNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown hypothesis predictor '" + name + "' (known: " + known + ")");
}

namespace {

/// Arc length along `path` of the first crossing of the ray from `origin` along `direction`
/// (unit) with the path at or after arc length `from_s`: the distance along the ray to it, the
/// point and its arc length; false when the ray misses the path there.
bool RayCrossesPath(const ArcLengthPath& path, double from_s, const Vec2& origin,
                    const Vec2& direction, double* ray_distance_m, Vec2* crossing,
                    double* crossing_s) {
  const std::vector<Vec2>& points = path.points();
  double best = std::numeric_limits<double>::infinity();
  double s_start = 0.0;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    const Vec2 a = points[i], b = points[i + 1];
    const Vec2 edge = b - a;
    const double edge_length = edge.Norm();
    const double s_end = s_start + edge_length;
    if (s_end >= from_s && edge_length > 0.0) {
      // origin + t·direction = a + u·edge, t >= 0, u in [0, 1].
      const double denominator = direction.x * edge.y - direction.y * edge.x;
      if (std::abs(denominator) > 1e-12) {
        const Vec2 w = a - origin;
        const double t = (w.x * edge.y - w.y * edge.x) / denominator;
        const double u = (w.x * direction.y - w.y * direction.x) / denominator;
        if (t >= 0.0 && u >= 0.0 && u <= 1.0 && s_start + u * edge_length >= from_s &&
            t < best) {
          best = t;
          *crossing = a + edge * u;
          *crossing_s = s_start + u * edge_length;
        }
      }
    }
    s_start = s_end;
  }
  if (!std::isfinite(best)) return false;
  *ray_distance_m = best;
  return true;
}

}  // namespace

void AddEmergenceModes(const Scene& scene, const HypothesisPredictorOptions& options,
                       HypothesisSet* set) {
  const double p = options.hypotheses.emergence_probability;
  if (!(p > 0.0)) return;
  const WorstCaseOptions& speeds = options.worst_case;
  const double horizon_s = kHypothesisSteps * kHypothesisStepSeconds;
  const double top_speed = std::max({speeds.pedestrian_speed_mps, speeds.cyclist_speed_mps,
                                     speeds.vehicle_speed_mps});
  const ArcLengthPath path(EgoReferencePath(scene, top_speed * horizon_s + 50.0));
  if (path.empty()) return;
  const AgentState& ego = scene.ego().states[scene.current_index()];
  const double ego_s = EgoArcOnRoute(scene, path);
  // Where an agent can still enter the path ahead of the ego: beyond its front bumper.
  const double ahead_s = ego_s + 0.5 * ego.length;
  // 30°: the least angle between a vehicle's or cyclist's heading and the path that counts as
  // crossing it rather than moving along it.
  const double kMinCrossingAngle = M_PI / 6.0;

  const double gate_m = options.hypotheses.emergence_gate_m;
  // True when one of the model's modes of `h` enters the ego's lane ahead of its front bumper.
  const auto model_mode_enters_path = [&](const Hypothesis& h) {
    for (const HypothesisMode& mode : h.modes) {
      for (const Vec2& position : mode.positions) {
        double s = 0.0, lateral = 0.0;
        path.Project(position, &s, &lateral);
        if (s >= ahead_s && std::abs(lateral) <= gate_m) return true;
      }
    }
    return false;
  };

  for (Hypothesis& h : set->hypotheses) {
    if (!h.hidden || h.track_index >= 0) continue;
    if (gate_m > 0.0 && !model_mode_enters_path(h)) continue;
    double speed = speeds.pedestrian_speed_mps;
    Vec2 target;
    double distance = 0.0;
    if (h.type == AgentType::kVehicle || h.type == AgentType::kCyclist) {
      speed = h.type == AgentType::kVehicle ? speeds.vehicle_speed_mps : speeds.cyclist_speed_mps;
      const Vec2 direction{std::cos(h.heading), std::sin(h.heading)};
      double crossing_s = 0.0;
      if (!RayCrossesPath(path, ahead_s, h.position, direction, &distance, &target, &crossing_s))
        continue;
      // Only a crossing or turning movement cuts in: one nearly along the path is a merge,
      // which the model's own modes describe.
      const double angle = std::abs(WrapAngle(h.heading - path.HeadingAt(crossing_s)));
      if (angle < kMinCrossingAngle || angle > M_PI - kMinCrossingAngle) continue;
    } else {
      double s = 0.0, lateral = 0.0;
      path.Project(h.position, &s, &lateral);
      // Beside or behind the ego's front: it cannot step out ahead of it.
      if (s < ahead_s) continue;
      target = path.PointAt(s);
      distance = Distance(h.position, target);
    }
    if (distance > speed * horizon_s) continue;  // cannot reach the path within the horizon
    HypothesisMode emergence;
    emergence.probability = p;
    const Vec2 delta = target - h.position;
    const double heading = (h.type == AgentType::kVehicle || h.type == AgentType::kCyclist ||
                            delta.SquaredNorm() == 0.0)
                               ? h.heading
                               : std::atan2(delta.y, delta.x);
    // Straight on through the path at the top speed: the agent crosses, it does not stop on
    // the ego's path.
    const Vec2 direction{std::cos(heading), std::sin(heading)};
    for (int k = 1; k <= kHypothesisSteps; ++k) {
      emergence.positions.push_back(h.position + direction * (speed * kHypothesisStepSeconds * k));
      emergence.headings.push_back(heading);
    }
    for (HypothesisMode& mode : h.modes) mode.probability *= 1.0 - p;
    h.modes.insert(h.modes.begin(), std::move(emergence));  // most likely first
  }
}

}  // namespace occplan
