#include "occplan/predict/hypotheses.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <utility>

#include "occplan/model/batch.h"

namespace occplan {

static_assert(kHypothesisSteps == model::kFutureSteps,
              "hypothesis modes and the learned models' trajectories must have the same length");

namespace {

using Json = nlohmann::json;

/// A double as text for error messages: shortest round-trip form, "nan" / "inf" spelled out.
std::string FormatNumber(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  return Json(value).dump();
}

[[noreturn]] void Fail(const std::string& source, const std::string& path, const std::string& value,
                       const std::string& rule) {
  throw std::invalid_argument(source + ": " + path + " = " + value + " " + rule);
}

void RequireFinite(const std::string& source, const std::string& path, double value) {
  if (!std::isfinite(value)) Fail(source, path, FormatNumber(value), "is not finite");
}

void RequireProbability(const std::string& source, const std::string& path, double value) {
  RequireFinite(source, path, value);
  if (value < 0.0 || value > 1.0) Fail(source, path, FormatNumber(value), "is outside [0, 1]");
}

void RequirePositive(const std::string& source, const std::string& path, double value) {
  RequireFinite(source, path, value);
  if (!(value > 0.0)) Fail(source, path, FormatNumber(value), "must be > 0");
}

void RequireOption(bool ok, const char* field, double value, const char* rule) {
  if (!ok || !std::isfinite(value)) {
    throw std::invalid_argument(std::string("HypothesisOptions.") + field + " = " +
                                FormatNumber(value) + ": " + rule);
  }
}

/// Keeps the modes at or above the floor (the most likely always), most likely first, and
/// renormalises them to sum to 1.
std::vector<HypothesisMode> ApplyFloor(std::vector<HypothesisMode> modes, double floor) {
  std::stable_sort(modes.begin(), modes.end(),
                   [](const HypothesisMode& a, const HypothesisMode& b) {
                     return a.probability > b.probability;
                   });
  std::vector<HypothesisMode> kept;
  for (std::size_t m = 0; m < modes.size(); ++m) {
    if (m == 0 || modes[m].probability >= floor) kept.push_back(std::move(modes[m]));
  }
  double total = 0.0;
  for (const HypothesisMode& m : kept) total += m.probability;
  if (total > 0.0) {
    for (HypothesisMode& m : kept) m.probability /= total;
  } else if (!kept.empty()) {
    // Every probability zero (a degenerate model output): the single kept mode is certain.
    kept.front().probability = 1.0;
  }
  return kept;
}

/// A PredictedMode as a HypothesisMode starting from (start, start_heading).
HypothesisMode ModeFromPrediction(const PredictedMode& predicted, const Vec2& start,
                                  double start_heading, const HypothesisOptions& options,
                                  const std::string& where, double max_curvature_per_m) {
  if (static_cast<int>(predicted.points.size()) != kHypothesisSteps) {
    throw std::invalid_argument(where + " has " + std::to_string(predicted.points.size()) +
                                " trajectory points, expected " + std::to_string(kHypothesisSteps));
  }
  HypothesisMode mode;
  mode.probability = predicted.probability;
  mode.positions = predicted.points;
  mode.headings = HeadingsFromDisplacements(start, start_heading, mode.positions,
                                            options.min_heading_displacement_m,
                                            max_curvature_per_m);
  return mode;
}

/// The modes of `anchor` from (start, start_heading); boxes turn at most max_curvature_per_m
/// per metre moved (infinite: they face their motion).
std::vector<HypothesisMode> ModesFromPrediction(
    const AnchorPrediction& anchor, const Vec2& start, double start_heading,
    const HypothesisOptions& options, const std::string& where,
    double max_curvature_per_m = std::numeric_limits<double>::infinity()) {
  std::vector<HypothesisMode> modes;
  for (std::size_t m = 0; m < anchor.modes.size(); ++m) {
    modes.push_back(ModeFromPrediction(anchor.modes[m], start, start_heading, options,
                                       where + " mode " + std::to_string(m), max_curvature_per_m));
  }
  return ApplyFloor(std::move(modes), options.mode_probability_floor);
}

}  // namespace

int HypothesisSet::HiddenCount() const {
  return static_cast<int>(std::count_if(hypotheses.begin(), hypotheses.end(),
                                        [](const Hypothesis& h) { return h.hidden; }));
}

int HypothesisSet::TrajectoryCount() const {
  int total = 0;
  for (const Hypothesis& h : hypotheses) total += static_cast<int>(h.modes.size());
  return total;
}

void ValidateHypothesisOptions(const HypothesisOptions& o) {
  RequireOption(o.existence_threshold >= 0.0 && o.existence_threshold <= 1.0, "existence_threshold",
                o.existence_threshold, "must be in [0, 1]");
  RequireOption(o.mode_probability_floor >= 0.0 && o.mode_probability_floor < 1.0,
                "mode_probability_floor", o.mode_probability_floor, "must be in [0, 1)");
  RequireOption(o.observed_constant_velocity_probability >= 0.0 &&
                    o.observed_constant_velocity_probability < 1.0,
                "observed_constant_velocity_probability", o.observed_constant_velocity_probability,
                "must be in [0, 1)");
  RequireOption(o.observed_max_acceleration_mps2 > 0.0, "observed_max_acceleration_mps2",
                o.observed_max_acceleration_mps2, "must be > 0 and finite");
  RequireOption(o.observed_vehicle_max_curvature_per_m > 0.0,
                "observed_vehicle_max_curvature_per_m", o.observed_vehicle_max_curvature_per_m,
                "must be > 0 and finite");
  RequireOption(o.emergence_probability >= 0.0 && o.emergence_probability < 1.0,
                "emergence_probability", o.emergence_probability, "must be in [0, 1)");
  RequireOption(o.emergence_gate_m >= 0.0 && std::isfinite(o.emergence_gate_m), "emergence_gate_m",
                o.emergence_gate_m, "must be finite and >= 0");
  RequireOption(o.min_heading_displacement_m >= 0.0, "min_heading_displacement_m",
                o.min_heading_displacement_m, "must be >= 0");
  const std::pair<const char*, double> sizes[] = {
      {"vehicle_length_m", o.vehicle_length_m},       {"vehicle_width_m", o.vehicle_width_m},
      {"pedestrian_length_m", o.pedestrian_length_m}, {"pedestrian_width_m", o.pedestrian_width_m},
      {"cyclist_length_m", o.cyclist_length_m},       {"cyclist_width_m", o.cyclist_width_m},
      {"other_length_m", o.other_length_m},           {"other_width_m", o.other_width_m}};
  for (const auto& [field, value] : sizes) RequireOption(value > 0.0, field, value, "must be > 0");
  const int type = static_cast<int>(o.class_without_class_head);
  if (type < 1 || type > 4) {
    throw std::invalid_argument("HypothesisOptions.class_without_class_head = " +
                                std::to_string(type) + " is not an agent type");
  }
}

void DefaultBoxSize(const HypothesisOptions& options, AgentType type, double* length_m,
                    double* width_m) {
  switch (type) {
    case AgentType::kVehicle:
      *length_m = options.vehicle_length_m;
      *width_m = options.vehicle_width_m;
      return;
    case AgentType::kPedestrian:
      *length_m = options.pedestrian_length_m;
      *width_m = options.pedestrian_width_m;
      return;
    case AgentType::kCyclist:
      *length_m = options.cyclist_length_m;
      *width_m = options.cyclist_width_m;
      return;
    case AgentType::kOther:
      break;
  }
  *length_m = options.other_length_m;
  *width_m = options.other_width_m;
}

std::vector<double> HeadingsFromDisplacements(const Vec2& start, double start_heading,
                                              const std::vector<Vec2>& positions,
                                              double min_displacement_m,
                                              double max_curvature_per_m) {
  std::vector<double> headings;
  headings.reserve(positions.size());
  // The heading turns only once the mode has moved min_displacement_m from where it last
  // turned: a predicted standstill jitters by centimetres per step in random directions, and
  // a vehicle box turned by that jitter would reach into the next lane.
  Vec2 last_turn = start;
  double heading = WrapAngle(start_heading);
  for (const Vec2& p : positions) {
    const Vec2 moved = p - last_turn;
    const double distance = moved.Norm();
    if (distance >= min_displacement_m && moved.SquaredNorm() > 0.0) {
      const double turn = WrapAngle(std::atan2(moved.y, moved.x) - heading);
      const double most = max_curvature_per_m * distance;  // +inf when unbounded
      heading = WrapAngle(heading + std::clamp(turn, -most, most));
      last_turn = p;
    }
    headings.push_back(heading);
  }
  return headings;
}

HypothesisMode ConstantVelocityMode(const Vec2& position, double heading, const Vec2& velocity,
                                    const HypothesisOptions& options) {
  HypothesisMode mode;
  mode.probability = 1.0;
  mode.positions.reserve(kHypothesisSteps);
  for (int k = 1; k <= kHypothesisSteps; ++k) {
    mode.positions.push_back(position + velocity * (k * kHypothesisStepSeconds));
  }
  mode.headings = HeadingsFromDisplacements(position, heading, mode.positions,
                                            options.min_heading_displacement_m);
  return mode;
}

void CheckObservationOfScene(const Scene& scene, const Observation& observation) {
  if (observation.observed_tracks.size() != scene.tracks().size()) {
    throw std::invalid_argument("observation of " +
                                std::to_string(observation.observed_tracks.size()) +
                                " tracks does not belong to scene '" + scene.scenario_id() +
                                "' of " + std::to_string(scene.tracks().size()) + " tracks");
  }
  if (observation.current_step != scene.current_index() || observation.first_step < 0 ||
      observation.first_step > observation.current_step) {
    throw std::invalid_argument("observation at step " + std::to_string(observation.current_step) +
                                " (history from step " + std::to_string(observation.first_step) +
                                ") does not belong to scene '" + scene.scenario_id() +
                                "' whose current step is " + std::to_string(scene.current_index()));
  }
  const int num_tracks = static_cast<int>(scene.tracks().size());
  for (int i : observation.observed_agents) {
    if (i < 0 || i >= num_tracks) {
      throw std::invalid_argument("observation lists observed track " + std::to_string(i) +
                                  ", outside the scene's " + std::to_string(num_tracks) +
                                  " tracks");
    }
  }
  for (const HiddenAgent& h : observation.hidden_agents) {
    if (h.track_index < 0 || h.track_index >= num_tracks) {
      throw std::invalid_argument("observation lists hidden track " +
                                  std::to_string(h.track_index) + ", outside the scene's " +
                                  std::to_string(num_tracks) + " tracks");
    }
  }
}

Vec2 ObservedVelocity(const Scene& scene, const Observation& observation, int track_index) {
  const std::vector<AgentState>& states = observation.observed_tracks.at(track_index).states;
  int last = -1, before = -1;
  for (int h = static_cast<int>(states.size()) - 1; h >= 0; --h) {
    if (!states[h].valid) continue;
    if (last < 0) {
      last = h;
    } else {
      before = h;
      break;
    }
  }
  if (last < 0) return {};
  const AgentState& now = states[last];
  if (now.vx != 0.0 || now.vy != 0.0) return {now.vx, now.vy};
  if (before < 0) return {};
  const double dt = scene.timestamps_s()[observation.first_step + last] -
                    scene.timestamps_s()[observation.first_step + before];
  if (!(dt > 0.0)) return {};
  return (now.position() - states[before].position()) * (1.0 / dt);
}

Hypothesis CertainHypothesis(AgentType type, const AgentState& state, int track_index,
                             bool hidden) {
  Hypothesis h;
  h.type = type;
  h.existence_probability = 1.0;
  h.position = state.position();
  h.heading = state.heading;
  h.length_m = state.length;
  h.width_m = state.width;
  h.hidden = hidden;
  h.track_index = track_index;
  return h;
}

Hypothesis ObservedConstantVelocityHypothesis(const Scene& scene, const Observation& observation,
                                              int track_index, const HypothesisOptions& options) {
  const Track& observed = observation.observed_tracks.at(track_index);
  if (observed.states.empty() || !observed.states.back().valid) {
    throw std::invalid_argument("track " + std::to_string(track_index) +
                                " is not observed at the current step");
  }
  const AgentState& now = observed.states.back();
  Hypothesis h = CertainHypothesis(scene.track(track_index).type, now, track_index, false);
  h.modes.push_back(ConstantVelocityMode(
      h.position, h.heading, ObservedVelocity(scene, observation, track_index), options));
  return h;
}

void ClipToReach(const std::vector<Vec2>& constant_velocity, double max_acceleration_mps2,
                 PredictedMode* mode) {
  const std::size_t n = std::min(constant_velocity.size(), mode->points.size());
  for (std::size_t k = 0; k < n; ++k) {
    const double t = kHypothesisStepSeconds * static_cast<double>(k + 1);
    const double reach = 0.5 * max_acceleration_mps2 * t * t;
    const Vec2 away = mode->points[k] - constant_velocity[k];
    const double distance = away.Norm();
    if (distance > reach) mode->points[k] = constant_velocity[k] + away * (reach / distance);
  }
}

HypothesisSet HypothesesFromPrediction(const Prediction& prediction, const Scene& scene,
                                       const Observation& observation,
                                       const HypothesisOptions& options) {
  ValidateHypothesisOptions(options);
  CheckObservationOfScene(scene, observation);
  if (prediction.scenario_id != scene.scenario_id() ||
      prediction.current_step != observation.current_step) {
    throw std::invalid_argument("prediction of scene '" + prediction.scenario_id + "' at step " +
                                std::to_string(prediction.current_step) +
                                " does not belong to scene '" + scene.scenario_id() +
                                "' observed at step " + std::to_string(observation.current_step));
  }
  const int num_tracks = static_cast<int>(scene.tracks().size());

  HypothesisSet set;
  set.predictor = prediction.model;
  set.scenario_id = scene.scenario_id();
  set.current_step = observation.current_step;
  set.step_duration_s = kHypothesisStepSeconds;

  // Observed agents, each from its own anchor when the model was queried there.
  std::vector<int> anchor_of_track(num_tracks, -1);
  for (int n = 0; n < static_cast<int>(prediction.anchors.size()); ++n) {
    const AnchorPrediction& a = prediction.anchors[n];
    if (a.is_grid) continue;
    if (a.track_index < 0 || a.track_index >= num_tracks) {
      throw std::invalid_argument("prediction anchor " + std::to_string(n) + " names track " +
                                  std::to_string(a.track_index) + ", outside the scene's " +
                                  std::to_string(num_tracks) + " tracks");
    }
    if (anchor_of_track[a.track_index] < 0) anchor_of_track[a.track_index] = n;
  }
  for (int track : observation.observed_agents) {
    Hypothesis h = ObservedConstantVelocityHypothesis(scene, observation, track, options);
    const int n = anchor_of_track[track];
    if (n >= 0 && !prediction.anchors[n].modes.empty()) {
      AnchorPrediction reachable = prediction.anchors[n];
      for (PredictedMode& mode : reachable.modes)
        ClipToReach(h.modes.front().positions, options.observed_max_acceleration_mps2, &mode);
      std::vector<HypothesisMode> modes = ModesFromPrediction(
          reachable, h.position, h.heading, options, "prediction anchor " + std::to_string(n),
          h.type == AgentType::kVehicle ? options.observed_vehicle_max_curvature_per_m
                                        : std::numeric_limits<double>::infinity());
      const double p = options.observed_constant_velocity_probability;
      if (p > 0.0) {
        // Beside the model's modes: the constant-velocity mode h already holds.
        for (HypothesisMode& m : modes) m.probability *= 1.0 - p;
        HypothesisMode kinematic = h.modes.front();
        kinematic.probability = p;
        modes.push_back(std::move(kinematic));
        std::stable_sort(modes.begin(), modes.end(),
                         [](const HypothesisMode& a, const HypothesisMode& b) {
                           return a.probability > b.probability;
                         });
      }
      h.modes = std::move(modes);
    }
    set.hypotheses.push_back(std::move(h));
  }

  // Where the observed agents stand now: a hidden agent cannot stand inside one of them.
  std::vector<OrientedBox> observed_boxes;
  if (options.drop_hidden_inside_observed) {
    for (int track : observation.observed_agents)
      observed_boxes.push_back(observation.observed_tracks[track].states.back().box());
  }

  // Occupied grid anchors, most probable first.
  for (int n : prediction.Positives(options.existence_threshold)) {
    const AnchorPrediction& a = prediction.anchors[n];
    if (!a.is_grid) continue;
    const Vec2 centre = a.has_pose ? a.position : a.anchor;
    if (std::any_of(observed_boxes.begin(), observed_boxes.end(),
                    [&](const OrientedBox& box) { return box.Contains(centre); }))
      continue;
    const std::string where = "prediction anchor " + std::to_string(n);
    if (a.modes.empty()) throw std::invalid_argument(where + " has no trajectory modes");
    Hypothesis h;
    h.existence_probability = std::clamp(a.occupancy, 0.0, 1.0);
    h.hidden = true;
    h.track_index = -1;
    if (a.class_given_occupied) {
      const std::array<double, 3>& p = *a.class_given_occupied;
      const int best = static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
      const AgentType by_index[3] = {AgentType::kVehicle, AgentType::kPedestrian,
                                     AgentType::kCyclist};
      h.type = by_index[best];
    } else {
      h.type = options.class_without_class_head;
    }
    DefaultBoxSize(options, h.type, &h.length_m, &h.width_m);
    h.position = centre;
    if (a.has_pose) {
      h.heading = WrapAngle(a.heading);
    } else {
      // The direction of the most likely mode's first real move (modes are most likely first
      // in a Prediction; pick the maximum anyway in case a hand-built one is not sorted).
      const auto likeliest = std::max_element(a.modes.begin(), a.modes.end(),
                                              [](const PredictedMode& x, const PredictedMode& y) {
                                                return x.probability < y.probability;
                                              });
      h.heading = 0.0;
      for (const Vec2& p : likeliest->points) {
        const Vec2 d = p - a.anchor;
        if (d.Norm() >= options.min_heading_displacement_m && d.SquaredNorm() > 0.0) {
          h.heading = std::atan2(d.y, d.x);
          break;
        }
      }
    }
    h.modes = ModesFromPrediction(a, h.position, h.heading, options, where);
    set.hypotheses.push_back(std::move(h));
  }
  return set;
}

// ---------------------------------------------------------------- validation

void ValidateHypothesisSet(const HypothesisSet& set, const std::string& source) {
  if (set.current_step < 0) {
    Fail(source, "current_step", std::to_string(set.current_step), "must be >= 0");
  }
  RequirePositive(source, "step_duration_s", set.step_duration_s);
  for (std::size_t i = 0; i < set.hypotheses.size(); ++i) {
    const Hypothesis& h = set.hypotheses[i];
    const std::string path = "hypotheses[" + std::to_string(i) + "]";
    const int type = static_cast<int>(h.type);
    if (type < 1 || type > 4) Fail(source, path + ".type", std::to_string(type), "is not a type");
    RequireProbability(source, path + ".existence_probability", h.existence_probability);
    RequireFinite(source, path + ".position[0]", h.position.x);
    RequireFinite(source, path + ".position[1]", h.position.y);
    RequireFinite(source, path + ".heading", h.heading);
    RequirePositive(source, path + ".length_m", h.length_m);
    RequirePositive(source, path + ".width_m", h.width_m);
    if (h.track_index < -1) {
      Fail(source, path + ".track_index", std::to_string(h.track_index), "must be >= -1");
    }
    if (h.modes.empty()) Fail(source, path + ".modes", "[]", "must hold at least one mode");
    double total = 0.0;
    for (std::size_t m = 0; m < h.modes.size(); ++m) {
      const HypothesisMode& mode = h.modes[m];
      const std::string mode_path = path + ".modes[" + std::to_string(m) + "]";
      RequireProbability(source, mode_path + ".probability", mode.probability);
      total += mode.probability;
      if (static_cast<int>(mode.positions.size()) != kHypothesisSteps) {
        Fail(source, mode_path + ".positions",
             "(" + std::to_string(mode.positions.size()) + " points)",
             "must hold " + std::to_string(kHypothesisSteps) + " points");
      }
      if (static_cast<int>(mode.headings.size()) != kHypothesisSteps) {
        Fail(source, mode_path + ".headings",
             "(" + std::to_string(mode.headings.size()) + " values)",
             "must hold " + std::to_string(kHypothesisSteps) + " values");
      }
      for (int k = 0; k < kHypothesisSteps; ++k) {
        // The field's path is built only for a value that fails: building it for every value
        // cost ~10 µs per hypothesis, 0.1 s for a set of 10,000.
        if (std::isfinite(mode.positions[k].x) && std::isfinite(mode.positions[k].y) &&
            std::isfinite(mode.headings[k]))
          continue;
        const std::string at = "[" + std::to_string(k) + "]";
        RequireFinite(source, mode_path + ".positions" + at + "[0]", mode.positions[k].x);
        RequireFinite(source, mode_path + ".positions" + at + "[1]", mode.positions[k].y);
        RequireFinite(source, mode_path + ".headings" + at, mode.headings[k]);
      }
    }
    if (std::abs(total - 1.0) > 1e-6) {
      Fail(source, path + ".modes", "(probabilities summing to " + FormatNumber(total) + ")",
           "must sum to 1");
    }
  }
}

// ---------------------------------------------------------------- JSON

namespace {

Json Point(const Vec2& p) {
  return Json::array({p.x, p.y});
}

/// Reads one JSON document into a HypothesisSet, naming the path of anything wrong.
class JsonReader {
 public:
  explicit JsonReader(std::string source) : source_(std::move(source)) {}

