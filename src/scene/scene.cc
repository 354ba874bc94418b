#include "occplan/scene/scene.h"

#include <cmath>
#include <sstream>
#include <unordered_set>

namespace occplan {
namespace {

struct TypeName {
  int value;
  const char* name;
};

constexpr TypeName kAgentTypeNames[] = {
    {1, "vehicle"}, {2, "pedestrian"}, {3, "cyclist"}, {4, "other"}};

constexpr TypeName kMapFeatureTypeNames[] = {
    {1, "lane"},      {2, "road_edge"},  {3, "road_line"}, {4, "crosswalk"}, {5, "obstacle"},
    {6, "stop_sign"}, {7, "speed_bump"}, {8, "driveway"},  {9, "sidewalk"},  {10, "parking_space"}};

template <std::size_t N>
const char* NameOf(const TypeName (&table)[N], int value) {
  for (const auto& t : table)
    if (t.value == value) return t.name;
  return "invalid";
}

template <std::size_t N>
int ValueOf(const TypeName (&table)[N], const std::string& name, const char* what) {
  for (const auto& t : table)
    if (name == t.name) return t.value;
  std::string known;
  for (const auto& t : table) known += std::string(known.empty() ? "" : ", ") + t.name;
  throw std::invalid_argument("unknown " + std::string(what) + " '" + name + "' (known: " + known +
                              ")");
}

[[noreturn]] void Fail(const std::string& message) {
  throw InvalidSceneError(message);
}

std::string Num(double v) {
  std::ostringstream ss;
  ss.precision(10);
  ss << v;
  return ss.str();
}

void CheckFinite(double v, const std::string& where, const char* field) {
  if (!std::isfinite(v)) Fail(where + ": " + field + " is " + Num(v) + " (must be finite)");
}

}  // namespace

const char* AgentTypeName(AgentType type) {
  return NameOf(kAgentTypeNames, static_cast<int>(type));
}
AgentType ParseAgentType(const std::string& name) {
  return static_cast<AgentType>(ValueOf(kAgentTypeNames, name, "agent type"));
}
const char* MapFeatureTypeName(MapFeatureType type) {
  return NameOf(kMapFeatureTypeNames, static_cast<int>(type));
}
MapFeatureType ParseMapFeatureType(const std::string& name) {
  return static_cast<MapFeatureType>(ValueOf(kMapFeatureTypeNames, name, "map feature type"));
}
bool IsPolygonType(MapFeatureType type) {
  switch (type) {
    case MapFeatureType::kCrosswalk:
    case MapFeatureType::kStaticObstacle:
    case MapFeatureType::kSpeedBump:
    case MapFeatureType::kDriveway:
    case MapFeatureType::kSidewalk:
    case MapFeatureType::kParkingSpace:
      return true;
    default:
      return false;
  }
}

bool AgentState::operator==(const AgentState& o) const {
  return x == o.x && y == o.y && heading == o.heading && vx == o.vx && vy == o.vy &&
         length == o.length && width == o.width && valid == o.valid;
}
bool Track::operator==(const Track& o) const {
  return id == o.id && type == o.type && states == o.states;
}
bool MapFeature::operator==(const MapFeature& o) const {
  return id == o.id && type == o.type && points == o.points && speed_limit_mps == o.speed_limit_mps;
}
bool PlanningGoal::operator==(const PlanningGoal& o) const {
  return position == o.position && tolerance_m == o.tolerance_m &&
         desired_speed_mps == o.desired_speed_mps && route == o.route && regions == o.regions &&
         has_position_goal == o.has_position_goal && time_window_s == o.time_window_s &&
         orientation_range_rad == o.orientation_range_rad && speed_range_mps == o.speed_range_mps;
}
bool SceneData::operator==(const SceneData& o) const {
  return scenario_id == o.scenario_id && timestamps_s == o.timestamps_s &&
         current_index == o.current_index && sdc_index == o.sdc_index && tracks == o.tracks &&
         map_features == o.map_features && goal == o.goal &&
         tracks_to_predict == o.tracks_to_predict && objects_of_interest == o.objects_of_interest;
}

std::vector<double> UniformTimestamps(int num_steps, double step_s) {
  std::vector<double> t(std::max(num_steps, 0));
  for (int i = 0; i < num_steps; ++i) t[i] = i * step_s;
  return t;
}

double EgoArcOnRoute(const Scene& scene, const ArcLengthPath& route) {
  if (route.empty()) return 0.0;
  std::vector<Vec2> past;
  for (int k = 0; k <= scene.current_index(); ++k)
    if (scene.ego().states[k].valid) past.push_back(scene.ego().states[k].position());
  return route.FollowArc(past, 0.0, route.length(), kRouteFollowSlackM);
}

void Scene::Validate(const SceneData& d) {
  const std::string scene = "scene '" + d.scenario_id + "'";
  const int num_steps = static_cast<int>(d.timestamps_s.size());
  if (num_steps == 0) Fail(scene + ": no timestamps");
  for (int i = 0; i < num_steps; ++i) {
    if (!std::isfinite(d.timestamps_s[i]))
      CheckFinite(d.timestamps_s[i], scene + " step " + std::to_string(i), "timestamp");
    if (i > 0 && !(d.timestamps_s[i] > d.timestamps_s[i - 1]))
      Fail(scene + ": time is not strictly increasing at step " + std::to_string(i) + " (" +
           Num(d.timestamps_s[i - 1]) + " s then " + Num(d.timestamps_s[i]) + " s)");
  }
  if (d.current_index < 0 || d.current_index >= num_steps)
    Fail(scene + ": current_index " + std::to_string(d.current_index) + " outside [0, " +
         std::to_string(num_steps - 1) + "]");
  if (d.tracks.empty()) Fail(scene + ": no tracks");
  if (d.sdc_index < 0 || d.sdc_index >= static_cast<int>(d.tracks.size()))
    Fail(scene + ": sdc_index " + std::to_string(d.sdc_index) + " outside [0, " +
         std::to_string(d.tracks.size() - 1) + "]");

  std::unordered_set<std::int64_t> ids;
  for (std::size_t t = 0; t < d.tracks.size(); ++t) {
    const Track& track = d.tracks[t];
    const auto where_of = [&] {
      return scene + " track " + std::to_string(t) + " (id " + std::to_string(track.id) + ")";
    };
    if (!ids.insert(track.id).second)
      Fail(where_of() + ": duplicate track id " + std::to_string(track.id));
    const int type = static_cast<int>(track.type);
    if (type < 1 || type > 4) Fail(where_of() + ": unknown agent type " + std::to_string(type));
    if (static_cast<int>(track.states.size()) != num_steps)
      Fail(where_of() + ": has " + std::to_string(track.states.size()) + " states, expected " +
           std::to_string(num_steps) + " (one per timestamp)");
    bool any_valid = false;
    for (int s = 0; s < num_steps; ++s) {
      const AgentState& st = track.states[s];
      if (!st.valid) continue;
      any_valid = true;
      // Fast path: the message is only built when something is wrong.
      if (std::isfinite(st.x) && std::isfinite(st.y) && std::isfinite(st.heading) &&
          std::isfinite(st.vx) && std::isfinite(st.vy) && std::isfinite(st.length) &&
          std::isfinite(st.width) && st.length > 0.0 && st.width > 0.0)
        continue;
      const std::string at = where_of() + " step " + std::to_string(s);
      CheckFinite(st.x, at, "x");
      CheckFinite(st.y, at, "y");
      CheckFinite(st.heading, at, "heading");
      CheckFinite(st.vx, at, "vx");
      CheckFinite(st.vy, at, "vy");
      CheckFinite(st.length, at, "length");
      CheckFinite(st.width, at, "width");
      if (!(st.length > 0.0)) Fail(at + ": length is " + Num(st.length) + " (must be > 0 m)");
      if (!(st.width > 0.0)) Fail(at + ": width is " + Num(st.width) + " (must be > 0 m)");
    }
    if (!any_valid) Fail(where_of() + ": has no valid state");
  }
  if (!d.tracks[d.sdc_index].states[d.current_index].valid)
    Fail(scene + ": the ego (track " + std::to_string(d.sdc_index) +
         ") is not valid at the current step " + std::to_string(d.current_index));

  std::unordered_set<std::int64_t> feature_ids;
  for (std::size_t f = 0; f < d.map_features.size(); ++f) {
    const MapFeature& m = d.map_features[f];
    const auto where_of = [&] {
      return scene + " map feature " + std::to_string(f) + " (id " + std::to_string(m.id) + ")";
    };
    if (!feature_ids.insert(m.id).second)
      Fail(where_of() + ": duplicate map feature id " + std::to_string(m.id));
    const int type = static_cast<int>(m.type);
    if (type < 1 || type > 10)
      Fail(where_of() + ": unknown map feature type " + std::to_string(type));
    // Polylines may be a single point: real maps (WOMD) hold one-point lanes and road lines.
    const std::size_t need = IsPolygonType(m.type) ? 3 : 1;
    if (m.points.size() < need)
      Fail(where_of() + ": " + MapFeatureTypeName(m.type) + " has " +
           std::to_string(m.points.size()) + " points, needs at least " + std::to_string(need));
    for (std::size_t p = 0; p < m.points.size(); ++p) {
      if (std::isfinite(m.points[p].x) && std::isfinite(m.points[p].y)) continue;
      CheckFinite(m.points[p].x, where_of() + " point " + std::to_string(p), "x");
      CheckFinite(m.points[p].y, where_of() + " point " + std::to_string(p), "y");
    }
    if (!std::isfinite(m.speed_limit_mps))
      CheckFinite(m.speed_limit_mps, where_of(), "speed_limit_mps");
    if (m.speed_limit_mps < 0.0)
      Fail(where_of() + ": speed_limit_mps is " + Num(m.speed_limit_mps) + " (must be >= 0)");
  }
  if (d.goal) {
    CheckFinite(d.goal->position.x, scene + " goal", "x");
    CheckFinite(d.goal->position.y, scene + " goal", "y");
    CheckFinite(d.goal->tolerance_m, scene + " goal", "tolerance_m");
    CheckFinite(d.goal->desired_speed_mps, scene + " goal", "desired_speed_mps");
    if (!(d.goal->tolerance_m > 0.0))
      Fail(scene + " goal: tolerance_m is " + Num(d.goal->tolerance_m) + " (must be > 0)");
    if (d.goal->desired_speed_mps < 0.0)
      Fail(scene + " goal: desired_speed_mps is " + Num(d.goal->desired_speed_mps) +
           " (must be >= 0)");
    for (std::size_t p = 0; p < d.goal->route.size(); ++p) {
      CheckFinite(d.goal->route[p].x, scene + " goal route point " + std::to_string(p), "x");
      CheckFinite(d.goal->route[p].y, scene + " goal route point " + std::to_string(p), "y");
    }
    for (std::size_t r = 0; r < d.goal->regions.size(); ++r) {
      const std::vector<Vec2>& region = d.goal->regions[r];
      const std::string where = scene + " goal region " + std::to_string(r);
      if (region.size() < 3)
        Fail(where + ": has " + std::to_string(region.size()) + " points, needs at least 3");
      for (std::size_t p = 0; p < region.size(); ++p) {
        CheckFinite(region[p].x, where + " point " + std::to_string(p), "x");
        CheckFinite(region[p].y, where + " point " + std::to_string(p), "y");
      }
    }
    const auto check_range = [&](const std::optional<std::pair<double, double>>& range,
                                 const char* field) {
      if (!range) return;
      CheckFinite(range->first, scene + " goal", field);
      CheckFinite(range->second, scene + " goal", field);
      if (range->first > range->second)
        Fail(scene + " goal: " + field + " [" + Num(range->first) + ", " + Num(range->second) +
             "] has start > end");
    };
    check_range(d.goal->time_window_s, "time_window_s");
    check_range(d.goal->orientation_range_rad, "orientation_range_rad");
    check_range(d.goal->speed_range_mps, "speed_range_mps");
  }
  for (int index : d.tracks_to_predict)
    if (index < 0 || index >= static_cast<int>(d.tracks.size()))
      Fail(scene + ": tracks_to_predict index " + std::to_string(index) + " outside the tracks");
}

Scene::Scene(SceneData data) {
  Validate(data);
  data_ = std::make_shared<const SceneData>(std::move(data));
}

}  // namespace occplan
