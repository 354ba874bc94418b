// CommonRoad document -> Scene. Every rule here is written down in docs/commonroad.md.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "document.h"
#include "occplan/commonroad/commonroad.h"

namespace occplan {
namespace {

using commonroad::Document;
using commonroad::GoalState;
using commonroad::Lanelet;
using commonroad::Obstacle;
using commonroad::PlanningProblem;
using commonroad::Reporter;
using commonroad::Shape;
using commonroad::State;

/// Longest scene the converter builds, and the most states (tracks x steps) it allocates.
constexpr std::int64_t kMaxSceneSteps = 100000;
constexpr std::int64_t kMaxSceneStates = 5000000;
/// Most points a subdivided centreline may have.
constexpr double kMaxCenterlinePoints = 100000;
/// Map feature id = CommonRoad element id x kFeatureIdScale + role (docs/commonroad.md).
constexpr std::int64_t kFeatureIdScale = 1000;
constexpr int kRoleCenter = 0, kRoleLeftBound = 1, kRoleRightBound = 2, kRoleCrosswalk = 3,
              kRoleSidewalk = 4;
/// Tolerance when matching scene times to CommonRoad time steps [steps].
constexpr double kStepEpsilon = 1e-6;
/// Below this speed [m/s] a finite-difference velocity says nothing about the heading.
constexpr double kMinHeadingSpeed = 0.1;

std::string Num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

void CheckOptions(const CommonRoadOptions& o) {
  const auto fail = [](const std::string& field, double value, const std::string& rule) {
    throw std::invalid_argument("CommonRoadOptions." + field + " is " + Num(value) + " (" + rule +
                                ")");
  };
  if (o.goal_state_index < 0) fail("goal_state_index", o.goal_state_index, "must be >= 0");
  if (!(o.output_step_s >= 1e-4 && o.output_step_s <= 3600.0))
    fail("output_step_s", o.output_step_s, "must be in [1e-4, 3600] s");
  if (o.max_history_steps < 0 || o.max_history_steps > kMaxSceneSteps)
    fail("max_history_steps", o.max_history_steps, "must be in [0, 100000]");
  if (o.max_future_steps < -1 || o.max_future_steps > kMaxSceneSteps)
    fail("max_future_steps", o.max_future_steps, "must be -1 or in [0, 100000]");
  if (!(o.centerline_spacing_m == 0.0 ||
        (o.centerline_spacing_m >= 0.01 && std::isfinite(o.centerline_spacing_m))))
    fail("centerline_spacing_m", o.centerline_spacing_m, "must be 0 or finite and >= 0.01 m");
  if (!(o.ego_length_m > 0.0 && std::isfinite(o.ego_length_m)))
    fail("ego_length_m", o.ego_length_m, "must be finite and > 0");
  if (!(o.ego_width_m > 0.0 && std::isfinite(o.ego_width_m)))
    fail("ego_width_m", o.ego_width_m, "must be finite and > 0");
}

// ---- Obstacles.

/// Obstacle types that stand for fixed structures: as static obstacles they become map polygons.
bool IsStructureType(const std::string& type) {
  return type == "building" || type == "pillar" || type == "median" || type == "roadBoundary" ||
         type == "constructionZone";
}

AgentType AgentTypeOf(const Obstacle& o, const Reporter& reporter) {
  static const std::map<std::string, AgentType> kTypes = {
      {"car", AgentType::kVehicle},
      {"truck", AgentType::kVehicle},
      {"bus", AgentType::kVehicle},
      {"motorcycle", AgentType::kVehicle},
      {"priorityVehicle", AgentType::kVehicle},
      {"parkedVehicle", AgentType::kVehicle},
      {"taxi", AgentType::kVehicle},
      {"bicycle", AgentType::kCyclist},
      {"pedestrian", AgentType::kPedestrian},
      {"train", AgentType::kOther},
      {"constructionZone", AgentType::kOther},
      {"roadBoundary", AgentType::kOther},
      {"building", AgentType::kOther},
      {"pillar", AgentType::kOther},
      {"median", AgentType::kOther},
      {"unknown", AgentType::kOther},
  };
  const auto it = kTypes.find(o.type);
  if (it == kTypes.end())
    reporter.Fail(o.line, o.where, "unsupported obstacle type '" + o.type + "'");
  return it->second;
}

/// Bounding box of an obstacle's shapes in its own frame (x along its orientation).
struct LocalBox {
  Vec2 offset;  ///< Box centre relative to the obstacle's position, obstacle frame [m].
  double length = 0.0;
  double width = 0.0;
};

LocalBox LocalBoxOf(const Obstacle& o, const Reporter& reporter) {
  double min_x = INFINITY, min_y = INFINITY, max_x = -INFINITY, max_y = -INFINITY;
  const auto add = [&](const Vec2& p) {
    min_x = std::min(min_x, p.x);
    max_x = std::max(max_x, p.x);
    min_y = std::min(min_y, p.y);
    max_y = std::max(max_y, p.y);
  };
  for (const Shape& s : o.shapes) {
    if (s.kind == Shape::Kind::kCircle) {  // The square of the diameter, exactly.
      add(s.center - Vec2{s.radius, s.radius});
      add(s.center + Vec2{s.radius, s.radius});
    } else {
      for (const Vec2& p : commonroad::ShapePolygon(s)) add(p);
    }
  }
  LocalBox box;
  box.offset = {0.5 * (min_x + max_x), 0.5 * (min_y + max_y)};
  box.length = max_x - min_x;
  box.width = max_y - min_y;
  if (!(box.length > 0.0 && box.width > 0.0))
    reporter.Fail(
        o.line, o.where,
        "<shape> has no area (bounding box " + Num(box.length) + " x " + Num(box.width) + " m)");
  return box;
}

/// An obstacle's motion at one of its CommonRoad time steps, complete.
struct Sample {
  double step = 0.0;  ///< CommonRoad time step.
  Vec2 position;      ///< Obstacle reference point [m].
  double heading = 0.0;
  Vec2 velocity;  ///< [m/s], scene frame.
};

/// Completes states lacking orientation or velocity (docs/commonroad.md, "Missing values").
std::vector<Sample> SamplesOf(const Obstacle& o, double step_s) {
  const std::size_t n = o.states.size();
  std::vector<Vec2> moved(n);  // Finite-difference velocity [m/s].
  for (std::size_t i = 0; i < n && n > 1; ++i) {
    const State& a = o.states[i == 0 ? 0 : i - 1];
    const State& b = o.states[i + 1 == n ? n - 1 : i + 1];
    moved[i] = (b.position - a.position) * (1.0 / ((b.time_step - a.time_step) * step_s));
  }
  std::vector<Sample> samples(n);
  for (std::size_t i = 0; i < n; ++i) {
    const State& s = o.states[i];
    Sample& out = samples[i];
    out.step = static_cast<double>(s.time_step);
    out.position = s.position;
    if (s.orientation) {
      out.heading = WrapAngle(*s.orientation);
    } else if (moved[i].Norm() >= kMinHeadingSpeed) {
      out.heading = std::atan2(moved[i].y, moved[i].x);
    } else {
      // Standing still: the nearest state that gives an orientation, else 0.
      std::optional<double> nearest;
      std::int64_t best = 0;
      for (const State& other : o.states) {
        const std::int64_t d = std::abs(other.time_step - s.time_step);
        if (other.orientation && (!nearest || d < best)) {
          nearest = other.orientation;
          best = d;
        }
      }
      out.heading = nearest ? WrapAngle(*nearest) : 0.0;
    }
    if (s.velocity) {
      out.velocity = Vec2{std::cos(out.heading), std::sin(out.heading)} * *s.velocity;
    } else {
      out.velocity = moved[i];
    }
  }
  return samples;
}

/// The sample at CommonRoad time `u` (in steps, fractional): exact, or interpolated between two
/// consecutive time steps; nullopt outside the obstacle's time span or inside a gap.
std::optional<Sample> SampleAt(const std::vector<Sample>& samples, double u) {
  if (samples.empty() || u < samples.front().step - kStepEpsilon ||
      u > samples.back().step + kStepEpsilon)
    return std::nullopt;
  const auto it = std::lower_bound(samples.begin(), samples.end(), u - kStepEpsilon,
                                   [](const Sample& s, double t) { return s.step < t; });
  if (it == samples.end()) return std::nullopt;
  if (std::abs(it->step - u) <= kStepEpsilon) return *it;
  if (it == samples.begin()) return std::nullopt;
  const Sample& a = *(it - 1);
  const Sample& b = *it;
  if (b.step - a.step > 1.0) return std::nullopt;  // A gap in the trajectory.
  const double w = (u - a.step) / (b.step - a.step);
  Sample s;
  s.step = u;
  s.position = a.position + (b.position - a.position) * w;
  s.velocity = a.velocity + (b.velocity - a.velocity) * w;
  s.heading = WrapAngle(a.heading + WrapAngle(b.heading - a.heading) * w);
  return s;
}

AgentState ToAgentState(const Sample& s, const LocalBox& box) {
  const double c = std::cos(s.heading), sn = std::sin(s.heading);
  AgentState st;
  st.x = s.position.x + c * box.offset.x - sn * box.offset.y;
  st.y = s.position.y + sn * box.offset.x + c * box.offset.y;
  st.heading = s.heading;
  st.vx = s.velocity.x;
  st.vy = s.velocity.y;
  st.length = box.length;
  st.width = box.width;
  st.valid = true;
  return st;
}

/// A static obstacle's shapes in the scene frame.
std::vector<std::vector<Vec2>> StructurePolygons(const Obstacle& o) {
  const State& s = o.states.front();
  const double heading = s.orientation ? *s.orientation : 0.0;
  const double c = std::cos(heading), sn = std::sin(heading);
  std::vector<std::vector<Vec2>> polygons;
  for (const Shape& shape : o.shapes) {
    std::vector<Vec2> polygon = commonroad::ShapePolygon(shape);
    for (Vec2& p : polygon) p = s.position + Vec2{c * p.x - sn * p.y, sn * p.x + c * p.y};
    polygons.push_back(std::move(polygon));
  }
  return polygons;
}

// ---- Lanelets.

enum class LaneletKind { kLane, kCrosswalk, kSidewalk };

LaneletKind KindOf(const Lanelet& l) {
  if (std::find(l.types.begin(), l.types.end(), "crosswalk") != l.types.end())
    return LaneletKind::kCrosswalk;
  if (std::find(l.types.begin(), l.types.end(), "sidewalk") != l.types.end())
    return LaneletKind::kSidewalk;
  return LaneletKind::kLane;
}

/// Normalised arc-length parameter (0..1) of each vertex; by index when the polyline has no length.
std::vector<double> VertexParameters(const std::vector<Vec2>& line) {
  std::vector<double> u(line.size(), 0.0);
  for (std::size_t i = 1; i < line.size(); ++i) u[i] = u[i - 1] + Distance(line[i - 1], line[i]);
  const double total = u.back();
  for (std::size_t i = 0; i < line.size(); ++i)
    u[i] = total > 0.0 ? u[i] / total : static_cast<double>(i) / (line.size() - 1);
  u.back() = 1.0;
  return u;
}

/// The point at normalised parameter t of a polyline whose vertex parameters are `u`.
Vec2 PointAtParameter(const std::vector<Vec2>& line, const std::vector<double>& u, double t) {
  const auto it = std::lower_bound(u.begin(), u.end(), t);
  if (it == u.begin()) return line.front();
  if (it == u.end()) return line.back();
  const std::size_t j = it - u.begin();
  const double span = u[j] - u[j - 1];
  const double w = span > 0.0 ? (t - u[j - 1]) / span : 0.0;
  return line[j - 1] + (line[j] - line[j - 1]) * w;
}

std::vector<Vec2> Centerline(const Lanelet& l, double spacing_m, const Reporter& reporter) {
  std::vector<Vec2> center;
  if (l.left.size() == l.right.size()) {
    for (std::size_t i = 0; i < l.left.size(); ++i)
      center.push_back((l.left[i] + l.right[i]) * 0.5);
  } else {
    const std::vector<double> ul = VertexParameters(l.left);
    const std::vector<double> ur = VertexParameters(l.right);
    std::vector<double> t(ul);
    t.insert(t.end(), ur.begin(), ur.end());
    std::sort(t.begin(), t.end());
    t.erase(std::unique(t.begin(), t.end(), [](double a, double b) { return b - a < 1e-9; }),
            t.end());
    for (double ti : t)
      center.push_back((PointAtParameter(l.left, ul, ti) + PointAtParameter(l.right, ur, ti)) *
                       0.5);
  }
  if (spacing_m <= 0.0) return center;
  if (PolylineLength(center) / spacing_m > kMaxCenterlinePoints)
    reporter.Fail(l.line, l.where,
                  "centreline of " + Num(PolylineLength(center)) + " m would need more than " +
                      Num(kMaxCenterlinePoints) + " points at centerline_spacing_m " +
                      Num(spacing_m));
  std::vector<Vec2> dense{center.front()};
  for (std::size_t i = 1; i < center.size(); ++i) {
    const int pieces = static_cast<int>(std::ceil(Distance(center[i - 1], center[i]) / spacing_m));
    for (int k = 1; k < pieces; ++k)
      dense.push_back(center[i - 1] + (center[i] - center[i - 1]) * (double(k) / pieces));
    dense.push_back(center[i]);
  }
  return dense;
}

/// Left bound followed by the reversed right bound.
std::vector<Vec2> LaneletPolygon(const Lanelet& l) {
  std::vector<Vec2> polygon(l.left);
  polygon.insert(polygon.end(), l.right.rbegin(), l.right.rend());
  return polygon;
}

double SpeedLimitOf(const Lanelet& l, const Document& doc) {
  double limit = 0.0;
  for (std::int64_t ref : l.traffic_signs) {
    const auto it = doc.speed_limit_signs.find(ref);
    if (it != doc.speed_limit_signs.end() && (limit == 0.0 || it->second < limit))
      limit = it->second;
  }
  return limit;
}

std::vector<MapFeature> LaneletFeatures(const Document& doc, const CommonRoadOptions& options,
                                        const Reporter& reporter) {
  std::map<std::int64_t, const Lanelet*> by_id;
  for (const Lanelet& l : doc.lanelets) by_id[l.id] = &l;
  // Whether the shared bound on the side of `l` that faces `neighbour` is written by the
  // neighbour: it must be a lane that names `l` as adjacent too and have the smaller id.
  const auto written_by_neighbour = [&](const Lanelet& l, std::int64_t neighbour) {
    const auto it = by_id.find(neighbour);
    if (it == by_id.end()) return false;
    const Lanelet& n = *it->second;
    const bool reciprocal = n.adjacent_left == l.id || n.adjacent_right == l.id;
    return KindOf(n) == LaneletKind::kLane && reciprocal && n.id < l.id;
  };
  std::vector<MapFeature> features;
  const auto add = [&](const Lanelet& l, int role, MapFeatureType type, std::vector<Vec2> points,
                       double speed_limit = 0.0) {
    MapFeature f;
    f.id = l.id * kFeatureIdScale + role;
    f.type = type;
    f.points = std::move(points);
    f.speed_limit_mps = speed_limit;
    features.push_back(std::move(f));
  };
  for (const Lanelet& l : doc.lanelets) {
    switch (KindOf(l)) {
      case LaneletKind::kCrosswalk:
        add(l, kRoleCrosswalk, MapFeatureType::kCrosswalk, LaneletPolygon(l));
        continue;
      case LaneletKind::kSidewalk:
        add(l, kRoleSidewalk, MapFeatureType::kSidewalk, LaneletPolygon(l));
        continue;
      case LaneletKind::kLane:
        break;
    }
    add(l, kRoleCenter, MapFeatureType::kLaneCenter,
        Centerline(l, options.centerline_spacing_m, reporter),
        options.read_speed_limits ? SpeedLimitOf(l, doc) : 0.0);
    const auto bound = [&](const std::optional<std::int64_t>& neighbour, int role,
                           const std::vector<Vec2>& points) {
      if (!neighbour) {
        add(l, role, MapFeatureType::kRoadEdge, points);
      } else if (!written_by_neighbour(l, *neighbour)) {
        add(l, role, MapFeatureType::kRoadLine, points);
      }
    };
    bound(l.adjacent_left, kRoleLeftBound, l.left);
    bound(l.adjacent_right, kRoleRightBound, l.right);
  }
  return features;
}

// ---- Planning problem and goal.

const PlanningProblem& ChooseProblem(const Document& doc, const CommonRoadOptions& options,
                                     const Reporter& reporter) {
  if (doc.problems.empty()) reporter.Fail(0, "commonRoad", "no <planningProblem>");
  if (options.planning_problem_id < 0) return doc.problems.front();
  std::string ids;
  for (const PlanningProblem& p : doc.problems) {
    if (p.id == options.planning_problem_id) return p;
    ids += (ids.empty() ? "" : ", ") + std::to_string(p.id);
  }
  reporter.Fail(0, "",
                "no planningProblem " + std::to_string(options.planning_problem_id) +
                    " (the file has " + ids + ")");
}

PlanningGoal GoalOf(const GoalState& g, const State& initial, const Document& doc,
                    const Reporter& reporter) {
  PlanningGoal goal;
  if (g.time)
    goal.time_window_s =
        std::make_pair(g.time->start * doc.time_step_s, g.time->end * doc.time_step_s);
  if (g.orientation)
    goal.orientation_range_rad = std::make_pair(g.orientation->start, g.orientation->end);
  if (g.velocity) goal.speed_range_mps = std::make_pair(g.velocity->start, g.velocity->end);
  for (const Shape& s : g.shapes) goal.regions.push_back(commonroad::ShapePolygon(s));
  for (std::int64_t ref : g.lanelets) {
    const auto it = std::find_if(doc.lanelets.begin(), doc.lanelets.end(),
                                 [&](const Lanelet& l) { return l.id == ref; });
    if (it == doc.lanelets.end())
      reporter.Fail(g.line, g.where + ": position",
                    "lanelet " + std::to_string(ref) + " does not exist");
    goal.regions.push_back(LaneletPolygon(*it));
  }
  if (!goal.regions.empty()) {
    goal.position = commonroad::PolygonsCentroid(goal.regions);
    double radius = 0.0;
    for (const auto& region : goal.regions)
      for (const Vec2& p : region) radius = std::max(radius, Distance(goal.position, p));
    if (radius > 0.0) goal.tolerance_m = radius;
  } else if (g.point) {
    goal.position = *g.point;
  } else {
    goal.has_position_goal = false;
    goal.position = initial.position;
  }
  if (goal.speed_range_mps) {
    goal.desired_speed_mps =
        std::max(0.0, 0.5 * (goal.speed_range_mps->first + goal.speed_range_mps->second));
  } else if (std::abs(*initial.velocity) >= 1.0) {
    goal.desired_speed_mps = std::abs(*initial.velocity);
  }
  return goal;
}

std::string ScenarioId(const Document& doc, const PlanningProblem& problem,
                       const std::string& source_name) {
  std::string id = doc.benchmark_id;
  if (id.empty()) {
    id = source_name.substr(source_name.find_last_of('/') + 1);
    const auto dot = id.rfind(".xml");
    if (dot != std::string::npos && dot + 4 == id.size()) id.resize(dot);
  }
  if (doc.problems.size() > 1) id += "#" + std::to_string(problem.id);
  return id;
}

}  // namespace

Scene ParseCommonRoadXml(const std::string& xml_text, const std::string& source_name,
                         const CommonRoadOptions& options) {
  CheckOptions(options);
  const Reporter reporter(source_name, xml_text);
  const Document doc = commonroad::ReadDocument(xml_text, reporter, options.read_speed_limits);
  const PlanningProblem& problem = ChooseProblem(doc, options, reporter);
  if (options.goal_state_index >= static_cast<int>(problem.goals.size()))
    reporter.Fail(problem.line, problem.where,
                  "has " + std::to_string(problem.goals.size()) +
                      " <goalState>, goal_state_index is " +
                      std::to_string(options.goal_state_index));
  const GoalState& goal_state = problem.goals[options.goal_state_index];

  // The scene clock: step k is at CommonRoad time step s0 + (k - current) * ratio.
  const double ratio = options.output_step_s / doc.time_step_s;
  const double s0 = static_cast<double>(problem.initial.time_step);
  double first_step = s0, last_step = s0;
  for (const Obstacle& o : doc.obstacles) {
    if (o.is_static) continue;
    first_step = std::min(first_step, static_cast<double>(o.states.front().time_step));
    last_step = std::max(last_step, static_cast<double>(o.states.back().time_step));
  }
  if (goal_state.time) last_step = std::max(last_step, goal_state.time->end);
  std::int64_t history = static_cast<std::int64_t>(std::floor((s0 - first_step) / ratio + 1e-9));
  std::int64_t future = static_cast<std::int64_t>(std::floor((last_step - s0) / ratio + 1e-9));
  history = std::min<std::int64_t>(history, options.max_history_steps);
  if (options.max_future_steps >= 0)
    future = std::min<std::int64_t>(future, options.max_future_steps);
  const std::int64_t num_steps = history + 1 + future;
  if (num_steps > kMaxSceneSteps)
    reporter.Fail(0, "",
                  "the scene would have " + std::to_string(num_steps) + " steps of " +
                      Num(options.output_step_s) + " s (at most 100000; set max_future_steps)");
  if (num_steps * static_cast<std::int64_t>(doc.obstacles.size() + 1) > kMaxSceneStates)
    reporter.Fail(0, "",
                  "the scene would hold " + std::to_string(doc.obstacles.size() + 1) +
                      " tracks of " + std::to_string(num_steps) +
                      " steps (more than 5e6 states; set max_future_steps)");

  SceneData data;
  data.scenario_id = ScenarioId(doc, problem, source_name);
  data.current_index = static_cast<int>(history);
  data.sdc_index = 0;
  std::vector<double> steps(num_steps);  // CommonRoad time step of each scene step.
  for (std::int64_t k = 0; k < num_steps; ++k) {
    steps[k] = s0 + static_cast<double>(k - history) * ratio;
    data.timestamps_s.push_back(problem.initial.time_step * doc.time_step_s +
                                static_cast<double>(k - history) * options.output_step_s);
  }

  // The ego: known at its initial state only.
  Track ego;
  ego.id = problem.id;
  ego.type = AgentType::kVehicle;
  ego.states.resize(num_steps);
  {
    const State& s = problem.initial;
    AgentState& st = ego.states[data.current_index];
    st.x = s.position.x;
    st.y = s.position.y;
    st.heading = WrapAngle(*s.orientation);
    st.vx = *s.velocity * std::cos(st.heading);
    st.vy = *s.velocity * std::sin(st.heading);
    st.length = options.ego_length_m;
    st.width = options.ego_width_m;
    st.valid = true;
  }
  data.tracks.push_back(std::move(ego));

  data.map_features = LaneletFeatures(doc, options, reporter);
  std::vector<Track> static_tracks;
  for (const Obstacle& o : doc.obstacles) {
    const AgentType type = AgentTypeOf(o, reporter);
    if (o.is_static && IsStructureType(o.type)) {
      const auto polygons = StructurePolygons(o);
      if (polygons.size() > static_cast<std::size_t>(kFeatureIdScale))
        reporter.Fail(o.line, o.where, "more than 1000 shapes in one <shape>");
      for (std::size_t i = 0; i < polygons.size(); ++i) {
        MapFeature f;
        f.id = o.id * kFeatureIdScale + static_cast<std::int64_t>(i);
        f.type = MapFeatureType::kStaticObstacle;
        f.points = polygons[i];
        data.map_features.push_back(std::move(f));
      }
      continue;
    }
    const LocalBox box = LocalBoxOf(o, reporter);
    Track track;
    track.id = o.id;
    track.type = type;
    track.states.resize(num_steps);
    bool any_valid = false;
    if (o.is_static) {
      Sample s;
      s.position = o.states.front().position;
      s.heading = WrapAngle(o.states.front().orientation.value_or(0.0));
      const AgentState st = ToAgentState(s, box);
      std::fill(track.states.begin(), track.states.end(), st);
      any_valid = true;
    } else {
      const std::vector<Sample> samples = SamplesOf(o, doc.time_step_s);
      for (std::int64_t k = 0; k < num_steps; ++k) {
        if (auto s = SampleAt(samples, steps[k])) {
          track.states[k] = ToAgentState(*s, box);
          any_valid = true;
        }
      }
    }
    if (!any_valid) continue;  // Entirely outside the scene's time window.
    (o.is_static ? static_tracks : data.tracks).push_back(std::move(track));
  }
  for (Track& t : static_tracks) data.tracks.push_back(std::move(t));

  data.goal = GoalOf(goal_state, problem.initial, doc, reporter);
  try {
    return Scene(std::move(data));
  } catch (const InvalidSceneError& e) {
    reporter.Fail(0, "", std::string("the converted scene is invalid: ") + e.what());
  }
}

Scene LoadCommonRoadScene(const std::string& path, const CommonRoadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CommonRoadError(path + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw CommonRoadError(path + ": cannot read the file");
  return ParseCommonRoadXml(text.str(), path, options);
}

}  // namespace occplan