  HypothesisSet Read(const Json& root) {
    RequireKeys(root, "(root)", "",
                {"format", "version", "predictor", "scenario_id", "current_step", "step_duration_s",
                 "frame", "hypotheses"});
    if (String(Field(root, "format"), "format") != "occplan-hypotheses") {
      Fail(source_, "format", Field(root, "format").dump(), "is not \"occplan-hypotheses\"");
    }
    if (Int(Field(root, "version"), "version") != 1) {
      Fail(source_, "version", Field(root, "version").dump(), "is not a known version (1)");
    }
    if (String(Field(root, "frame"), "frame") != "scene") {
      Fail(source_, "frame", Field(root, "frame").dump(), "is not \"scene\"");
    }
    HypothesisSet set;
    set.predictor = String(Field(root, "predictor"), "predictor");
    set.scenario_id = String(Field(root, "scenario_id"), "scenario_id");
    set.current_step = Int(Field(root, "current_step"), "current_step");
    set.step_duration_s = Number(Field(root, "step_duration_s"), "step_duration_s");
    const Json& hypotheses = Array(Field(root, "hypotheses"), "hypotheses");
    for (std::size_t i = 0; i < hypotheses.size(); ++i) {
      set.hypotheses.push_back(
          ReadHypothesis(hypotheses[i], "hypotheses[" + std::to_string(i) + "]"));
    }
    return set;
  }

 private:
  Hypothesis ReadHypothesis(const Json& j, const std::string& path) {
    RequireKeys(j, path, path + ".",
                {"type", "existence_probability", "position", "heading", "length_m", "width_m",
                 "hidden", "track_index", "modes"});
    Hypothesis h;
    const std::string type = String(Field(j, "type"), path + ".type");
    try {
      h.type = ParseAgentType(type);
    } catch (const std::invalid_argument&) {
      Fail(source_, path + ".type", Field(j, "type").dump(),
           "is not an agent type (vehicle, pedestrian, cyclist, other)");
    }
    h.existence_probability =
        Number(Field(j, "existence_probability"), path + ".existence_probability");
    h.position = ReadPoint(Field(j, "position"), path + ".position");
    h.heading = Number(Field(j, "heading"), path + ".heading");
    h.length_m = Number(Field(j, "length_m"), path + ".length_m");
    h.width_m = Number(Field(j, "width_m"), path + ".width_m");
    const Json& hidden = Field(j, "hidden");
    if (!hidden.is_boolean()) Fail(source_, path + ".hidden", hidden.dump(), "is not a boolean");
    h.hidden = hidden.get<bool>();
    h.track_index = Int(Field(j, "track_index"), path + ".track_index");
    const Json& modes = Array(Field(j, "modes"), path + ".modes");
    for (std::size_t m = 0; m < modes.size(); ++m) {
      const std::string mode_path = path + ".modes[" + std::to_string(m) + "]";
      const Json& mj = modes[m];
      RequireKeys(mj, mode_path, mode_path + ".", {"probability", "positions", "headings"});
      HypothesisMode mode;
      mode.probability = Number(Field(mj, "probability"), mode_path + ".probability");
      const Json& positions = Array(Field(mj, "positions"), mode_path + ".positions");
      for (std::size_t k = 0; k < positions.size(); ++k) {
        mode.positions.push_back(
            ReadPoint(positions[k], mode_path + ".positions[" + std::to_string(k) + "]"));
      }
      const Json& headings = Array(Field(mj, "headings"), mode_path + ".headings");
      for (std::size_t k = 0; k < headings.size(); ++k) {
        mode.headings.push_back(
            Number(headings[k], mode_path + ".headings[" + std::to_string(k) + "]"));
      }
      h.modes.push_back(std::move(mode));
    }
    return h;
  }

  /// `object` must be a JSON object with exactly the fields `known` (all required).
  void RequireKeys(const Json& object, const std::string& path, const std::string& prefix,
                   std::initializer_list<const char*> known) {
    if (!object.is_object()) Fail(source_, path, Abbreviated(object), "is not an object");
    for (const auto& item : object.items()) {
      if (std::none_of(known.begin(), known.end(),
                       [&](const char* k) { return item.key() == k; })) {
        Fail(source_, prefix + item.key(), Abbreviated(item.value()), "is not a known field");
      }
    }
    for (const char* key : known) {
      if (!object.contains(key)) {
        throw std::invalid_argument(source_ + ": " + prefix + key + " is missing");
      }
    }
  }

  /// A field whose presence RequireKeys has checked.
  static const Json& Field(const Json& object, const char* key) { return object.at(key); }

  double Number(const Json& v, const std::string& path) {
    if (!v.is_number()) Fail(source_, path, Abbreviated(v), "is not a number");
    const double value = v.get<double>();
    RequireFinite(source_, path, value);
    return value;
  }

  int Int(const Json& v, const std::string& path) {
    if (!v.is_number_integer()) Fail(source_, path, Abbreviated(v), "is not an integer");
    if (v.is_number_unsigned()) {
      const auto value = v.get<std::uint64_t>();
      if (value > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
        Fail(source_, path, v.dump(), "is out of the integer range");
      }
      return static_cast<int>(value);
    }
    const auto value = v.get<std::int64_t>();
    if (value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max()) {
      Fail(source_, path, v.dump(), "is out of the integer range");
    }
    return static_cast<int>(value);
  }

  std::string String(const Json& v, const std::string& path) {
    if (!v.is_string()) Fail(source_, path, Abbreviated(v), "is not a string");
    return v.get<std::string>();
  }

  const Json& Array(const Json& v, const std::string& path) {
    if (!v.is_array()) Fail(source_, path, Abbreviated(v), "is not an array");
    return v;
  }

  Vec2 ReadPoint(const Json& v, const std::string& path) {
    if (!v.is_array() || v.size() != 2) {
      Fail(source_, path, Abbreviated(v), "is not a point [x, y]");
    }
    return {Number(v[0], path + "[0]"), Number(v[1], path + "[1]")};
  }

  /// A value's JSON text, shortened so that an error stays one readable line.
  static std::string Abbreviated(const Json& v) {
    std::string text = v.dump();
    if (text.size() > 60) text = text.substr(0, 57) + "...";
    return text;
  }

  std::string source_;
};

}  // namespace

std::string HypothesisSetToJson(const HypothesisSet& set) {
  ValidateHypothesisSet(set, "hypothesis set '" + set.scenario_id + "'");
  Json hypotheses = Json::array();
  for (const Hypothesis& h : set.hypotheses) {
    Json modes = Json::array();
    for (const HypothesisMode& m : h.modes) {
      Json positions = Json::array();
      for (const Vec2& p : m.positions) positions.push_back(Point(p));
      modes.push_back(
          {{"probability", m.probability}, {"positions", positions}, {"headings", m.headings}});
    }
    Json j;
    j["type"] = AgentTypeName(h.type);
    j["existence_probability"] = h.existence_probability;
    j["position"] = Point(h.position);
    j["heading"] = h.heading;
    j["length_m"] = h.length_m;
    j["width_m"] = h.width_m;
    j["hidden"] = h.hidden;
    j["track_index"] = h.track_index;
    j["modes"] = std::move(modes);
    hypotheses.push_back(std::move(j));
  }
  Json root;
  root["format"] = "occplan-hypotheses";
  root["version"] = 1;
  root["predictor"] = set.predictor;
  root["scenario_id"] = set.scenario_id;
  root["current_step"] = set.current_step;
  root["step_duration_s"] = set.step_duration_s;
  root["frame"] = "scene";
  root["hypotheses"] = std::move(hypotheses);
  return root.dump() + "\n";
}

HypothesisSet HypothesisSetFromJson(const std::string& text, const std::string& source_name) {
  Json root;
  try {
    root = Json::parse(text);
  } catch (const Json::exception& e) {  // parse errors, and numbers too large for a double
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    throw std::invalid_argument(source_name + ": not JSON (" + what + ")");
  }
  HypothesisSet set = JsonReader(source_name).Read(root);
  ValidateHypothesisSet(set, source_name);
  return set;
}

}  // namespace occplan
